//! A force at several points is one source whose generalized force is the
//! sum of its parts; `active` marks it, and a malformed list is an error.

use rotor_gen::compile_str;

fn model(forces: &str) -> String {
    format!(
        "model \"pair\"\nunits si\nparam m = 1 in (0, inf)\nparam k = 3 in (0, inf)\n\
         param c = 0.5 in [0, inf)\nspin w\ncoord x rate dx\ncoord y rate dy\n\
         let A = [x, 0, 0]\nlet B = [y, 0, 0]\nlet F = -k*(A - B) - c*(dt(A) - dt(B))\n\
         kinetic T = 0.5*m*(dx^2 + dy^2)\npotential U = 0.5*k*(x^2 + y^2) + 0*w\n{forces}\n"
    )
}

#[test]
fn a_force_at_two_points_is_the_sum_of_two_forces_and_one_source() {
    let one = compile_str(
        "one",
        "one.rotor",
        &model("force pair at A = F, at B = -1*F active"),
    )
    .unwrap_or_else(|e| panic!("{}", e.render()));
    let two = compile_str(
        "two",
        "two.rotor",
        &model("force pair_a at A = F\nforce pair_b at B = -1*F"),
    )
    .unwrap_or_else(|e| panic!("{}", e.render()));
    assert_eq!(one.meta.damping, ["pair"]);
    assert_eq!(one.meta.active, ["pair"]);
    assert_eq!(two.meta.damping, ["pair_a", "pair_b"]);
    assert!(two.meta.active.is_empty());
    let input = [0.1, -0.2, 3.0, 1.0, 3.0, 0.5];
    let (a, b) = (one.matrices.eval_vec(&input), two.matrices.eval_vec(&input));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-15 * y.abs().max(1.0), "{x} vs {y}");
    }
    // The one source's part of B1 is the two sources' parts together.
    let (pa, pb) = (one.damping.eval_vec(&input), two.damping.eval_vec(&input));
    let n2 = pa.len();
    for k in 0..n2 {
        assert!((pa[k] - (pb[k] + pb[n2 + k])).abs() <= 1e-15);
    }
}

#[test]
fn a_point_list_without_at_is_an_error_at_the_comma() {
    let e = compile_str("bad", "bad.rotor", &model("force pair at A = F, B = -1*F"))
        .expect_err("must not compile");
    let text = e.render();
    assert!(text.contains("`at POINT` after the comma"), "{text}");
    assert!(text.contains("bad.rotor:14:"), "{text}");
}
