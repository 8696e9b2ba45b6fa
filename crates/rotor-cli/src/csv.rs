//! CSV numbers: each in its shortest form that reads back to the same
//! `f64` bit for bit, with an exponent when that is shorter (`0.025`,
//! `6.688036626248395e-16`, `1e6`); non-finite values as `NaN`, `inf`,
//! `-inf`.

use std::fmt::Write as _;

/// Append `v` to `out`.
pub fn push(out: &mut String, v: f64) {
    if !v.is_finite() {
        out.push_str(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        });
        return;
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
        out.push_str(sci);
        return;
    }
    if neg {
        out.push('-');
    }
    if exp >= 0 {
        let int_digits = (exp + 1) as usize;
        out.push_str(d0);
        if nd as usize <= int_digits {
            out.push_str(rest);
            out.extend(std::iter::repeat_n('0', int_digits - nd as usize));
        } else {
            out.push_str(&rest[..int_digits - 1]);
            out.push('.');
            out.push_str(&rest[int_digits - 1..]);
        }
    } else {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-exp - 1) as usize));
        out.push_str(d0);
        out.push_str(rest);
    }
}

/// A stack buffer for one formatted number (`{:e}` of an f64 is at most
/// 24 bytes), so that formatting allocates nothing.
struct Buf([u8; 32], usize);

impl Buf {
    fn as_str(&self) -> &str {
        std::str::from_utf8(&self.0[..self.1]).unwrap_or("NaN")
    }
}

impl std::fmt::Write for Buf {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.1 + s.len();
        if end > self.0.len() {
            return Err(std::fmt::Error);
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

/// `v` in the same short form, as a string (for messages).
pub fn short(v: f64) -> String {
    let mut s = String::new();
    push(&mut s, v);
    s
}

/// One CSV line of numbers after a leading field: `,v1,v2,…`.
pub fn push_fields(out: &mut String, vs: impl IntoIterator<Item = f64>) {
    for v in vs {
        out.push(',');
        push(out, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fmt(v: f64) -> String {
        let mut s = String::new();
        push(&mut s, v);
        s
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
