//! The bundled models declare physically valid ranges for their parameters,
//! and `ModelInfo::check_param` holds values to them on the generated and
//! the interpreted path alike.

use rotor_sim::Model;

const INF: f64 = f64::INFINITY;

fn models(name: &str) -> [Box<dyn Model>; 2] {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.rotor"));
    let interpreted =
        rotor::interp::InterpretedModel::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    [
        rotor::bundled_model(name).expect("bundled"),
        Box::new(interpreted),
    ]
}

#[test]
fn every_parameter_has_a_range_that_holds_its_default() {
    for name in rotor::bundled_names() {
        for m in models(name) {
            let info = m.info();
            for p in &info.params {
                assert!(p.range.is_some(), "{name}: `{}` has no range", p.name);
            }
            assert_eq!(info.check_params(&info.default_params()), Ok(()), "{name}");
        }
    }
}

#[test]
fn unphysical_damping_is_rejected() {
    for name in rotor::bundled_names() {
        for m in models(name) {
            let info = m.info();
            // The models with a suspension loss (all but the Stodola–Green and
            // bearing models, which have viscous dampers only) declare Q.
            if let Some(q) = info.param_index("Q") {
                // Q = 0 is infinite loss, Q < 0 is gain; Q = inf is no rotating damping.
                for bad in [0.0, -5.0, -INF, f64::NAN] {
                    let e = info.check_param(q, bad).expect_err("rejected");
                    let msg = e.to_string();
                    assert!(msg.contains("`Q`") && msg.contains("(0, inf]"), "{msg}");
                }
                assert_eq!(info.check_param(q, INF), Ok(()));
                assert_eq!(info.check_param(q, 1e-3), Ok(()));
            }
            let dampers = ["Gamma_NR", "c_nr", "c", "c_X", "c_Y", "c_r"];
            for damping in dampers {
                if let Some(k) = info.param_index(damping) {
                    assert!(info.check_param(k, -1.0).is_err(), "{name}: {damping}");
                    assert_eq!(info.check_param(k, 0.0), Ok(()));
                }
            }
            assert!(
                info.param_index("Q").is_some()
                    || dampers.iter().any(|d| info.param_index(d).is_some()),
                "{name}: no damping parameter"
            );
            if let Some(eps) = info.param_index("eps") {
                for ok in [-1.0, 0.0, 1e10] {
                    assert_eq!(info.check_param(eps, ok), Ok(()));
                }
                assert!(info.check_param(eps, INF).is_err());
            }
        }
    }
}

#[test]
fn masses_and_lengths_are_positive() {
    for name in rotor::bundled_names() {
        for m in models(name) {
            let info = m.info();
            for p in &info.params {
                let is_mass = p.unit == "g";
                let is_length = p.name.starts_with("L_") || p.name == "L" || p.name == "l";
                if is_mass || is_length {
                    let k = info.param_index(&p.name).unwrap();
                    assert!(info.check_param(k, 0.0).is_err(), "{name}: {}", p.name);
                    assert!(info.check_param(k, -1.0).is_err(), "{name}: {}", p.name);
                    assert_eq!(info.check_param(k, 1.0), Ok(()), "{name}: {}", p.name);
                }
            }
        }
    }
}
