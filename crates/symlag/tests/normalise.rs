//! Targeted tests of the normalising constructors, hash-consing, the calculus
//! entry points, vectors and tapes. The random counterparts are in
//! `properties.rs`.

use std::collections::HashMap;

use symlag::{Ctx, Id, Node, Op, Tape, TapeError};

fn xyz(cx: &Ctx) -> (Id, Id, Id) {
    (cx.symbol("x"), cx.symbol("y"), cx.symbol("z"))
}

fn at(cx: &Ctx, e: Id, vals: &[(Id, f64)]) -> f64 {
    let m: HashMap<Id, f64> = vals.iter().copied().collect();
    cx.eval(e, &|s| m[&s])
}

#[test]
fn identities_of_sums_and_products() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let (zero, one, two) = (cx.zero(), cx.one(), cx.constant(2.0));
    assert_eq!(cx.sub(x, x), zero);
    assert_eq!(cx.mul(x, one), x);
    assert_eq!(cx.mul(one, x), x);
    assert_eq!(cx.mul(zero, x), zero);
    assert_eq!(cx.mul(x, zero), zero);
    assert_eq!(cx.add(x, zero), x);
    assert_eq!(cx.mul(x, x), cx.powi(x, 2));
    assert_eq!(cx.add(x, x), cx.mul(two, x));
    assert_eq!(cx.div(x, x), one);
    assert_eq!(cx.neg(cx.neg(x)), x);
    assert_eq!(cx.neg(cx.neg(cx.sin(y))), cx.sin(y));
    // 3x − 3x, and x + (−x) with the negation first
    let tx = cx.mul(cx.constant(3.0), x);
    assert_eq!(cx.sub(tx, tx), zero);
    assert_eq!(cx.add(cx.neg(x), x), zero);
    // (−x)·(−y) = x·y and (−x)·y = −(x·y)
    let xy = cx.mul(x, y);
    assert_eq!(cx.mul(cx.neg(x), cx.neg(y)), xy);
    assert_eq!(cx.mul(cx.neg(x), y), cx.neg(xy));
    // (−1)·e is −e
    assert_eq!(cx.mul(cx.constant(-1.0), xy), cx.neg(xy));
}

#[test]
fn commuted_and_regrouped_builds_share_ids() {
    let cx = Ctx::new();
    let (x, y, z) = xyz(&cx);
    assert_eq!(cx.add(x, y), cx.add(y, x));
    assert_eq!(cx.mul(x, y), cx.mul(y, x));
    let s = cx.sin(z);
    assert_eq!(
        cx.add(cx.mul(x, s), cx.mul(y, z)),
        cx.add(cx.mul(z, y), cx.mul(s, x))
    );
    let c = |v: f64| cx.constant(v);
    // (x + 2) + 3 = x + 5 = 3 + (2 + x) = (1 + x) + 4
    let x5 = cx.add(x, c(5.0));
    assert_eq!(cx.add(cx.add(x, c(2.0)), c(3.0)), x5);
    assert_eq!(cx.add(c(3.0), cx.add(c(2.0), x)), x5);
    assert_eq!(cx.add(cx.add(c(1.0), x), c(4.0)), x5);
    // 2·(3·x) = (x·2)·3 = 6·x, and constants pulled out of products
    let x6 = cx.mul(c(6.0), x);
    assert_eq!(cx.mul(c(2.0), cx.mul(c(3.0), x)), x6);
    assert_eq!(cx.mul(cx.mul(x, c(2.0)), c(3.0)), x6);
    let xy6 = cx.mul(c(6.0), cx.mul(x, y));
    assert_eq!(cx.mul(cx.mul(c(2.0), x), cx.mul(c(3.0), y)), xy6);
    assert_eq!(cx.mul(cx.mul(y, c(3.0)), cx.mul(x, c(2.0))), xy6);
    // like terms: 2x + 3x = 5x, x − 3x = −2x
    let (x2, x3) = (cx.mul(c(2.0), x), cx.mul(c(3.0), x));
    assert_eq!(cx.add(x2, x3), cx.mul(c(5.0), x));
    assert_eq!(cx.sub(x, x3), cx.mul(c(-2.0), x));
}

