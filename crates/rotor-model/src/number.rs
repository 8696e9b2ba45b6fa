//! Numbers as the tool writes them, in messages and in CSV files: each in
//! its shortest form that reads back to the same `f64` bit for bit, with an
//! exponent when that is shorter (`0.025`, `6.688036626248395e-16`, `1e6`,
//! `1e300` rather than 301 digits); non-finite values as `NaN`, `inf`, `-inf`.

use std::fmt;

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
    let mut zmij = zmij::Buffer::new();
    let text = zmij.format_finite(v);
    let Some(rewrite) = rewrite(text.as_bytes()) else {
        return out.write_str(text);
    };
    let mut line = Line {
        buf: [0; 32],
        len: 0,
    };
    if v.is_sign_negative() {
        line.push(b'-');
    }
    match rewrite {
        Rewrite::Exponent { digits, exp } => line.exponent(digits, exp),
        Rewrite::Digits => {
            let d = Digits::read(text.as_bytes());
            let digits = &d.buf[..d.len];
            let (nd, exp) = (d.len as i32, d.exp);
            let plain_len = if exp >= 0 {
                if nd <= exp + 1 { exp + 1 } else { nd + 1 }
            } else {
                1 - exp + nd
            };
            // d.ddd and the exponent, when that is shorter than the plain decimal.
            if plain_len > exponent_len(nd, exp) {
                line.exponent(digits, exp);
            } else if exp >= 0 {
                let int_digits = (exp + 1) as usize;
                if digits.len() <= int_digits {
                    line.extend(digits);
                    line.zeros(int_digits - digits.len());
                } else {
                    line.extend(&digits[..int_digits]);
                    line.push(b'.');
                    line.extend(&digits[int_digits..]);
                }
            } else {
                line.extend(b"0.");
                line.zeros((-exp - 1) as usize);
                line.extend(digits);
            }
        }
    }
    out.write_str(line.as_str())
}

/// How the text `zmij` writes is made the form above, when it is not that
/// form already.
enum Rewrite<'a> {
    /// `0.00ddd` whose exponent form is shorter: its significant digits
    /// `ddd` and the exponent of the first.
    Exponent { digits: &'a [u8], exp: i32 },
    /// Anything else: integers (`1000.0`), exponents above 1e15 (`1e+16`):
    /// its digits read in full.
    Digits,
}

/// `None` when the text `zmij` writes is already the form above, as it is
/// for most numbers: an exponent form below 1e-5, where it is always the
/// shorter; a plain decimal with digits on both sides of the point, shorter
/// than any exponent form; and `0.00ddd` where that is not longer than
/// `d.dde-3`. Otherwise how to make it so.
fn rewrite(text: &[u8]) -> Option<Rewrite<'_>> {
    let t = text.strip_prefix(b"-").unwrap_or(text);
    // An exponent is at most `e-324`: its `e` is among the last 5 bytes.
    let tail = &t[t.len().saturating_sub(5)..];
    if let Some(e) = tail.iter().position(|&b| b == b'e') {
        return (tail.get(e + 1) != Some(&b'-')).then_some(Rewrite::Digits);
    }
    if t.ends_with(b".0") {
        return Some(Rewrite::Digits);
    }
    match t.strip_prefix(b"0.") {
        None => None,
        Some(frac) => {
            let zeros = frac.iter().take_while(|&&b| b == b'0').count();
            let digits = &frac[zeros..];
            let exp = -(zeros as i32) - 1;
            (t.len() as i32 > exponent_len(digits.len() as i32, exp))
                .then_some(Rewrite::Exponent { digits, exp })
        }
    }
}

/// Characters of `d.ddde-X` for `nd` digits and the exponent `exp`.
fn exponent_len(nd: i32, exp: i32) -> i32 {
    nd + i32::from(nd > 1) + 1 + exp_len(exp)
}

/// A finite number's shortest round-trip digits: the significant
/// digits without leading or trailing zeros (`0` for zero), and the decimal
/// exponent of the first digit.
struct Digits {
    buf: [u8; 24],
    len: usize,
    exp: i32,
}

