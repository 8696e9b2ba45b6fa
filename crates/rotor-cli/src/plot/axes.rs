//! Axis ranges and tick labels.

use anyhow::{Result, bail};

/// A finite, non-empty axis range, padded when it is a single value.
pub(super) fn axis(lo: f64, hi: f64, what: &str) -> Result<(f64, f64)> {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    };
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite() && hi > lo) {
        bail!("plot: the {what} axis range {lo}..{hi} is not finite");
    }
    Ok((lo, hi))
}

/// Tick labels for an axis spanning `lo..hi`: plain decimals when the
/// axis reaches 0.01 in magnitude, a short mantissa and exponent otherwise
/// (`-5e-4`, `1.5e-3`); `0` for a tick at zero up to round-off.
pub(super) fn ticker(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let big = lo.abs().max(hi.abs());
    let zero = 1e-9 * (hi - lo).abs();
    move |&v: &f64| {
        if v.abs() <= zero {
            return "0".into();
        }
        label(v, (1e-2..1e5).contains(&big))
    }
}

/// Tick labels for a log axis: each value on its own, plain decimals from
/// 0.01 to 1e5, a short mantissa and exponent otherwise (`1e-8`).
pub(super) fn log_ticker(v: &f64) -> String {
    label(*v, (1e-2..1e5).contains(&v.abs()))
}

/// `v` as a tick label: a plain decimal of at most four places (`plain`),
/// or a mantissa of at most two and the exponent; no trailing zeros.
fn label(v: f64, plain: bool) -> String {
    if plain {
        let s = format!("{v:.4}");
        return s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    let s = format!("{v:.2e}");
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{e}")
}

/// A log axis over whole decades covering `lo..hi` (both > 0), so that the
/// ticks are the decades and never repeat.
pub(super) fn decades(lo: f64, hi: f64, what: &str) -> Result<(f64, f64)> {
    let a = 10f64.powf(lo.log10().floor());
    let b = 10f64.powf(hi.log10().ceil());
    let b = if b > a { b } else { a * 10.0 };
    if !(a > 0.0 && b.is_finite()) {
        bail!("plot: the {what} axis range {lo}..{hi} cannot be drawn on a log scale");
    }
    Ok((a, b))
}

/// The largest "nice" number (1, 2 or 5 × 10^k) not above `x`.
pub(super) fn nice_below(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_short() {
        let t = ticker(-0.02, 0.02);
        assert_eq!(t(&3.47e-18), "0");
        assert_eq!(t(&-0.009999999999999998), "-0.01");
        assert_eq!(t(&0.02), "0.02");
        let t = ticker(-3e-3, 2e-4);
        assert_eq!(t(&-0.0005), "-5e-4");
        assert_eq!(t(&1.5e-3), "1.5e-3");
        let t = ticker(0.0, 21.0);
        assert_eq!(t(&2.5), "2.5");
        assert_eq!(t(&20.0), "20");
    }
}