#[test]
fn constants_fold() {
    let cx = Ctx::new();
    let c = |v: f64| cx.constant(v);
    assert_eq!(cx.add(c(2.0), c(3.0)), c(5.0));
    assert_eq!(cx.mul(c(2.0), c(3.0)), c(6.0));
    assert_eq!(cx.div(c(3.0), c(2.0)), c(1.5));
    assert_eq!(cx.neg(c(2.0)), c(-2.0));
    assert_eq!(cx.powi(c(2.0), 10), c(1024.0));
    assert_eq!(cx.pow(c(9.0), c(0.5)), c(3.0));
    assert_eq!(cx.pow(c(2.0), c(1.5)), c(2f64.powf(1.5)));
    assert_eq!(cx.sin(c(0.0)), c(0.0));
    assert_eq!(cx.cos(c(0.0)), c(1.0));
    assert_eq!(cx.exp(c(0.0)), c(1.0));
    assert_eq!(cx.ln(c(1.0)), c(0.0));
    assert_eq!(cx.sqrt(c(4.0)), c(2.0));
    assert_eq!(cx.recip0(c(0.0)), c(0.0));
    assert_eq!(cx.recip0(c(4.0)), c(0.25));
    assert_eq!(cx.recip0(c(f64::INFINITY)), c(0.0));
    // −0 is 0
    assert_eq!(c(-0.0), c(0.0));
    assert_eq!(cx.as_const(cx.neg(c(0.0))), Some(0.0));
    // no real value: left unfolded
    assert!(cx.as_const(cx.sqrt(c(-1.0))).is_none());
    assert!(cx.as_const(cx.ln(c(-1.0))).is_none());
    assert!(cx.as_const(cx.ln(c(0.0))).is_none());
}

#[test]
fn powers_normalise() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let c = |v: f64| cx.constant(v);
    assert_eq!(cx.powi(x, 0), cx.one());
    assert_eq!(cx.powi(x, 1), x);
    assert_eq!(cx.powi(x, -1), cx.inv(x));
    assert_eq!(cx.powi(cx.powi(x, 2), 3), cx.powi(x, 6));
    assert_eq!(cx.powi(cx.neg(x), 2), cx.powi(x, 2));
    assert_eq!(cx.powi(cx.neg(x), 3), cx.neg(cx.powi(x, 3)));
    assert_eq!(cx.powi(cx.inv(x), 2), cx.powi(x, -2));
    assert_eq!(cx.inv(cx.inv(x)), x);
    assert_eq!(cx.inv(cx.powi(x, 3)), cx.powi(x, -3));
    assert_eq!(cx.mul(cx.powi(x, 3), cx.powi(x, -2)), x);
    assert_eq!(cx.mul(x, cx.inv(x)), cx.one());
    assert_eq!(cx.pow(x, c(2.0)), cx.powi(x, 2));
    assert_eq!(cx.pow(x, c(0.5)), cx.sqrt(x));
    assert_eq!(cx.pow(x, c(-0.5)), cx.inv(cx.sqrt(x)));
    assert_eq!(cx.exp(cx.ln(y)), y);
    assert_eq!(cx.ln(cx.exp(y)), y);
    assert_eq!(cx.sin(cx.neg(x)), cx.neg(cx.sin(x)));
    assert_eq!(cx.cos(cx.neg(x)), cx.cos(x));
}

