//! JSON helpers shared by the `--json` outputs.

use serde_json::{Map, Value, json};

/// A number as JSON; non-finite values as the strings "inf" and "-inf".
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        json!(if v > 0.0 { "inf" } else { "-inf" })
    }
}

/// The parameters and the derived parameters, as two JSON objects by name.
pub fn param_map(
    info: &rotor_sim::ModelInfo,
    params: &[f64],
    derived: &[(String, f64)],
) -> (Value, Value) {
    let p: Map<String, Value> = info
        .params
        .iter()
        .zip(params)
        .map(|(pi, &v)| (pi.name.clone(), num(v)))
        .collect();
    let d: Map<String, Value> = derived.iter().map(|(n, v)| (n.clone(), num(*v))).collect();
    (Value::Object(p), Value::Object(d))
}

/// A row-major `n × n` matrix as an array of rows.
pub fn rows(n: usize, v: &[f64]) -> Value {
    Value::Array((0..n).map(|i| json!(v[i * n..(i + 1) * n])).collect())
}
