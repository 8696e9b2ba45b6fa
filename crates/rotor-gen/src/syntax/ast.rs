//! The abstract syntax tree: statements and expressions, each with its span.

use crate::diag::Span;

/// A binary operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
}

/// An expression node.
#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// A number.
    Num(f64),
    /// A name.
    Ident(String),
    /// `-e`.
    Neg(Box<Expr>),
    /// `a op b`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `f(args)`; the span of the name is kept.
    Call(String, Span, Vec<Expr>),
    /// `[a, b, c]`: a vector, or a matrix when the entries are rows.
    List(Vec<Expr>),
    /// `e.x`, `e.y`, `e.z`.
    Field(Box<Expr>, String, Span),
}

/// An expression with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it is.
    pub span: Span,
}

/// A name with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Name {
    /// The text.
    pub text: String,
    /// Where it is.
    pub span: Span,
}

/// What a statement declares.
#[derive(Debug, Clone, PartialEq)]
pub enum StmtKind {
    /// `model "title"`.
    Model(String),
    /// `param NAME = value [in RANGE]  # unit`.
    Param {
        /// Constant default.
        value: Expr,
        /// Valid range, if declared.
        range: Option<RangeDecl>,
        /// Trailing comment.
        unit: String,
    },
    /// `derived NAME = expr` (of parameters).
    Derived(Expr),
    /// `spin NAME`: the spin rate ω_s in rad/s.
    Spin,
    /// `frame lab` or `frame rotating`: the frame the coordinates and
    /// forces are written in.
    Frame(rotor_model::Frame),
    /// `units cgs` or `units si`: the unit system (it fixes Boltzmann's
    /// constant for the thermal noise).
    Units(rotor_model::Units),
    /// `coord NAME rate RATE [start value] [in RANGE]`.
    Coord {
        /// The rate symbol.
        rate: Name,
        /// Equilibrium start.
        start: Option<Expr>,
        /// The interval an equilibrium of this coordinate must lie in, if
        /// declared (e.g. one turn of an angle, `in [-pi, pi]`).
        range: Option<RangeDecl>,
    },
    /// `let NAME = expr`.
    Let(Expr),
    /// `kinetic NAME = expr`: a term of T.
    Kinetic(Expr),
    /// `potential NAME = expr [loss PHI]`: a term of U, with the loss factor
    /// φ of a structural (hysteretic) loss if given.
    Potential(Expr, Option<Expr>),
    /// `force NAME at POINT = FORCE`.
    /// `force NAME at POINT = FORCE [, at POINT = FORCE …] [active]`: one
    /// force source, acting at one or several points (each pair a point of
    /// application and the force there); `active` marks a feedback force,
    /// which has no thermal noise.
    Force {
        /// (point of application, force vector) of each point it acts at.
        parts: Vec<(Expr, Expr)>,
        /// Marked `active`.
        active: bool,
    },
    /// `dissipation NAME = expr`: a term of D.
    Dissipation(Expr),
    /// `report NAME [= expr]`.
    Report(Option<Expr>),
}

/// The valid range of a parameter or of a coordinate's equilibrium, `in (LO, HI]`: each end open `( )` or
/// closed `[ ]`; a bare `inf` or `-inf` end is a number expression holding
/// the infinity.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeDecl {
    /// Lower end.
    pub lo: Expr,
    /// `[`: the lower end is a valid value.
    pub lo_closed: bool,
    /// Upper end.
    pub hi: Expr,
    /// `]`: the upper end is a valid value.
    pub hi_closed: bool,
    /// From the opening bracket to the closing one.
    pub span: Span,
}

/// One statement.
#[derive(Debug, Clone, PartialEq)]
pub struct Stmt {
    /// The declared name (empty for `model`).
    pub name: Name,
    /// What it declares.
    pub kind: StmtKind,
    /// The whole statement.
    pub span: Span,
    /// The statement keyword.
    pub keyword: Name,
}

impl Expr {
    /// A placeholder the parser leaves where an expression failed to parse
    /// (its error is already reported): an empty identifier, which the
    /// lexer never produces otherwise. Lowering treats it as "no value"
    /// without a further message, so one mistake gives one diagnostic.
    pub fn placeholder(span: Span) -> Expr {
        Expr {
            kind: ExprKind::Ident(String::new()),
            span,
        }
    }

    /// Whether this is a [`Expr::placeholder`].
    pub fn is_placeholder(&self) -> bool {
        matches!(&self.kind, ExprKind::Ident(s) if s.is_empty())
    }
}