/// Regression: `(c·x)^k` multiplies out like `c·x · c·x` does, and
/// `(c·x)^(−1)` is `1/(c·x)` (they were different nodes, so `subs` — which
/// rebuilds through `inv` — changed ids).
#[test]
fn powers_of_scaled_terms_multiply_out() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let c = |v: f64| cx.constant(v);
    let tx = cx.mul(c(2.0), x);
    assert_eq!(cx.mul(tx, tx), cx.powi(tx, 2));
    assert_eq!(cx.powi(tx, 2), cx.mul(c(4.0), cx.powi(x, 2)));
    assert_eq!(cx.powi(tx, -1), cx.inv(tx));
    assert_eq!(cx.inv(tx), cx.mul(c(0.5), cx.inv(x)));
    assert_eq!(
        cx.powi(cx.mul(c(-3.0), x), 3),
        cx.mul(c(-27.0), cx.powi(x, 3))
    );
    let e = cx.powi(tx, -1);
    let ident: HashMap<Id, Id> = [(x, x), (y, y)].into();
    assert_eq!(cx.subs(e, &ident), e);
}

/// Regression: folding a constant to NaN (`0·∞`, `∞ − ∞`, `sin ∞`, a
/// negative base to a fractional power) panicked inside the constructors,
/// from valid input. It now keeps the operation unfolded, which evaluates to
/// NaN like the unsimplified expression.
#[test]
fn folding_to_nan_keeps_the_operation() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let c = |v: f64| cx.constant(v);
    let inf = cx.inv(c(0.0));
    assert_eq!(cx.as_const(inf), Some(f64::INFINITY));
    for e in [
        cx.mul(c(0.0), inf),
        cx.mul(inf, c(0.0)),
        cx.add(inf, cx.neg(inf)),
        cx.sin(inf),
        cx.cos(inf),
        cx.pow(c(-8.0), c(1.0 / 3.0)),
        cx.cos(cx.powi(cx.mul(c(0.0), x), -1)),
    ] {
        assert!(cx.as_const(e).is_none(), "{}", cx.to_infix(e));
        assert!(cx.eval(e, &|_| 1.0).is_nan(), "{}", cx.to_infix(e));
    }
    // ∞·x − ∞·x does not cancel to 0: it is NaN for every x
    let ix = cx.mul(inf, x);
    assert_ne!(cx.sub(ix, ix), cx.zero());
    assert!(at(&cx, cx.sub(ix, ix), &[(x, 2.0)]).is_nan());
    // substituting into sin(x − y)/(x − y) gives 0·∞ at x = y
    let d = cx.sub(x, y);
    let e = cx.div(cx.sin(d), d);
    let s = cx.subs(e, &[(x, y)].into());
    assert!(cx.eval(s, &|_| 0.3).is_nan());
    let s = cx.subs(e, &[(x, c(1.0)), (y, c(1.0))].into());
    assert!(cx.eval(s, &|_| 0.0).is_nan());
    // and a product of huge constants is not folded into an overflow
    let big = c(1e200);
    let e = cx.mul(big, cx.mul(big, x));
    assert_eq!(at(&cx, e, &[(x, 1e-300)]), 1e100);
}

#[test]
#[should_panic(expected = "NaN constant")]
fn nan_constants_are_rejected() {
    Ctx::new().constant(f64::NAN);
}

#[test]
fn symbols_and_dependencies() {
    let cx = Ctx::new();
    let (x, y, z) = xyz(&cx);
    assert_eq!(cx.symbol("x"), x);
    assert_eq!(cx.symbol_name(y).as_deref(), Some("y"));
    assert_eq!(cx.symbol_name(cx.one()), None);
    let e = cx.mul(cx.sin(x), y);
    assert!(cx.depends_on(e, x) && cx.depends_on(e, y) && !cx.depends_on(e, z));
    assert!(!cx.depends_on(e, e), "only symbols are variables");
    assert!(matches!(cx.node(x), Node::Sym(_)));
    // children come before parents
    let mut stack = vec![cx.diff(e, x)];
    while let Some(id) = stack.pop() {
        for ch in cx.node(id).children() {
            assert!(ch.index() < id.index());
            stack.push(ch);
        }
    }
}

