//! Modes in words: kinetic-energy shares by body that add up to one and do
//! not depend on the coordinates (the paper's angles against the tilt
//! coordinates, the same physics), and the differential/common labels of the
//! GGG modes (the paper: the differential mode is the low one, ≈ 0.09 Hz in
//! the laboratory; the two pairs near 0.91 and 1.27 Hz are common).

use rotor_sim::naming::{Label, characterize};
use rotor_sim::{EquilibriumOptions, ModeOptions, Model, modes_at};

/// A mode's signed laboratory frequency, label and kinetic-energy shares.
type Named = (f64, Option<Label>, Vec<(String, f64)>);

fn named(name: &str, nu: f64) -> Vec<Named> {
    let model: Box<dyn Model> = rotor::bundled_model(name).expect("bundled");
    let m = model.as_ref();
    let p = m.info().default_params();
    let eq = rotor_sim::solve_equilibrium(
        m,
        nu,
        &p,
        &m.info().initial_guess,
        &EquilibriumOptions::default(),
    )
    .expect("equilibrium");
    let modes = modes_at(m, &eq, &p, &ModeOptions::default()).expect("modes");
    let chars = characterize(m, &eq.q, &p, &modes);
    modes
        .modes
        .iter()
        .zip(chars)
        .map(|(md, c)| {
            let big = c.shape.iter().map(|z| z.norm()).fold(0.0, f64::max);
            assert!((big - 1.0).abs() < 1e-15, "shape scaled to 1: {big}");
            (md.freq_hz, c.label, c.energy_shares)
        })
        .collect()
}

#[test]
fn energy_shares_add_up_and_do_not_depend_on_the_coordinates() {
    for nu in [0.4, 2.0] {
        let polar = named("ggg", nu);
        let tilt = named("ggg-tilt", nu);
        assert_eq!(polar.len(), tilt.len());
        for (a, b) in polar.iter().zip(&tilt) {
            assert!((a.0 - b.0).abs() < 1e-9, "same modes: {} vs {}", a.0, b.0);
            let names: Vec<&str> = a.2.iter().map(|s| s.0.as_str()).collect();
            assert_eq!(names, ["T_a", "T_o", "T_i"]);
            let sum: f64 = a.2.iter().map(|s| s.1).sum();
            assert!((sum - 1.0).abs() < 1e-12, "shares add up to 1: {sum}");
            for (x, y) in a.2.iter().zip(&b.2) {
                assert!(
                    (x.1 - y.1).abs() < 1e-8,
                    "ν = {} Hz, {}: {} (angles) vs {} (tilts)",
                    a.0,
                    x.0,
                    x.1,
                    y.1
                );
            }
            assert_eq!(a.1, b.1, "same label in both charts at ν = {}", a.0);
        }
    }
}

#[test]
fn the_ggg_differential_mode_is_the_low_one() {
    for (nu_lab, label, shares) in named("ggg-tilt", 2.0) {
        let want = if nu_lab.abs() < 0.1 || (nu_lab - 4.0).abs() < 0.1 {
            // ±0.0895 Hz in the laboratory, and its mirror images 2ν_s ± … in
            // the signed convention: the differential pair.
            Label::Differential
        } else {
            Label::Common
        };
        assert_eq!(label, Some(want), "mode at {nu_lab} Hz");
        if want == Label::Differential {
            // The cylinders share the energy equally, the arm almost none.
            assert!((shares[1].1 - shares[2].1).abs() < 0.02, "{shares:?}");
            assert!(shares[0].1 < 0.02, "{shares:?}");
        }
    }
}
