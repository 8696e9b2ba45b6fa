//! Readable infix printing for docs, errors and tests.

use std::fmt;

use crate::expr::{Ctx, Id, Node};

/// Precedence levels: sum < product < unary minus < power < atom.
const SUM: u8 = 1;
const PROD: u8 = 2;
const NEG: u8 = 3;
const POW: u8 = 4;
const ATOM: u8 = 5;

/// A printable view of an expression (see [`Ctx::display`]).
pub struct Display<'c> {
    ctx: &'c Ctx,
    id: Id,
}

impl Ctx {
    /// Infix rendering of `id`, e.g. `2*x + sin(y)^2 - z/w`.
    pub fn display(&self, id: Id) -> Display<'_> {
        Display { ctx: self, id }
    }

    /// Infix rendering as a `String`.
    pub fn to_infix(&self, id: Id) -> String {
        self.display(id).to_string()
    }

    fn write_expr(&self, f: &mut fmt::Formatter<'_>, id: Id, outer: u8) -> fmt::Result {
        let prec = self.prec(id);
        let paren = prec < outer;
        if paren {
            f.write_str("(")?;
        }
        match self.node(id) {
            Node::Const(b) => write_const(f, f64::from_bits(b))?,
            Node::Sym(_) => f.write_str(&self.symbol_name(id).unwrap_or_default())?,
            Node::Add(a, b) => {
                self.write_expr(f, a, SUM)?;
                match self.node(b) {
                    Node::Neg(x) => {
                        f.write_str(" - ")?;
                        self.write_expr(f, x, PROD)?;
                    }
                    Node::Const(c) if f64::from_bits(c) < 0.0 => {
                        f.write_str(" - ")?;
                        write_const(f, -f64::from_bits(c))?;
                    }
                    Node::Mul(c, x) if self.as_const(c).is_some_and(|c| c < 0.0) => {
                        f.write_str(" - ")?;
                        let c = -self.as_const(c).unwrap_or(0.0);
                        if c != 1.0 {
                            write_const(f, c)?;
                            f.write_str("*")?;
                        }
                        self.write_expr(f, x, PROD + 1)?;
                    }
                    _ => {
                        f.write_str(" + ")?;
                        self.write_expr(f, b, SUM)?;
                    }
                }
            }
            Node::Mul(a, b) => {
                self.write_expr(f, a, PROD)?;
                match self.node(b) {
                    Node::Inv(x) => {
                        f.write_str("/")?;
                        self.write_expr(f, x, NEG)?;
                    }
                    _ => {
                        f.write_str("*")?;
                        self.write_expr(f, b, PROD + 1)?;
                    }
                }
            }
            Node::Neg(a) => {
                f.write_str("-")?;
                self.write_expr(f, a, NEG)?;
            }
            Node::Inv(a) => {
                f.write_str("1/")?;
                self.write_expr(f, a, NEG)?;
            }
            Node::Powi(a, k) => {
                self.write_expr(f, a, ATOM)?;
                if k < 0 {
                    write!(f, "^({k})")?;
                } else {
                    write!(f, "^{k}")?;
                }
            }
            Node::Powf(a, b) => {
                self.write_expr(f, a, ATOM)?;
                f.write_str("^")?;
                self.write_expr(f, b, ATOM)?;
            }
            Node::Sin(a) => self.write_call(f, "sin", a)?,
            Node::Cos(a) => self.write_call(f, "cos", a)?,
            Node::Sqrt(a) => self.write_call(f, "sqrt", a)?,
            Node::Exp(a) => self.write_call(f, "exp", a)?,
            Node::Ln(a) => self.write_call(f, "ln", a)?,
            Node::Recip0(a) => self.write_call(f, "recip0", a)?,
        }
        if paren {
            f.write_str(")")?;
        }
        Ok(())
    }

    fn write_call(&self, f: &mut fmt::Formatter<'_>, name: &str, a: Id) -> fmt::Result {
        write!(f, "{name}(")?;
        self.write_expr(f, a, 0)?;
        f.write_str(")")
    }

    fn prec(&self, id: Id) -> u8 {
        match self.node(id) {
            Node::Const(b) if f64::from_bits(b) < 0.0 => NEG,
            Node::Const(_) | Node::Sym(_) => ATOM,
            Node::Add(..) => SUM,
            Node::Mul(..) | Node::Inv(_) => PROD,
            Node::Neg(_) => NEG,
            Node::Powi(..) | Node::Powf(..) => POW,
            _ => ATOM,
        }
    }
}

fn write_const(f: &mut fmt::Formatter<'_>, c: f64) -> fmt::Result {
    if c.fract() == 0.0 && c.abs() < 1e15 {
        write!(f, "{}", c as i64)
    } else {
        write!(f, "{c}")
    }
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.ctx.write_expr(f, self.id, 0)
    }
}