#[test]
fn derivatives_by_hand() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let c = |v: f64| cx.constant(v);
    let d = |e: Id| cx.diff(e, x);
    assert_eq!(d(x), cx.one());
    assert_eq!(d(y), cx.zero());
    assert_eq!(d(c(3.0)), cx.zero());
    assert_eq!(d(cx.powi(x, 3)), cx.mul(c(3.0), cx.powi(x, 2)));
    assert_eq!(d(cx.sin(x)), cx.cos(x));
    assert_eq!(d(cx.cos(x)), cx.neg(cx.sin(x)));
    assert_eq!(d(cx.exp(x)), cx.exp(x));
    assert_eq!(d(cx.ln(x)), cx.inv(x));
    assert_eq!(d(cx.mul(x, y)), y);
    assert_eq!(d(cx.inv(x)), cx.neg(cx.powi(x, -2)));
    assert_eq!(d(cx.sqrt(x)), cx.mul(c(0.5), cx.inv(cx.sqrt(x))));
    // memoized: the same id again
    let e = cx.mul(cx.sin(cx.mul(x, y)), cx.exp(x));
    assert_eq!(cx.diff(e, x), cx.diff(e, x));
    // gradient and Hessian block
    let g = cx.gradient(e, &[x, y]);
    assert_eq!(g, vec![cx.diff(e, x), cx.diff(e, y)]);
    let h = cx.hessian_block(e, &[x, y], &[y]);
    assert_eq!(h, vec![cx.diff(g[0], y), cx.diff(g[1], y)]);
    let v = at(&cx, cx.hessian_block(cx.mul(x, y), &[x], &[y])[0], &[]);
    assert_eq!(v, 1.0);
}

#[test]
#[should_panic(expected = "non-symbol")]
fn diff_by_an_expression_is_rejected() {
    let cx = Ctx::new();
    let x = cx.symbol("x");
    let e = cx.sin(x);
    cx.diff(e, e);
}

/// Regression: d recip0(a) was −a'·recip0(a)², NaN where recip0 is switched
/// off by an infinite argument whose derivative is infinite too (a
/// coefficient set to ∞ to turn a term off). It is now 0 there.
#[test]
fn recip0_derivative_is_off_where_recip0_is() {
    let cx = Ctx::new();
    let (x, q, _) = xyz(&cx);
    let r = cx.recip0(x);
    let d1 = cx.diff(r, x);
    let d2 = cx.diff(d1, x);
    for v in [0.5, -2.0, 3.0] {
        assert!((at(&cx, d1, &[(x, v)]) + 1.0 / (v * v)).abs() < 1e-15);
        assert!((at(&cx, d2, &[(x, v)]) - 2.0 / (v * v * v)).abs() < 1e-14);
    }
    for v in [0.0, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(at(&cx, d1, &[(x, v)]), 0.0);
        assert_eq!(at(&cx, d2, &[(x, v)]), 0.0);
    }
    // recip0(q·x): off at q = ∞, and so is its derivative in q and in x
    let r = cx.recip0(cx.mul(q, x));
    for s in [x, q] {
        let d = cx.diff(r, s);
        assert_eq!(at(&cx, d, &[(x, 2.0), (q, f64::INFINITY)]), 0.0);
        assert_eq!(at(&cx, d, &[(x, 0.0), (q, 3.0)]), 0.0);
        let dd = cx.diff(d, x);
        assert_eq!(at(&cx, dd, &[(x, 2.0), (q, f64::INFINITY)]), 0.0);
    }
    let d = cx.diff(r, x);
    assert!((at(&cx, d, &[(x, 2.0), (q, 3.0)]) + 3.0 / 36.0).abs() < 1e-15);
}

