//! A readable normal form for printing: every expression becomes a
//! polynomial (with integer, possibly negative, exponents) in *atoms* —
//! symbols and calls such as `sin(x)` or `sqrt(1 - x^2)` whose arguments are
//! themselves in normal form — and is then written back with its shared
//! factors pulled out.
//!
//! * Constants are folded and like terms collected (products are expanded;
//!   a product or power too large to expand stays a factor).
//! * `sin(a)^2 + cos(a)^2` with equal coefficients becomes `1`.
//! * The shared factors of a sum (the common atoms at their lowest power and
//!   the rational content of the coefficients) are pulled out, and terms
//!   can be collected by the powers of chosen symbols (e.g. a spin rate).
//!
//! The result is a [`Form`], a small tree that prints as infix in the
//! model-file syntax ([`Form::to_infix`]) or as LaTeX ([`Form::to_latex`]).
//! Everything is deterministic: terms are ordered by degree and then by the
//! arena order of their atoms (symbols in the order they were created).

mod normal;
mod poly;
mod print;

pub use print::latex_symbol;

/// An expression in readable normal form (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum Form {
    /// A real constant.
    Num(f64),
    /// A symbol, by name.
    Sym(String),
    /// A function of one argument: `sin`, `cos`, `sqrt`, `exp`, `ln`, `recip0`.
    Call(&'static str, Box<Form>),
    /// A real power `base^exponent`.
    Powf(Box<Form>, Box<Form>),
    /// A sum of terms (each a product, a number or an atom), in print order.
    Sum(Vec<Form>),
    /// `coef · Π factor^k` with non-zero integer `k`, in print order.
    Prod {
        /// The numeric coefficient.
        coef: f64,
        /// The factors and their exponents.
        factors: Vec<(Form, i32)>,
    },
}

impl Form {
    /// Whether every constant in it is finite (an infinite one prints as
    /// `1e999`, which no model file reads).
    pub fn constants_finite(&self) -> bool {
        match self {
            Form::Num(c) => c.is_finite(),
            Form::Sym(_) => true,
            Form::Call(_, a) => a.constants_finite(),
            Form::Powf(a, b) => a.constants_finite() && b.constants_finite(),
            Form::Sum(ts) => ts.iter().all(Form::constants_finite),
            Form::Prod { coef, factors } => {
                coef.is_finite() && factors.iter().all(|(f, _)| f.constants_finite())
            }
        }
    }

    /// Whether this is the number 0.
    pub fn is_zero(&self) -> bool {
        matches!(self, Form::Num(c) if *c == 0.0)
    }

    /// The value, with each symbol's value from `value(name)`.
    pub fn eval(&self, value: &dyn Fn(&str) -> f64) -> f64 {
        match self {
            Form::Num(c) => *c,
            Form::Sym(s) => value(s),
            Form::Call(f, a) => {
                let x = a.eval(value);
                match *f {
                    "sin" => x.sin(),
                    "cos" => x.cos(),
                    "sqrt" => x.sqrt(),
                    "exp" => x.exp(),
                    "ln" => x.ln(),
                    _ => crate::recip0(x),
                }
            }
            Form::Powf(a, b) => a.eval(value).powf(b.eval(value)),
            Form::Sum(ts) => ts.iter().map(|t| t.eval(value)).sum(),
            Form::Prod { coef, factors } => factors
                .iter()
                .fold(*coef, |acc, (f, k)| acc * f.eval(value).powi(*k)),
        }
    }

    /// Whether the printed form starts with a minus sign.
    pub(super) fn negative(&self) -> bool {
        match self {
            Form::Num(c) => *c < 0.0,
            Form::Prod { coef, .. } => *coef < 0.0,
            _ => false,
        }
    }

