//! Property tests of symlag against independent evaluations of random,
//! unsimplified expression trees (see `common/tree.rs`):
//!
//! * `Ctx::diff` (first and second derivatives) against hyper-dual numbers and
//!   against Richardson-extrapolated central differences;
//! * `Ctx::eval` and `Tape::eval` of the normalised, shared graph against a
//!   plain recursive `f64` evaluation of the tree;
//! * `Ctx::subs` against evaluation at the substituted value;
//! * hash-consing: commuted builds give the same id, normalisation is
//!   idempotent, and a few identities hold by construction.
//!
//! Set `PROPTEST_CASES` to run more cases than the default.

mod common;

use std::cell::Cell;
use std::collections::HashMap;

use common::tree::{self, EPS, NSYM, T};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use symlag::{Ctx, Id, Tape};

/// Run `cases` cases of `f`; `f` returns how many comparisons it made (points
/// whose values are non-finite or huge are skipped, not failed). Returns
/// `(comparisons, cases)`.
fn run<S: Strategy>(
    default_cases: u32,
    s: S,
    f: impl Fn(S::Value) -> Result<usize, TestCaseError>,
) -> (usize, usize) {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_cases);
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let checked = Cell::new(0usize);
    let ran = Cell::new(0usize);
    let mut runner = TestRunner::new(config);
    let result = runner.run(&s, |v| {
        ran.set(ran.get() + 1);
        let n = f(v)?;
        checked.set(checked.get() + n);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    eprintln!("{} comparisons over {} cases", checked.get(), ran.get());
    (checked.get(), ran.get())
}

/// Tolerance in units of a running rounding-error bound (the bounds are
/// first-order and taken over the reference evaluation; the evaluation under
/// test takes a different but equally conditioned route).
const TOL_ULPS: f64 = 64.0;

/// Values too large for a relative comparison to mean much.
const HUGE: f64 = 1e12;

fn fits(v: f64) -> bool {
    v.is_finite() && v.abs() < HUGE
}

fn check_close(what: &str, got: f64, want: f64, tol: f64) -> Result<(), TestCaseError> {
    if (got - want).abs() <= tol {
        Ok(())
    } else {
        Err(TestCaseError::fail(format!(
            "{what}: got {got:e}, want {want:e} (diff {:e}, tol {tol:e})",
            (got - want).abs()
        )))
    }
}

fn cases_and_points() -> impl Strategy<Value = (T, Vec<[f64; NSYM]>)> {
    (tree::strategy(), prop::collection::vec(tree::point(), 3))
}

/// Symbolic first and second derivatives agree with hyper-dual numbers.
#[test]
fn derivatives_match_hyper_duals() {
    let (checked, ran) = run(256, cases_and_points(), |(t, pts)| {
        derivatives_match(&t, &pts)
    });
    assert!(
        checked > ran * 8,
        "too few points compared ({checked} over {ran} cases)"
    );
}

/// Cases the random search once found, kept as they were found.
#[test]
fn derivatives_match_hyper_duals_on_found_cases() {
    use T::{Add, Const, Sub, Sym};
    let b = Box::new;
    // (y + 1.769) − 0.0025 near y = −1.769, as y + 1.7666: the folded
    // constant rounds at the scale of 1.77; 2.7e-14 relative apart.
    let t = Sub(
        b(Add(b(Sym(1)), b(Const(1.7690977193357815)))),
        b(Const(0.0025)),
    );
    match derivatives_match(&t, &[[0.0, -1.7685940432926985, 0.0, 0.0]]) {
        Ok(n) => assert!(n > 0, "no comparison made"),
        Err(e) => panic!("{e}"),
    }
}

/// Compare the symbolic value, first and second derivatives of `t` (and
/// their tape) with hyper-dual numbers at `pts`; returns how many points
/// and direction pairs were compared.
fn derivatives_match(t: &T, pts: &[[f64; NSYM]]) -> Result<usize, TestCaseError> {
    let cx = Ctx::new();
    let s = tree::symbols(&cx);
    let e = t.build(&cx, &s);
    if tree::has_extreme_constant(&cx, e) {
        // Say a literal 1/0: whether ∞ meets a 0 (giving NaN) depends on
        // the form of the expression, so the two sides rightly differ.
        return Ok(0);
    }
    let d1: Vec<Id> = s.iter().map(|&x| cx.diff(e, x)).collect();
    let d2: Vec<Vec<Id>> = d1
        .iter()
        .map(|&d| s.iter().map(|&y| cx.diff(d, y)).collect())
        .collect();
    let mut outs = vec![e];
    outs.extend(&d1);
    outs.extend(d2.iter().flatten());
    let tape = Tape::build(&cx, &s, &outs).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut n = 0;
    for x in pts {
        let vals = tree::ctx_eval_many(&cx, &outs, &s, x);
        let taped = tape.eval_vec(x);
        for i in 0..NSYM {
            for j in 0..NSYM {
                let (h, err) = t.eval_hd(x, i, j);
                if !h.is_finite() || !err.is_finite() || err.max_abs() > HUGE {
                    continue;
                }
                let tol = |e: f64| TOL_ULPS * (EPS * e + f64::MIN_POSITIVE);
                let (v, vi, vij) = (vals[0], vals[1 + i], vals[1 + NSYM + i * NSYM + j]);
                check_close("value", v, h.v, tol(err.v))?;
                check_close(&format!("d/d{}", tree::NAMES[i]), vi, h.a, tol(err.a))?;
                check_close(
                    &format!("d2/d{}d{}", tree::NAMES[i], tree::NAMES[j]),
                    vij,
                    h.ab,
                    tol(err.ab),
                )?;
                // The tape computes the same graph (only `a/b` for `a·(1/b)`).
                for (k, e) in [
                    (0, err.v),
                    (1 + i, err.a),
                    (1 + NSYM + i * NSYM + j, err.ab),
                ] {
                    check_close("tape", taped[k], vals[k], tol(e))?;
                }
                n += 1;
            }
        }
    }
    Ok(n)
}

/// The forward-mode tangent along a direction (x, z move, with tangents a
/// symbol `t` and the constant 0.5; y and w are held) agrees with the
/// hyper-dual first derivatives combined along that direction.
#[test]
fn tangent_matches_hyper_duals_along_a_direction() {
    let (checked, ran) = run(256, cases_and_points(), |(t, pts)| {
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let e = t.build(&cx, &s);
        if tree::has_extreme_constant(&cx, e) {
            return Ok(0);
        }
        let dir = cx.symbol("t");
        let seeds = HashMap::from([(s[0], dir), (s[2], cx.constant(0.5))]);
        let de = cx.tangent(&[e], &seeds)[0];
        let mut n = 0;
        for x in &pts {
            let tv = 3.0;
            let got = cx.eval(de, &|id| {
                if id == dir {
                    tv
                } else {
                    s.iter().position(|&si| si == id).map_or(f64::NAN, |k| x[k])
                }
            });
            let (hx, ex) = t.eval_hd(x, 0, 0);
            let (hz, ez) = t.eval_hd(x, 2, 2);
            // Skipped as the hyper-dual test skips: non-finite or huge
            // values or error bounds mean nothing relative.
            let usable = |h: &tree::Hd, e: &tree::Hd| {
                h.is_finite() && e.is_finite() && e.max_abs() <= HUGE && h.max_abs() <= HUGE
            };
            if !usable(&hx, &ex) || !usable(&hz, &ez) {
                continue;
            }
            let (want, err) = (tv * hx.a + 0.5 * hz.a, tv * ex.a + 0.5 * ez.a);
            check_close(
                "tangent",
                got,
                want,
                TOL_ULPS * (EPS * err + f64::MIN_POSITIVE),
            )?;
            n += 1;
        }
        Ok(n)
    });
    assert!(
        checked > ran,
        "too few points compared ({checked} over {ran} cases)"
    );
}

/// Central differences of `f` at `x0` with steps `h`, `h/2`, `h/4`,
/// Richardson-extrapolated twice (error O(h⁶)): the estimate and an estimate
/// of its error (the distance between the two once-extrapolated values,
/// which bounds the error of the coarser one), or `None` where the
/// differences are not converging as h² (`noise`: their rounding level), so
/// that extrapolating would mean nothing.
fn richardson_once(f: &impl Fn(f64) -> f64, x0: f64, h: f64, noise: f64) -> Option<(f64, f64)> {
    let d = |h: f64| (f(x0 + h) - f(x0 - h)) / (2.0 * h);
    let (d1, d2, d4) = (d(h), d(h / 2.0), d(h / 4.0));
    let (a, b) = ((d1 - d2).abs(), (d2 - d4).abs());
    let converging = a <= noise || (3.0..=5.5).contains(&(a / b));
    let (r1, r2) = ((4.0 * d2 - d1) / 3.0, (4.0 * d4 - d2) / 3.0);
    let r = r2 + (r2 - r1) / 15.0;
    (converging && r.is_finite()).then_some((r, (r2 - r1).abs()))
}

/// [`richardson_once`] from `h` and from `h/8`; both must converge, and their
/// distance joins the error estimate of the finer one.
fn richardson(f: impl Fn(f64) -> f64, x0: f64, h: f64, noise: f64) -> Option<(f64, f64)> {
    let (r1, e1) = richardson_once(&f, x0, h, noise)?;
    let (r2, e2) = richardson_once(&f, x0, h / 8.0, 8.0 * noise)?;
    Some((r2, e2.max((r2 - r1).abs()).max(e1 / 64.0)))
}

/// Symbolic first derivatives agree with finite differences of the
/// function, and second derivatives with finite differences of the first.
#[test]
fn derivatives_match_finite_differences() {
    let (checked, ran) = run(192, cases_and_points(), |(t, pts)| {
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let e = t.build(&cx, &s);
        if tree::has_extreme_constant(&cx, e) {
            return Ok(0);
        }
        let mut n = 0;
        for x in &pts {
            for i in 0..NSYM {
                let di = cx.diff(e, s[i]);
                for (f, j, df) in [(e, i, di)]
                    .into_iter()
                    .chain((0..NSYM).map(|j| (di, j, cx.diff(di, s[j]))))
                {
                    let (h, herr) = t.eval_hd(x, i, j);
                    if !h.is_finite() || !herr.is_finite() || herr.max_abs() > HUGE {
                        continue;
                    }
                    // Rounding-error bound of the differenced function.
                    let ferr = if f == e { herr.v } else { herr.a };
                    let at = |v: f64| {
                        let mut y = *x;
                        y[j] = v;
                        tree::ctx_eval(&cx, f, &s, &y)
                    };
                    let step = 4e-3;
                    // rounding of the differences at the smallest step (h/4)
                    let noise = TOL_ULPS * EPS * ferr / (step / 4.0);
                    let Some((fd, err)) = richardson(at, x[j], step, noise) else {
                        continue; // too close to a pole or a kink for differences
                    };
                    if err > 1e-4 * fd.abs() + 8.0 * noise {
                        continue;
                    }
                    let sym = tree::ctx_eval(&cx, df, &s, x);
                    let tol = 4.0 * err + 1e-7 * fd.abs() + 8.0 * noise;
                    let what = if f == e {
                        format!("d/d{}", tree::NAMES[j])
                    } else {
                        format!("d2/d{}d{}", tree::NAMES[i], tree::NAMES[j])
                    };
                    check_close(&what, sym, fd, tol)?;
                    n += 1;
                }
            }
        }
        Ok(n)
    });
    assert!(
        checked > ran * 6,
        "too few points compared ({checked} over {ran} cases)"
    );
}

/// The plain value of the unsimplified tree, `Ctx::eval` of the normalised
/// graph and the CSE tape agree to rounding.
#[test]
fn eval_and_tape_match_plain_evaluation() {
    let (checked, ran) = run(512, cases_and_points(), |(t, pts)| eval_matches(&t, &pts));
    assert!(
        checked > ran * 2,
        "too few points compared ({checked} over {ran} cases)"
    );
}

/// Cases the random search once found, kept as they were found.
#[test]
fn eval_matches_plain_evaluation_on_found_cases() {
    use T::{Add, Const, Div, Mul, Powf, Powi, Recip0, Sub, Sym};
    let b = Box::new;
    // x / (c + x²)^(d / (x − w)) near x = w: a quotient of about 1e-259 by a
    // power of about 1e258 whose exponent (about 520) carries the rounding
    // of x − w; the two evaluations differ by 1.3e-13 relative.
    let t = Div(
        b(Sym(0)),
        b(Powf(
            b(Add(b(Const(0.6984835556450839)), b(Powi(b(Sym(0)), 2)))),
            b(Div(
                b(Const(-1.8022835440782166)),
                b(Sub(b(Sym(0)), b(Sym(3)))),
            )),
        )),
    );
    let pts = [[-1.5610563374473367, 0.0, 0.0, -1.5575945310328085]];
    assert_eval_matches(&t, &pts);
    // x · ((w + 0.7) + 0.0025) near w = −0.7: normalisation folds the
    // constants into w + 0.7025, which rounds at the scale of 0.7 where the
    // tree's own order cancels exactly; 1.7e-14 relative apart.
    let t = Mul(
        b(Sym(0)),
        b(Add(b(Sub(b(Sym(3)), b(Const(-0.7)))), b(Const(0.0025)))),
    );
    assert_eval_matches(&t, &[[0.5801695312980231, 0.0, 0.0, -0.6994167055648028]]);
    // (2 − z) − 0.0025 near z = 2, as 1.9975 − z: 2.3e-13 relative apart.
    let t = Sub(b(Sub(b(Const(2.0)), b(Sym(2)))), b(Const(0.0025)));
    assert_eval_matches(&t, &[[0.0, 0.0, 1.9972649831566156, 0.0]]);
    // ((1/4 + x²)^(x/z))⁻¹ with x = recip0(z) at z = −0.087: a power of
    // about 1e279 with exponent 132, inverted; 1.4e-13 relative apart.
    let x = || b(Recip0(b(Mul(b(Const(1.0)), b(Sym(2))))));
    let t = Powi(
        b(Powf(
            b(Add(b(Const(0.25)), b(Powi(x(), 2)))),
            b(Div(x(), b(Sym(2)))),
        )),
        -1,
    );
    assert_eval_matches(&t, &[[0.0, 0.0, -0.08709953001695338, 0.0]]);
    // ((z·w)/z − w)², which normalises to a product whose rounding leaves
    // 4.9e-32 where the tree gives 0: the square's error is second order.
    let t = Powi(
        b(Sub(
            b(Div(b(Mul(b(Sym(2)), b(Sym(3)))), b(Sym(2)))),
            b(Sym(3)),
        )),
        2,
    );
    assert_eval_matches(&t, &[[0.0, 0.0, 0.3810128400271412, 1.7850281371169838]]);
}

fn assert_eval_matches(t: &T, pts: &[[f64; NSYM]]) {
    match eval_matches(t, pts) {
        Ok(n) => assert_eq!(n, pts.len(), "a point was skipped, not compared"),
        Err(e) => panic!("{e}"),
    }
}

/// Compare `Ctx::eval` and `Tape::eval` of `t` with its plain evaluation at
/// `pts`, within the plain evaluation's rounding-error bound; returns how
/// many points were compared.
fn eval_matches(t: &T, pts: &[[f64; NSYM]]) -> Result<usize, TestCaseError> {
    let cx = Ctx::new();
    let s = tree::symbols(&cx);
    let e = t.build(&cx, &s);
    let tape = Tape::build(&cx, &s, &[e]).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let mut n = 0;
    for x in pts {
        let (v, err) = t.eval_err(x);
        if !fits(v) || !fits(err) {
            continue;
        }
        let tol = 16.0 * EPS * (err + v.abs());
        check_close("Ctx::eval", tree::ctx_eval(&cx, e, &s, x), v, tol)?;
        check_close("Tape::eval", tape.eval_vec(x)[0], v, tol)?;
        n += 1;
    }
    Ok(n)
}

/// What symbol `k` is replaced by in the substitution test.
fn replacement() -> impl Strategy<Value = T> {
    prop_oneof![
        2 => (0..NSYM).prop_map(T::Sym),
        1 => tree::constant().prop_map(T::Const),
        2 => tree::strategy_n(NSYM, 2, 6),
    ]
}

/// `subs` then `eval` agrees with `eval` of the substituted tree, with the
/// tree built already substituted, and (for a constant) with `eval` at that
/// value.
#[test]
fn subs_matches_evaluation() {
    let strat = (cases_and_points(), 0..NSYM, replacement());
    let (checked, ran) = run(512, strat, |((t, pts), k, by)| {
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let e = t.build(&cx, &s);
        let r = by.build(&cx, &s);
        let map: HashMap<Id, Id> = [(s[k], r)].into();
        let es = cx.subs(e, &map);
        let composed = t.substitute(k, &by);
        let ec = composed.build(&cx, &s);
        let mut n = 0;
        for x in &pts {
            let (v, err) = composed.eval_err(x);
            if !fits(v) || !fits(err) {
                continue;
            }
            let tol = 16.0 * EPS * (err + v.abs());
            check_close("subs", tree::ctx_eval(&cx, es, &s, x), v, tol)?;
            check_close("composed", tree::ctx_eval(&cx, ec, &s, x), v, tol)?;
            if let T::Const(c) = by {
                let mut y = *x;
                y[k] = c;
                check_close("eval at value", tree::ctx_eval(&cx, e, &s, &y), v, tol)?;
            }
            n += 1;
        }
        Ok(n)
    });
    assert!(
        checked > ran,
        "too few points compared ({checked} over {ran} cases)"
    );
}

/// Hash-consing: the same tree built with every commutative operation's
/// operands swapped gets the same id, in either build order.
#[test]
fn commuted_builds_share_ids() {
    run(512, tree::strategy(), |t| {
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let a = t.build(&cx, &s);
        let b = t.build_commuted(&cx, &s);
        prop_assert_eq!(a, b, "{} vs {}", cx.to_infix(a), cx.to_infix(b));
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let b = t.build_commuted(&cx, &s);
        let a = t.build(&cx, &s);
        prop_assert_eq!(a, b, "{} vs {}", cx.to_infix(a), cx.to_infix(b));
        Ok(1)
    });
}

/// Normalisation is idempotent (rebuilding a normalised graph through the
/// constructors, as `subs` does, gives the same ids), and identities that
/// the constructors promise hold for any expression.
#[test]
fn normal_forms_are_stable() {
    run(512, tree::strategy(), |t| {
        let cx = Ctx::new();
        let s = tree::symbols(&cx);
        let e = t.build(&cx, &s);
        let show = |id: Id| cx.to_infix(id);
        let identity: HashMap<Id, Id> = s.iter().map(|&x| (x, x)).collect();
        let re = cx.subs(e, &identity);
        prop_assert_eq!(re, e, "rebuilt {} from {}", show(re), show(e));
        if tree::has_extreme_constant(&cx, e) {
            // ∞ − ∞ is NaN, and c·c may overflow: the identities below
            // rightly do not fold.
            return Ok(0);
        }
        prop_assert_eq!(cx.sub(e, e), cx.zero(), "e - e for e = {}", show(e));
        prop_assert_eq!(cx.neg(cx.neg(e)), e, "--e for e = {}", show(e));
        let two = cx.constant(2.0);
        prop_assert_eq!(cx.add(e, e), cx.mul(two, e), "e + e for e = {}", show(e));
        prop_assert_eq!(cx.mul(e, e), cx.powi(e, 2), "e*e for e = {}", show(e));
        prop_assert_eq!(cx.mul(e, cx.one()), e);
        prop_assert_eq!(cx.add(e, cx.zero()), e);
        prop_assert_eq!(cx.mul(cx.zero(), e), cx.zero());
        // Exact constants regroup exactly.
        let (c2, c3, c6) = (cx.constant(2.0), cx.constant(3.0), cx.constant(6.0));
        let a = cx.mul(c2, cx.mul(c3, e));
        let b = cx.mul(cx.mul(e, c2), c3);
        prop_assert_eq!(a, b, "2*(3*e) vs (e*2)*3 for e = {}", show(e));
        if cx.as_const(e).is_none() {
            prop_assert_eq!(a, cx.mul(c6, e));
            let p = cx.add(c2, cx.add(e, c3));
            let q = cx.add(cx.add(c3, e), c2);
            prop_assert_eq!(p, q, "2+(e+3) vs (3+e)+2 for e = {}", show(e));
        }
        // Derivatives do not depend on the build order either.
        let b = t.build_commuted(&cx, &s);
        for (k, &x) in s.iter().enumerate() {
            prop_assert_eq!(cx.diff(e, x), cx.diff(b, x));
            if !t.uses(k) {
                prop_assert!(!cx.depends_on(e, x));
                prop_assert_eq!(cx.diff(e, x), cx.zero());
            }
        }
        Ok(1)
    });
}