#[test]
fn time_derivative_applies_the_chain_rule() {
    let cx = Ctx::new();
    let (q1, q2) = (cx.symbol("q1"), cx.symbol("q2"));
    let (v1, v2) = (cx.symbol("q1_dot"), cx.symbol("q2_dot"));
    let e = cx.mul(cx.sin(q1), q2);
    let dt = cx.time_derivative(e, &[(q1, v1), (q2, v2)]);
    let want = cx.add(cx.mul(cx.mul(cx.cos(q1), q2), v1), cx.mul(cx.sin(q1), v2));
    assert_eq!(dt, want);
    let vals = [(q1, 0.3), (q2, -1.2), (v1, 0.7), (v2, 2.0)];
    assert_eq!(at(&cx, dt, &vals), at(&cx, want, &vals));
}

#[test]
fn subs_is_simultaneous_and_renormalises() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let e = cx.sub(x, y);
    // swap x and y simultaneously
    let swapped = cx.subs(e, &[(x, y), (y, x)].into());
    assert_eq!(swapped, cx.sub(y, x));
    // x − y with x := y folds to 0; the rates-to-zero use
    assert_eq!(cx.subs(e, &[(x, y)].into()), cx.zero());
    let k = cx.mul(cx.powi(y, 2), cx.sin(x));
    assert_eq!(cx.subs(k, &[(y, cx.zero())].into()), cx.zero());
    // subs_many shares one memo
    let mut memo = HashMap::new();
    let out = cx.subs_many(&[e, k], &[(x, cx.one())].into(), &mut memo);
    assert_eq!(out[0], cx.sub(cx.one(), y));
    assert_eq!(out[1], cx.mul(cx.powi(y, 2), cx.constant(1f64.sin())));
}

#[test]
fn vectors() {
    let cx = Ctx::new();
    let s = |n: &str| cx.symbol(n);
    let a = cx.vec3(s("a1"), s("a2"), s("a3"));
    let b = cx.vec3(s("b1"), s("b2"), s("b3"));
    let vals: HashMap<Id, f64> = [
        ("a1", 0.3),
        ("a2", -1.1),
        ("a3", 2.0),
        ("b1", 0.7),
        ("b2", 0.25),
        ("b3", -0.5),
    ]
    .into_iter()
    .map(|(n, v)| (cx.symbol(n), v))
    .collect();
    let ev = |e: Id| cx.eval(e, &|x| vals[&x]);
    let (av, bv) = ([0.3, -1.1, 2.0], [0.7, 0.25, -0.5]);
    let cross = cx.cross(a, b);
    let want = [
        av[1] * bv[2] - av[2] * bv[1],
        av[2] * bv[0] - av[0] * bv[2],
        av[0] * bv[1] - av[1] * bv[0],
    ];
    for (&c, w) in cross.0.iter().zip(want) {
        assert!((ev(c) - w).abs() < 1e-15);
    }
    assert!(ev(cx.dot(cross, a)).abs() < 1e-15);
    assert_eq!(
        ev(cx.dot(a, b)),
        av[0] * bv[0] + av[1] * bv[1] + av[2] * bv[2]
    );
    assert!((ev(cx.norm2(a)) - (0.09 + 1.21 + 4.0)).abs() < 1e-15);
    assert!((ev(cx.norm(a)) - 5.3f64.sqrt()).abs() < 1e-15);
    // a × a = 0, by construction
    assert_eq!(cx.cross(a, a), cx.vconst([0.0; 3]));
    // [a]× b = a × b, vee inverts skew, identity and transpose
    assert_eq!(cx.matvec(cx.skew(a), b), cross);
    assert_eq!(cx.vee(cx.skew(a)), a);
    let m = cx.outer(a, b);
    assert_eq!(cx.matmul(cx.identity3(), m), m);
    assert_eq!(cx.transpose(cx.transpose(m)), m);
    assert_eq!(cx.transpose(m), cx.outer(b, a));
    assert_eq!(cx.msub(m, m), cx.mscale(cx.zero(), m));
    assert_eq!(cx.madd(m, m), cx.mscale(cx.constant(2.0), m));
    assert_eq!(cx.vsub(a, a), cx.vconst([0.0; 3]));
    assert_eq!(cx.vadd(a, cx.vneg(a)), cx.vconst([0.0; 3]));
    assert_eq!(cx.matvec(cx.diag3(b), a).0[1], cx.mul(b.0[1], a.0[1]));
    assert_eq!(cx.vdiff(a, a.0[0]), cx.vconst([1.0, 0.0, 0.0]));
}

