//! JSON helpers shared by the `--json` outputs. Numbers stay JSON numbers:
//! a value that is not finite (a parameter set to `inf`) is `null`, and the
//! object `nonfinite` beside it gives such values by name as the strings
//! "inf", "-inf" or "nan".

use serde_json::{Map, Value, json};

/// The help line of every `--json` option.
pub const HELP: &str = "Print one JSON object instead of text. Numbers that are not finite \
     (e.g. Q=inf) are null, and the object `nonfinite` gives them by name as \"inf\" or \"-inf\". \
     A failed run prints {\"error\": MESSAGE} and exits nonzero";

/// A non-finite value's name: "inf", "-inf" or "nan".
fn nonfinite_name(v: f64) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// The parameters and the derived parameters as two JSON objects by name,
/// and the `nonfinite` object of the values among them that are not finite.
pub fn param_map(
    info: &rotor_sim::ModelInfo,
    params: &[f64],
    derived: &[(String, f64)],
) -> (Value, Value, Value) {
    let mut nonfinite = Map::new();
    let mut num = |name: &str, v: f64| {
        if !v.is_finite() {
            nonfinite.insert(name.to_string(), json!(nonfinite_name(v)));
        }
        json!(v)
    };
    let p: Map<String, Value> = info
        .params
        .iter()
        .zip(params)
        .map(|(pi, &v)| (pi.name.clone(), num(&pi.name, v)))
        .collect();
    let d: Map<String, Value> = derived
        .iter()
        .map(|(n, v)| (n.clone(), num(n, *v)))
        .collect();
    (Value::Object(p), Value::Object(d), Value::Object(nonfinite))
}

/// A row-major `n × n` matrix as an array of rows.
pub fn rows(n: usize, v: &[f64]) -> Value {
    Value::Array((0..n).map(|i| json!(v[i * n..(i + 1) * n])).collect())
}

/// A row-major `r × c` matrix as an array of `r` rows.
pub fn matrix(r: usize, c: usize, v: &[f64]) -> Value {
    Value::Array((0..r).map(|i| json!(v[i * c..(i + 1) * c])).collect())
}

/// The object a failed `--json` run prints.
pub fn error(message: &str) -> String {
    json!({ "error": message }).to_string()
}
