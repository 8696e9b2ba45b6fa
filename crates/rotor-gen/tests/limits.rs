//! Inputs at and past the nesting limits compile or fail with a diagnostic,
//! never with a stack overflow, even on a 2 MiB thread (the default for
//! test threads and spawned threads).

use std::panic::{AssertUnwindSafe, catch_unwind};

fn model(extra: &str) -> String {
    format!("spin w\ncoord theta rate dtheta\nparam m = 1\n{extra}\nkinetic T = 0.5*m*dtheta^2\n")
}

/// Compile on a fresh 2 MiB thread; `Ok(())` or the sorted codes.
fn compile_small_stack(src: String) -> Result<(), Vec<&'static str>> {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(|| {
                rotor_gen::compile_str("limits", "limits.rotor", &src)
            }))
            .expect("compile_str panicked");
            match r {
                Ok(_) => Ok(()),
                Err(e) => {
                    let _ = e.render();
                    let mut codes: Vec<&'static str> = e.diags.iter().map(|d| d.code).collect();
                    codes.dedup();
                    Err(codes)
                }
            }
        })
        .expect("spawn")
        .join()
        .expect("no stack overflow or panic")
}

fn join(n: usize, f: impl Fn(usize) -> String, sep: &str) -> String {
    (1..=n).map(f).collect::<Vec<_>>().join(sep)
}

#[test]
fn long_sums_compile() {
    // 3000 distinct terms: balanced, not 3000 deep.
    let terms = join(3000, |k| format!("{k}e-6*sin({k}*theta)"), " + ");
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {terms}"))),
        Ok(())
    );
    let terms = join(3000, |k| format!("{k}e-6*cos({k}*theta)"), " - ");
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {terms}"))),
        Ok(())
    );
}

#[test]
fn long_products_are_too_deep() {
    let factors = join(300, |k| format!("cos({k}*theta)"), " * ");
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {factors}"))),
        Err(vec!["E0005"])
    );
}

#[test]
fn deep_brackets_and_exponents_are_too_deep() {
    let n = 100_000;
    let parens = format!("{}theta{}", "(".repeat(n), ")".repeat(n));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {parens}"))),
        Err(vec!["E0005"])
    );
    let brackets = format!("{}theta{}", "[".repeat(n), "]".repeat(n));
    assert_eq!(
        compile_small_stack(model(&format!("let v = {brackets}"))),
        Err(vec!["E0005"])
    );
    let calls = format!("{}theta{}", "sin(".repeat(n), ")".repeat(n));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {calls}"))),
        Err(vec!["E0005"])
    );
    let powers = format!("{}theta", "2^".repeat(n));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {powers}"))),
        Err(vec!["E0005"])
    );
    let fields = format!("[theta, 0, 0]{}", ".x".repeat(n));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {fields}"))),
        Err(vec!["E0005"])
    );
}

#[test]
fn many_signs_cancel() {
    let signs = format!("{}theta^2", "-".repeat(100_000));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {signs}"))),
        Ok(())
    );
    let signs = format!("-{}theta^2", "+-".repeat(50_000));
    assert_eq!(
        compile_small_stack(model(&format!("potential U = {signs}"))),
        Ok(())
    );
}