#[test]
fn tapes_fuse_and_count() {
    let cx = Ctx::new();
    let (x, y, z) = xyz(&cx);
    let u = cx.add(x, y);
    let e1 = cx.add(cx.powi(u, 2), cx.sin(u)); // (x+y)² + sin(x+y)
    let e2 = cx.div(cx.sub(x, y), u); // (x−y)/(x+y)
    let tape = Tape::build(&cx, &[x, y], &[e1, e2]).unwrap();
    // x, y, x+y, (x+y)², sin, +, x−y, /
    let ops: Vec<Op> = tape.ops.clone();
    assert!(ops.contains(&Op::Square(2)));
    assert!(ops.iter().any(|o| matches!(o, Op::Sub(0, 1))));
    assert!(ops.iter().any(|o| matches!(o, Op::Div(..))));
    assert!(!ops.iter().any(|o| matches!(o, Op::Neg(_) | Op::Recip(_))));
    assert_eq!(tape.counts.tape, 6);
    assert_eq!(tape.counts.transcendental, 1);
    // trees: e1 = 1 + (1 + 1) + (1 + 1) = 5, e2 = (1 + 1) + 1 + (1 + 1) = 5
    assert_eq!(tape.counts.tree, 5 + 5);
    let out = tape.eval_vec(&[0.4, 1.5]);
    let (xv, yv) = (0.4f64, 1.5f64);
    assert_eq!(out[0], (xv + yv) * (xv + yv) + (xv + yv).sin());
    assert_eq!(out[1], (xv - yv) / (xv + yv));
    assert_eq!(
        format!("{}", tape.counts),
        "10 ops as trees, 6 after CSE (1 transcendental)"
    );
    // an output that is an input or a constant
    let t = Tape::build(&cx, &[x], &[x, cx.constant(2.5)]).unwrap();
    assert_eq!(t.eval_vec(&[7.0]), vec![7.0, 2.5]);
    // a symbol that is not an input
    assert_eq!(
        Tape::build(&cx, &[x], &[cx.add(x, z)]),
        Err(TapeError::UnboundSymbol("z".into()))
    );
    let empty = Tape::build(&cx, &[x], &[]).unwrap();
    assert!(empty.ops.is_empty() && empty.eval_vec(&[1.0]).is_empty());
    // a^k costs its multiplications by repeated squaring (+1 for k < 0)
    assert_eq!(Op::Powi(0, 3).cost(), 2);
    assert_eq!(Op::Powi(0, 8).cost(), 3);
    assert_eq!(Op::Powi(0, -2).cost(), 2);
    assert_eq!(Op::Input(0).cost(), 0);
}

#[test]
fn infix_printing() {
    let cx = Ctx::new();
    let (x, y, _) = xyz(&cx);
    let c = |v: f64| cx.constant(v);
    let p = |e: Id| cx.to_infix(e);
    assert_eq!(p(cx.sub(x, y)), "x - y");
    assert_eq!(p(cx.mul(c(2.0), x)), "2*x");
    assert_eq!(p(cx.sub(y, cx.mul(c(2.0), x))), "y - 2*x");
    assert_eq!(p(cx.div(x, y)), "x/y");
    assert_eq!(p(cx.neg(cx.mul(x, y))), "-(x*y)");
    assert_eq!(p(cx.powi(cx.sin(x), 2)), "sin(x)^2");
    assert_eq!(p(cx.powi(x, -2)), "x^(-2)");
    assert_eq!(p(cx.mul(cx.add(x, y), y)), "y*(x + y)");
    assert_eq!(p(c(0.5)), "0.5");
    assert_eq!(p(c(-3.0)), "-3");
}
