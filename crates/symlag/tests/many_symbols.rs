//! Expressions in thousands of symbols (a machine-written sum of
//! parameters): derivatives with respect to each are exact and cost the
//! depth of the sum, not its length.

use symlag::{Ctx, Id, Tape};

/// A balanced sum of `xs` (as the parser builds a long sum).
fn balanced(cx: &Ctx, xs: &[Id]) -> Id {
    match xs.len() {
        0 => cx.zero(),
        1 => xs[0],
        n => {
            let (a, b) = xs.split_at(n / 2);
            let (a, b) = (balanced(cx, a), balanced(cx, b));
            cx.add(a, b)
        }
    }
}

#[test]
fn derivatives_of_a_sum_of_ten_thousand_symbols() {
    let n = 10_000;
    let cx = Ctx::new();
    let x = cx.symbol("x");
    let ps: Vec<Id> = (0..n).map(|k| cx.symbol(&format!("p{k}"))).collect();
    // e = (Σ p_k²) · x, and a product that uses only the last symbol.
    let squares: Vec<Id> = ps.iter().map(|&p| cx.powi(p, 2)).collect();
    let s = balanced(&cx, &squares);
    let e = cx.mul(s, x);
    let last = cx.mul(ps[n - 1], x);
    let t0 = std::time::Instant::now();
    let grads: Vec<Id> = ps.iter().map(|&p| cx.diff(e, p)).collect();
    let nodes_after = cx.len();
    let elapsed = t0.elapsed();
    // Each derivative is 2 p_k x: a few nodes each, not a copy of the sum.
    assert!(nodes_after < 12 * n, "{nodes_after} nodes");
    // The values, against the closed form, through a tape.
    let mut inputs = vec![x];
    inputs.extend(&ps);
    let mut outs = grads.clone();
    outs.push(cx.diff(last, ps[0]));
    outs.push(cx.diff(last, ps[n - 1]));
    outs.push(cx.diff(e, x));
    let tape = Tape::build(&cx, &inputs, &outs).expect("tape");
    let vals: Vec<f64> = std::iter::once(0.5)
        .chain((0..n).map(|k| 1.0 + k as f64 * 1e-3))
        .collect();
    let got = tape.eval_vec(&vals);
    for k in 0..n {
        let want = 2.0 * vals[k + 1] * 0.5;
        assert!((got[k] - want).abs() <= 1e-15 * want, "k = {k}");
    }
    assert_eq!(got[n], 0.0);
    assert_eq!(got[n + 1], 0.5);
    let sum_sq: f64 = vals[1..].iter().map(|v| v * v).sum();
    assert!((got[n + 2] - sum_sq).abs() <= 1e-12 * sum_sq);
    // Generous: the walk per symbol is ~log2(n) nodes; visiting the whole
    // sum per symbol (10^8 node visits) takes far longer.
    assert!(elapsed.as_secs_f64() < 20.0, "{elapsed:?}");
}