#[test]
fn chains_of_definitions() {
    // Each name used before its definition: lowered by recursion, which is
    // bounded.
    let n = 3000;
    let backwards = format!(
        "let a0 = theta\npotential U = a{n}\n{}",
        (1..=n)
            .rev()
            .map(|k| format!("let a{k} = sin(a{})", k - 1))
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert_eq!(compile_small_stack(model(&backwards)), Err(vec!["E0005"]));
    // A few hundred used before their definitions are fine.
    let n = 200;
    let backwards = format!(
        "let a0 = theta\npotential U = a{n}\n{}",
        (1..=n)
            .rev()
            .map(|k| format!("let a{k} = sin(a{})", k - 1))
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert_eq!(compile_small_stack(model(&backwards)), Ok(()));
    // Forwards: no recursion, but the substituted expression gets deep.
    let n = 6000;
    let forwards = format!(
        "let a0 = theta\n{}\npotential U = a{n}",
        join(n, |k| format!("let a{k} = sin(a{})", k - 1), "\n")
    );
    assert_eq!(compile_small_stack(model(&forwards)), Err(vec!["E0005"]));
    // A long cycle.
    let n = 300;
    let cycle = format!(
        "potential U = a1\n{}\nlet a{n} = a1",
        join(n - 1, |k| format!("let a{k} = sin(a{})", k + 1), "\n")
    );
    assert_eq!(compile_small_stack(model(&cycle)), Err(vec!["E0103"]));
}

#[test]
fn a_potential_summing_thousands_of_parameters_compiles() {
    // U = ½ (Σ p_k) x²: r = −(Σ p_k) x, ∂r/∂p_k = −x for every k.
    let n = 5000;
    let params = join(n, |k| format!("param p{k} = {k}"), "\n");
    let sum = join(n, |k| format!("p{k}"), " + ");
    let src = format!(
        "spin w\ncoord x rate dx\nparam m = 1\n{params}\nkinetic T = 0.5*m*dx^2\npotential U = 0.5*({sum})*x^2\n"
    );
    let m = rotor_gen::compile_str("sum", "sum.rotor", &src).unwrap_or_else(|e| panic!("{e}"));
    let x = 0.25;
    let mut inputs = vec![x, 0.0, 1.0];
    inputs.extend((1..=n).map(|k| k as f64));
    let r = m.residual.eval_vec(&inputs);
    let total: f64 = (1..=n).map(|k| k as f64).sum();
    assert!((r[0] + total * x).abs() <= 1e-12 * total * x, "{}", r[0]);
    let rp = m.residual_params.eval_vec(&inputs);
    assert_eq!(rp.len(), n + 1);
    assert_eq!(rp[0], 0.0, "∂r/∂m at rest");
    assert!(rp[1..].iter().all(|&v| v == -x));
}

/// The codes of a model file's diagnostics, warnings included (empty: it
/// compiles cleanly).
fn codes_of(src: &str) -> Vec<&'static str> {
    match rotor_gen::compile_str("many", "many.rotor", src) {
        Ok(m) => m.warnings.iter().map(|d| d.code).collect(),
        Err(e) => e.diags.iter().map(|d| d.code).collect(),
    }
}

#[test]
fn checks_on_rates_and_spin_hold_past_127_symbols() {
    // Symbols past the first 127 share one dependency bit: the checks that
    // an expression is free of the rates or the spin must not take one of
    // them for another. 200 parameters (k1 … k200) come first, so the coordinates,
    // rates and spin are all past 127.
    let params = join(200, |k| format!("param k{k} = 1"), "\n");
    let head = format!(
        "model \"many\"\nparam m = 1\n{params}\nspin w\ncoord x rate dx start 1e-4\ncoord y rate dy\n"
    );
    let good = format!(
        "{head}kinetic T = 0.5*m*(dx^2 + dy^2)\npotential U = 0.5*(k1 - m*w^2)*x^2 + 0.5*k200*y^2\n"
    );
    assert_eq!(codes_of(&good), Vec::<&str>::new());
    let derived = format!(
        "{head}derived K = 2*k200\nkinetic T = 0.5*m*(dx^2 + dy^2)\npotential U = 0.5*(K - m*w^2)*x^2\n"
    );
    assert_eq!(codes_of(&derived), Vec::<&str>::new());
    // A spin past 127 that nothing uses is seen as unused.
    let unused = good.replace("(k1 - m*w^2)", "k1");
    assert_eq!(codes_of(&unused), ["W0003"]);
    // And they still see the rates and the spin that are there.
    let rate_in_u = format!("{good}potential U2 = k2*dx*x\n");
    assert!(
        codes_of(&rate_in_u).contains(&"E0116"),
        "{:?}",
        codes_of(&rate_in_u)
    );
    let spin_in_derived = format!(
        "{head}derived K = 2*k200*w\nkinetic T = 0.5*m*(dx^2 + dy^2)\npotential U = 0.5*K*x^2\n"
    );
    assert!(codes_of(&spin_in_derived).contains(&"E0109"));
    let no_rates = format!("{good}kinetic T2 = 0.5*m*x^2\n");
    assert!(
        codes_of(&no_rates).contains(&"W0001"),
        "{:?}",
        codes_of(&no_rates)
    );
}