impl Digits {
    /// Read them off the text `zmij` writes: `1.0`, `0.001`, `123456.0`,
    /// `1.25e-7`, `1e+16` (at most 17 digits and 24 bytes).
    fn read(text: &[u8]) -> Self {
        let neg = text.first() == Some(&b'-');
        let mut d = Digits {
            buf: [0; 24],
            len: 0,
            exp: 0,
        };
        let (mut seen, mut leading_zeros, mut int_len) = (0, 0, None);
        let mut i = usize::from(neg);
        while let Some(&c) = text.get(i) {
            match c {
                b'.' => int_len = Some(seen),
                b'e' => break,
                b'0' if d.len == 0 => leading_zeros += 1,
                _ if d.len < d.buf.len() => {
                    d.buf[d.len] = c;
                    d.len += 1;
                }
                _ => {}
            }
            seen += usize::from(c != b'.');
            i += 1;
        }
        let mut exp = 0i32;
        let exp_neg = text.get(i + 1) == Some(&b'-');
        for &c in text.iter().skip(i + 1) {
            if c.is_ascii_digit() {
                exp = 10 * exp + i32::from(c - b'0');
            }
        }
        while d.len > 1 && d.buf[d.len - 1] == b'0' {
            d.len -= 1;
        }
        if d.len == 0 {
            d.buf[0] = b'0';
            d.len = 1;
        } else {
            let int_len = int_len.unwrap_or(seen) as i32;
            d.exp = int_len - leading_zeros - 1 + if exp_neg { -exp } else { exp };
        }
        d
    }
}

/// The text of one number, built on the stack and written out at once.
struct Line {
    buf: [u8; 32],
    len: usize,
}

impl Line {
    fn push(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = b;
            self.len += 1;
        }
    }

    fn extend(&mut self, bytes: &[u8]) {
        bytes.iter().for_each(|&b| self.push(b));
    }

    /// `d.ddd` of `digits` and the exponent `exp`, as `{:e}` writes it.
    fn exponent(&mut self, digits: &[u8], exp: i32) {
        let Some((first, rest)) = digits.split_first() else {
            return;
        };
        self.push(*first);
        if !rest.is_empty() {
            self.push(b'.');
            self.extend(rest);
        }
        self.push(b'e');
        if exp < 0 {
            self.push(b'-');
        }
        let e = exp.unsigned_abs();
        if e >= 100 {
            self.push(b'0' + (e / 100) as u8);
        }
        if e >= 10 {
            self.push(b'0' + (e / 10 % 10) as u8);
        }
        self.push(b'0' + (e % 10) as u8);
    }

    fn zeros(&mut self, n: usize) {
        (0..n).for_each(|_| self.push(b'0'));
    }

    fn as_str(&self) -> &str {
        std::str::from_utf8(&self.buf[..self.len]).unwrap_or("NaN")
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

    /// The same form built from Rust's own shortest round-trip digits
    /// (`{:e}`), an independent source of the digits `zmij` gives.
    fn from_std(v: f64) -> String {
        let sci = format!("{v:e}");
        let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
        let exp: i32 = exp.parse().unwrap_or(0);
        let (neg, mantissa) = match mantissa.strip_prefix('-') {
            Some(m) => ("-", m),
            None => ("", mantissa),
        };
        let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
        let nd = digits.len() as i32;
        let plain = if exp >= nd - 1 {
            format!("{digits}{}", "0".repeat((exp - nd + 1) as usize))
        } else if exp >= 0 {
            let (i, f) = digits.split_at(exp as usize + 1);
            format!("{i}.{f}")
        } else {
            format!("0.{}{digits}", "0".repeat((-exp - 1) as usize))
        };
        let shortest = if plain.len() > mantissa.len() + 1 + exp_len(exp) as usize {
            format!("{mantissa}e{exp}")
        } else {
            plain
        };
        format!("{neg}{shortest}")
    }

    #[test]
    fn powers_of_ten_and_their_neighbours() {
        for e in -324..=308 {
            let p: f64 = format!("1e{e}").parse().unwrap();
            for v in [
                p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits().max(1) - 1),
            ] {
                if v.is_finite() {
                    assert_eq!(fmt(v), from_std(v), "{v:e}");
                    assert_eq!(fmt(-v), from_std(-v), "{v:e}");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        /// The digits are Rust's own shortest round-trip ones, except where
        /// the value lies exactly halfway between two shortest candidates:
        /// there Rust rounds the last digit up and `zmij` to even.
        #[test]
        fn same_digits_as_std(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let (ours, std) = (fmt(v), from_std(v));
            if ours != std {
                prop_assert_eq!(ours.len(), std.len());
                let k = ours.bytes().zip(std.bytes()).position(|(a, b)| a != b).unwrap();
                // Only the last digit differs: what follows it is the exponent, if any.
                prop_assert!(ours[k + 1..] == std[k + 1..] && ours[k + 1..].split('e').next() == Some(""), "{} {}", ours, std);
                prop_assert_eq!(ours.as_bytes()[k] + 1, std.as_bytes()[k]);
                prop_assert_eq!((ours.as_bytes()[k] - b'0') % 2, 0);
            }
        }

        /// Integers and short decimals, where the plain form is chosen.
        #[test]
        fn same_as_std_on_short_decimals(m in -1_000_000_000i64..1_000_000_000, e in -12i32..12) {
            let v: f64 = format!("{m}e{e}").parse().unwrap();
            prop_assert_eq!(fmt(v), from_std(v));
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
