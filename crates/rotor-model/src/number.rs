//! Numbers as the tool writes them, in messages and in CSV files: each in
//! its shortest form that reads back to the same `f64` bit for bit, with an
//! exponent when that is shorter (`0.025`, `6.688036626248395e-16`, `1e6`,
//! `1e300` rather than 301 digits); non-finite values as `NaN`, `inf`, `-inf`.

use std::fmt::{self, Write as _};

/// A number displayed in that form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_short(f, self.0)
    }
}

/// Write `v` to `out` in that form, allocating nothing.
pub fn write_short<W: fmt::Write>(out: &mut W, v: f64) -> fmt::Result {
    if !v.is_finite() {
        return out.write_str(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        });
    }
    // `{:e}` gives the shortest round-trip digits d.ddd and the exponent;
    // the plain decimal with the same digits is written when not longer.
    let mut buf = Buf([0; 32], 0);
    let _ = write!(buf, "{v:e}");
    let sci = buf.as_str();
    let (mantissa, exp) = sci.split_once('e').unwrap_or((sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let (neg, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => (true, m),
        None => (false, mantissa),
    };
    let (d0, rest) = mantissa.split_at(1);
    let rest = rest.strip_prefix('.').unwrap_or(rest);
    let nd = 1 + rest.len() as i32;
    let plain_len = if exp >= 0 {
        if nd <= exp + 1 { exp + 1 } else { nd + 1 }
    } else {
        1 - exp + nd
    };
    if plain_len > mantissa.len() as i32 + 1 + exp_len(exp) {
        return out.write_str(sci);
    }
    if neg {
        out.write_char('-')?;
    }
    if exp >= 0 {
        let int_digits = (exp + 1) as usize;
        out.write_str(d0)?;
        if nd as usize <= int_digits {
            out.write_str(rest)?;
            write_zeros(out, int_digits - nd as usize)?;
        } else {
            out.write_str(&rest[..int_digits - 1])?;
            out.write_char('.')?;
            out.write_str(&rest[int_digits - 1..])?;
        }
    } else {
        out.write_str("0.")?;
        write_zeros(out, (-exp - 1) as usize)?;
        out.write_str(d0)?;
        out.write_str(rest)?;
    }
    Ok(())
}

/// A stack buffer for one formatted number (`{:e}` of an f64 is at most
/// 24 bytes), so that formatting allocates nothing.
struct Buf([u8; 32], usize);

impl Buf {
    fn as_str(&self) -> &str {
        std::str::from_utf8(&self.0[..self.1]).unwrap_or("NaN")
    }
}

impl fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.1 + s.len();
        if end > self.0.len() {
            return Err(fmt::Error);
        }
        self.0[self.1..end].copy_from_slice(s.as_bytes());
        self.1 = end;
        Ok(())
    }
}

/// Characters of the exponent as `{:e}` writes it (`-16` is 3).
fn exp_len(e: i32) -> i32 {
    let digits = if e.unsigned_abs() >= 100 {
        3
    } else if e.unsigned_abs() >= 10 {
        2
    } else {
        1
    };
    digits + i32::from(e < 0)
}

fn write_zeros<W: fmt::Write>(out: &mut W, n: usize) -> fmt::Result {
    (0..n).try_for_each(|_| out.write_char('0'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fmt(v: f64) -> String {
        Num(v).to_string()
    }

    #[test]
    fn examples() {
        for (v, want) in [
            (0.0, "0"),
            (-0.0, "-0"),
            (0.025, "0.025"),
            (10.0, "10"),
            (100.0, "100"),
            (1000.0, "1e3"),
            (1.5, "1.5"),
            (-2.5e-7, "-2.5e-7"),
            (6.688036626248395e-16, "6.688036626248395e-16"),
            (123456.789, "123456.789"),
            (1e300, "1e300"),
            (f64::MIN_POSITIVE, "2.2250738585072014e-308"),
            (5e-324, "5e-324"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(fmt(v), want, "{v:e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        /// Any finite bit pattern reads back to itself, in a form no longer
        /// than both of Rust's shortest round-trip forms.
        #[test]
        fn round_trips_bit_for_bit(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let s = fmt(v);
            let back: f64 = s.parse().expect("parses");
            prop_assert_eq!(back.to_bits(), v.to_bits(), "{}", s);
            prop_assert!(s.len() <= format!("{v}").len().min(format!("{v:e}").len()), "{}", s);
        }
    }
}
