//! `symlag`: a small symbolic algebra for Lagrangian mechanics.
//!
//! * Expressions live in a hash-consed arena ([`Ctx`]) and are addressed by
//!   copyable [`Id`]s; equal expressions get equal ids.
//! * [`Vec3`] and [`Mat3`] carry the vector algebra models are written in.
//! * [`Ctx::diff`] differentiates with memoization on the shared graph;
//!   [`Ctx::time_derivative`] applies the chain rule through the coordinates.
//! * [`Tape`] is the common-subexpression-eliminated program for many outputs,
//!   walked by [`Tape::eval`] and by code emitters.
//!
//! symlag knows nothing of rotors.
//!
//! ```
//! use symlag::Ctx;
//! let cx = Ctx::new();
//! let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
//! let e = x * x.sin() + y;
//! let d = cx.diff(e.id, x.id);
//! assert_eq!(cx.to_infix(d), "sin(x) + x*cos(x)");
//! let v = cx.eval(d, &|s| if s == x.id { 0.5 } else { 2.0 });
//! assert!((v - (0.5f64.sin() + 0.5 * 0.5f64.cos())).abs() < 1e-15);
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod calc;
mod display;
mod expr;
mod simplify;
mod tape;
mod vector;

pub use calc::Substitution;
pub use display::Display;
pub use expr::{Ctx, Ex, Id, Node, recip0};
pub use simplify::{Form, latex_symbol};
pub use tape::{Op, OpCounts, Tape, TapeError};
pub use vector::{Mat3, Vec3};