    pub(super) fn negated(&self) -> Form {
        match self {
            Form::Num(c) => Form::Num(-c),
            Form::Prod { coef, factors } => Form::Prod {
                coef: -coef,
                factors: factors.clone(),
            },
            other => Form::Prod {
                coef: -1.0,
                factors: vec![(other.clone(), 1)],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::{Ctx, Id};

    fn vals(name: &str) -> f64 {
        match name {
            "x" => 0.3,
            "y" => -1.7,
            "z" => 2.2,
            "w" => 0.9,
            _ => 1.3,
        }
    }

    fn check_value(cx: &Ctx, e: Id, f: &Form) {
        let want = cx.eval(e, &|s| vals(&cx.symbol_name(s).unwrap_or_default()));
        let got = f.eval(&vals);
        assert!(
            (want - got).abs() <= 1e-13 * want.abs().max(1.0),
            "{} = {want}, form {} = {got}",
            cx.to_infix(e),
            f.to_infix()
        );
    }

    #[test]
    fn products_expand_and_like_terms_collect() {
        let cx = Ctx::new();
        let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
        // (x + y)^2 − (x − y)^2 = 4xy
        let e = (x + y) * (x + y) - (x - y) * (x - y);
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "4*x*y");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn shared_factors_and_rational_content_are_pulled_out() {
        let cx = Ctx::new();
        let (m, a, b) = (
            cx.ex(cx.symbol("m")),
            cx.ex(cx.symbol("a")),
            cx.ex(cx.symbol("b")),
        );
        let e = m * (3.0 * a * a + b * b) / 12.0;
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "m*(3*a^2 + b^2)/12");
        check_value(&cx, e.id, &f);
        let e2 = 2.0 * m * a + 2.0 * m * b * b;
        assert_eq!(cx.simplify(e2.id, &[]).to_infix(), "2*m*(b^2 + a)");
    }

    #[test]
    fn sin_squared_plus_cos_squared_is_one() {
        let cx = Ctx::new();
        let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
        let e = y * x.sin().powi(2) + y * x.cos().powi(2) + x;
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "x + y");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn constants_fold_through_calls() {
        let cx = Ctx::new();
        let x = cx.ex(cx.symbol("x"));
        let zero = cx.ex(cx.zero());
        // √(1 − 0²)·x + cos(0)·x = 2x
        let e = (1.0 - zero * zero).sqrt() * x + zero.cos() * x;
        assert_eq!(cx.simplify(e.id, &[]).to_infix(), "2*x");
        let s = (1.0 - x * x).sqrt();
        let f = cx.simplify(s.id, &[]);
        assert_eq!(f.to_infix(), "sqrt(1 - x^2)");
    }

    #[test]
    fn terms_collect_by_the_powers_of_a_chosen_symbol() {
        let cx = Ctx::new();
        let (a, b, w) = (
            cx.ex(cx.symbol("a")),
            cx.ex(cx.symbol("b")),
            cx.ex(cx.symbol("w")),
        );
        let e = -a - b + a * w * w - b * w * w * 3.0;
        let f = cx.simplify(e.id, &[w.id]);
        assert_eq!(f.to_infix(), "w^2*(a - 3*b) - (a + b)");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn quotients_print_with_one_slash() {
        let cx = Ctx::new();
        let (x, y, z) = (
            cx.ex(cx.symbol("x")),
            cx.ex(cx.symbol("y")),
            cx.ex(cx.symbol("z")),
        );
        let e = 3.0 * x / (4.0 * y * z * z);
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "3*x/(4*y*z^2)");
        check_value(&cx, e.id, &f);
        let g = cx.ex(cx.inv((x + y).id));
        let fg = cx.simplify(g.id, &[]);
        assert_eq!(fg.to_infix(), "1/(x + y)");
        check_value(&cx, g.id, &fg);
        assert_eq!(fg.to_latex(), "\\frac{1}{\\left(x + y\\right)}");
    }

    #[test]
    fn latex_names() {
        assert_eq!(latex_symbol("I_xi"), "I_{\\xi}");
        assert_eq!(latex_symbol("eps"), "\\varepsilon");
        assert_eq!(latex_symbol("Gamma_NR"), "\\Gamma_{\\mathrm{NR}}");
        assert_eq!(latex_symbol("R_I"), "R_{I}");
        let cx = Ctx::new();
        let (m, l) = (cx.ex(cx.symbol("m")), cx.ex(cx.symbol("L")));
        let xi = cx.ex(cx.symbol("I_xi"));
        let e = m * l * l + xi;
        assert_eq!(cx.simplify(e.id, &[]).to_latex(), "m L^{2} + I_{\\xi}");
    }

    #[test]
    fn simplification_is_deterministic() {
        let build = || {
            let cx = Ctx::new();
            let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
            let e = (x + 2.0 * y).powi(3) * x.sin() - y / (x + 1.0);
            cx.simplify(e.id, &[]).to_infix()
        };
        assert_eq!(build(), build());
    }
}
