//! CSV numbers, in the form of [`rotor_sim::Num`]: the shortest that reads
//! back to the same `f64` bit for bit, with an exponent when that is
//! shorter; non-finite values as `NaN`, `inf`, `-inf`.

/// Append `v` to `out`.
pub fn push(out: &mut String, v: f64) {
    // Writing to a `String` cannot fail.
    let _ = rotor_sim::number::write_short(out, v);
}

/// One CSV line of numbers after a leading field: `,v1,v2,…`.
pub fn push_fields(out: &mut String, vs: impl IntoIterator<Item = f64>) {
    for v in vs {
        out.push(',');
        push(out, v);
    }
}
