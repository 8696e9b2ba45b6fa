//! Validation and lowering: statements → a symbolic model in a `symlag`
//! arena. Every problem is collected; nothing panics on user input.

use std::collections::HashMap;

use symlag::{Ctx, Id, Mat3, Vec3};

use crate::diag::{Diag, Span};
use crate::syntax::{BinOp, Expr, ExprKind, KEYWORDS, RangeDecl, Stmt, StmtKind, suggest};

/// A lowered value: scalar, vector or matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Val {
    /// A scalar expression.
    S(Id),
    /// A 3-vector.
    V(Vec3),
    /// A 3×3 matrix.
    M(Mat3),
}

impl Val {
    fn kind(&self) -> &'static str {
        match self {
            Val::S(_) => "a scalar",
            Val::V(_) => "a vector",
            Val::M(_) => "a matrix",
        }
    }
}

/// A free parameter.
#[derive(Debug, Clone)]
pub struct ParamDecl {
    /// Name.
    pub name: String,
    /// Default value.
    pub default: f64,
    /// Unit comment.
    pub unit: String,
    /// Declared valid range (`None`: any number).
    pub range: Option<ParamRange>,
    /// Its symbol.
    pub sym: Id,
}

pub use rotor_model::ParamRange;

/// A force source: force vectors at one or several points (a force pair
/// between two bodies is one source).
#[derive(Debug, Clone)]
pub struct ForceDecl {
    /// Name.
    pub name: String,
    /// Each point of application `P(q)` with the force `F(q, q̇)` there.
    pub parts: Vec<(Vec3, Vec3)>,
    /// Marked `active` (a feedback force: no thermal noise).
    pub active: bool,
}

impl ForceDecl {
    /// Its generalized force along `q`: `Σ F·∂P/∂q` over its points.
    pub fn generalized(&self, cx: &Ctx, q: Id) -> Id {
        cx.sum(
            self.parts
                .iter()
                .map(|(at, value)| cx.dot(*value, cx.vdiff(*at, q))),
        )
    }

    /// The components of its points of application.
    pub fn points(&self) -> impl Iterator<Item = Id> + '_ {
        self.parts.iter().flat_map(|(at, _)| at.0)
    }

    /// The components of its force vectors.
    pub fn values(&self) -> impl Iterator<Item = Id> + '_ {
        self.parts.iter().flat_map(|(_, value)| value.0)
    }
}

/// The model as symbolic expressions, ready for differentiation.
#[derive(Debug)]
pub struct SymModel {
    /// The arena holding every expression below.
    pub ctx: Ctx,
    /// Title from `model "..."`.
    pub title: String,
    /// The frame the model is written in (`frame`; rotating by default).
    pub frame: rotor_model::Frame,
    /// The declared unit system (`units`), if any.
    pub units: Option<rotor_model::Units>,
    /// Coordinates (name, symbol).
    pub coords: Vec<(String, Id)>,
    /// Rates (name, symbol), one per coordinate.
    pub rates: Vec<(String, Id)>,
    /// Spin (name, symbol).
    pub spin: (String, Id),
    /// Free parameters.
    pub params: Vec<ParamDecl>,
    /// Derived parameters: name, expression in the parameters, formula text.
    pub derived: Vec<(String, Id, String)>,
    /// Equilibrium start.
    pub start: Vec<f64>,
    /// The declared range of each coordinate's equilibrium (`None`: any
    /// number), one per coordinate.
    pub coord_ranges: Vec<Option<ParamRange>>,
    /// Kinetic energy T (the sum of `kinetic_terms`).
    pub kinetic: Id,
    /// The `kinetic` statements: name, expression.
    pub kinetic_terms: Vec<(String, Id)>,
    /// Potential energy U.
    pub potential: Id,
    /// Applied forces.
    pub forces: Vec<ForceDecl>,
    /// Dissipation function D (the sum of `dissipation_terms`).
    pub dissipation: Id,
    /// The `dissipation` statements: name, expression (with the viscous
    /// equivalent of each lossy potential, under the potential's name).
    pub dissipation_terms: Vec<(String, Id)>,
    /// The potentials with a loss factor (`potential U = … loss PHI`):
    /// name, the potential's Hessian ∂²U/∂q∂q (n×n, row-major), the loss
    /// factor φ.
    pub loss_terms: Vec<(String, Vec<Id>, Id)>,
    /// Reported quantities.
    pub reports: Vec<(String, Val)>,
    /// Warnings: suspicious but valid statements.
    pub warnings: Vec<Diag>,
    /// Lowered by [`lower_named`] only (empty otherwise): the scalar `let`s
    /// and `derived` parameters that are functions of the parameters alone,
    /// kept as symbols of their own name in the expressions above. Each is
    /// (name, its symbol, its value), the value in the parameters and the
    /// names before it; dependencies come first.
    pub named: Vec<(String, Id, Id)>,
}

const FUNCTIONS: &[(&str, &str)] = &[
    ("sin", "sin(x)"),
    ("cos", "cos(x)"),
    ("tan", "tan(x)"),
    ("sqrt", "sqrt(x)"),
    ("exp", "exp(x)"),
    ("ln", "ln(x)"),
    ("recip0", "recip0(x): 1/x, or 0 where x is 0 or infinite"),
    ("dot", "dot(a, b)"),
    ("cross", "cross(a, b)"),
    ("norm2", "norm2(v) = |v|^2"),
    ("norm", "norm(v) = |v|"),
    ("dt", "dt(e): time derivative through the coordinates"),
    ("transpose", "transpose(M)"),
    ("skew", "skew(v): the matrix of v × ·"),
    ("vee", "vee(M): the axial vector of M's antisymmetric part"),
    ("outer", "outer(a, b) = a bᵀ"),
    ("diag", "diag(v)"),
    ("identity", "identity()"),
];

const BUILTIN_CONSTS: &[&str] = &["pi"];

/// Words of the statement syntax that are not statement keywords.
const SYNTAX_WORDS: &[&str] = &["rate", "start", "at", "active", "loss"];

/// How deep lowering may recurse: through an expression tree and on into
/// the definitions it uses first (a definition is lowered at its first
/// use). Bounds the stack on long chains of names used before their
/// definitions.
const MAX_LOWER_DEPTH: usize = 1000;

/// How deep a symbolic expression may get once definitions are
/// substituted (a long chain of `let`s, each using the one before). The
/// symbolic algebra and the derivation recurse on it.
const MAX_SYMBOLIC_DEPTH: u32 = 4000;

#[derive(Clone, Copy, PartialEq)]
enum DeclKind {
    Param,
    Derived,
    Spin,
    Coord,
    Rate,
    Let,
    Term,
    Force,
}

#[derive(Clone)]
enum State {
    Todo,
    Busy,
    Done(Val),
    Failed,
}

struct Lower<'a> {
    cx: Ctx,
    src: &'a str,
    stmts: &'a [Stmt],
    decls: HashMap<String, (usize, DeclKind, Span)>,
    state: Vec<State>,
    stack: Vec<usize>,
    diags: Vec<Diag>,
    coords: Vec<(Id, Id)>,
    rate_syms: Vec<Id>,
    /// While lowering a constant (a default or start value): what it is and
    /// whose, e.g. `("default", "m")`.
    const_of: Option<(&'static str, String)>,
    /// A parse placeholder was met: its statement's error is already
    /// reported, and the model must not compile.
    saw_placeholder: bool,
    /// Unknown names: each name's uses, reported once at the end.
    unknown: Vec<(String, Vec<Span>)>,
    /// Position of each unknown name in `unknown`.
    unknown_at: HashMap<String, usize>,
    /// Current recursion depth of [`Lower::expr`].
    depth: usize,
    /// The "too deep" error was reported (once is enough).
    too_deep: bool,
    /// Depth of the arena nodes met so far.
    node_depth: HashMap<Id, u32>,
    /// Keep parameter-only scalar definitions as named symbols
    /// ([`lower_named`]).
    keep_names: bool,
    /// The spin's symbol, once declared (for `keep_names`).
    spin_sym: Option<Id>,
    /// The definitions kept as names: (statement, name, symbol, value).
    named: Vec<(usize, String, Id, Id)>,
}

fn expect_kind(d: &mut Vec<Diag>, v: Val, want: &str, span: Span, ctx: &str) -> Option<()> {
    let ok = matches!(
        (v, want),
        (Val::S(_), "scalar") | (Val::V(_), "vector") | (Val::M(_), "matrix")
    );
    if ok {
        Some(())
    } else {
        d.push(
            Diag::error(
                "E0201",
                format!("{ctx} must be a {want}, found {}", v.kind()),
                span,
                format!("this is {}", v.kind()),
            )
            .with_help(match (v, want) {
                (Val::V(_), "scalar") => {
                    "reduce the vector to a scalar with dot(a, b), norm2(v) or a component like v.x"
                }
                (Val::M(_), "scalar") => "reduce the matrix to a scalar, e.g. dot(a, M*b)",
                (Val::S(_), "vector") => {
                    "build a vector with [x, y, z], or scale one, e.g. c*[0, 0, 1]"
                }
                (Val::M(_), "vector") => "apply the matrix to a vector: M*v",
                _ => "check the expression's kind",
            }),
        );
        None
    }
}

/// What a statement's value is called in messages: "the potential term `U`".
fn describe_stmt(s: &Stmt) -> String {
    let what = match s.kind {
        StmtKind::Derived(_) => "the derived parameter",
        StmtKind::Kinetic(_) => "the kinetic term",
        StmtKind::Potential(..) => "the potential term",
        StmtKind::Dissipation(_) => "the dissipation term",
        StmtKind::Force { .. } => "the force",
        StmtKind::Report(_) => "the report",
        _ => "the definition of",
    };
    format!("{what} `{}`", s.name.text)
}

/// The names an expression refers to (no recursion: trees may be deep).
fn names_in<'e>(e: &'e Expr, out: &mut Vec<&'e str>) {
    let mut todo = vec![e];
    while let Some(e) = todo.pop() {
        match &e.kind {
            ExprKind::Num(_) => {}
            ExprKind::Ident(n) => out.push(n),
            ExprKind::Neg(a) | ExprKind::Field(a, _, _) => todo.push(a),
            ExprKind::Binary(_, a, b) => {
                todo.push(a);
                todo.push(b);
            }
            ExprKind::Call(_, _, args) | ExprKind::List(args) => todo.extend(args),
        }
    }
}

/// Whether a statement stands in for one with a syntax error: an empty
/// name (or rate), or a placeholder expression.
fn has_placeholder(s: &Stmt) -> bool {
    let mut names = Vec::new();
    let mut exprs: Vec<&Expr> = Vec::new();
    match &s.kind {
        StmtKind::Model(_) | StmtKind::Frame(_) | StmtKind::Units(_) => return false,
        StmtKind::Param { value, range, .. } => {
            exprs.push(value);
            if let Some(r) = range {
                exprs.extend([&r.lo, &r.hi]);
            }
        }
        StmtKind::Coord { rate, start, range } => {
            if rate.text.is_empty() {
                return true;
            }
            exprs.extend(start);
            if let Some(r) = range {
                exprs.extend([&r.lo, &r.hi]);
            }
        }
        StmtKind::Force { parts, .. } => exprs.extend(parts.iter().flat_map(|(a, v)| [a, v])),
        StmtKind::Potential(e, Some(l)) => exprs.extend([e, l]),
        StmtKind::Spin | StmtKind::Report(None) => {}
        _ => exprs.extend(deferred_expr(s)),
    }
    if s.name.text.is_empty() {
        return true;
    }
    for e in exprs {
        names_in(e, &mut names);
    }
    names.contains(&"")
}

/// Record the first statement `s` of a kind a model has once (`model`,
/// `frame`, `units`) in `first`; a second one is an error (E0119) that
/// points at both. Whether `s` is the first.
fn once(diags: &mut Vec<Diag>, first: &mut Option<Span>, s: &Stmt, what: &str, why: &str) -> bool {
    if let Some(first) = *first {
        diags.push(
            Diag::error(
                "E0119",
                format!("more than one `{what}` line"),
                s.span,
                format!("second {what} line"),
            )
            .with_secondary(first, "first given here")
            .with_help(format!("{why}; remove one of them")),
        );
        false
    } else {
        *first = Some(s.span);
        true
    }
}

/// The expression whose value a statement defines, if it has one.
fn deferred_expr(s: &Stmt) -> Option<&Expr> {
    match &s.kind {
        StmtKind::Derived(e)
        | StmtKind::Let(e)
        | StmtKind::Kinetic(e)
        | StmtKind::Potential(e, _)
        | StmtKind::Dissipation(e)
        | StmtKind::Report(Some(e)) => Some(e),
        _ => None,
    }
}

impl Lower<'_> {
    fn err(&mut self, d: Diag) -> Option<Val> {
        self.diags.push(d);
        None
    }

    fn scalar(&mut self, e: &Expr, what: &str) -> Option<Id> {
        let v = self.expr(e)?;
        expect_kind(&mut self.diags, v, "scalar", e.span, what)?;
        match v {
            Val::S(s) => Some(s),
            _ => None,
        }
    }

    fn vector(&mut self, e: &Expr, what: &str) -> Option<Vec3> {
        let v = self.expr(e)?;
        expect_kind(&mut self.diags, v, "vector", e.span, what)?;
        match v {
            Val::V(s) => Some(s),
            _ => None,
        }
    }

    /// The loss factor `l` of the potential `name` (`loss EXPR`): a scalar
    /// of the parameters only; anything else is error E0121.
    fn loss_factor(&mut self, name: &str, l: &Expr) -> Option<Id> {
        let phi = self.scalar(l, &format!("the loss factor of `{name}`"))?;
        let moving = self
            .coords
            .iter()
            .flat_map(|&(q, u)| [q, u])
            .chain(self.spin_sym)
            .find(|&x| self.cx.depends_on_exact(phi, x));
        if let Some(x) = moving {
            let xn = self.cx.symbol_name(x).unwrap_or_default();
            self.diags.push(
                Diag::error(
                    "E0121",
                    format!("the loss factor of `{name}` depends on `{xn}`"),
                    l.span,
                    format!("depends on `{xn}`"),
                )
                .with_help(
                    "a loss factor is a material constant: an expression of parameters only \
                     (e.g. `loss 1/Q`)",
                ),
            );
            return None;
        }
        Some(phi)
    }

    /// `∂²u/∂q_j∂q_k` over the coordinates (n×n, row-major).
    fn hessian(&self, u: Id) -> Vec<Id> {
        let cx = &self.cx;
        let q: Vec<Id> = self.coords.iter().map(|c| c.0).collect();
        let grad: Vec<Id> = q.iter().map(|&qj| cx.diff(u, qj)).collect();
        grad.iter()
            .flat_map(|&g| q.iter().map(move |&qk| cx.diff(g, qk)))
            .collect()
    }

    /// The viscous equivalent at f = ν_s of a loss factor `phi` on a
    /// potential of Hessian `hess` (`Lower::hessian`):
    /// `D = ½ φ/|ω_s| q̇ᵀ (∂²u/∂q∂q) q̇` (0 at rest).
    fn viscous_equivalent(&self, hess: &[Id], phi: Id) -> Id {
        let cx = &self.cx;
        let n = self.coords.len();
        let mut terms = Vec::new();
        for (jk, &h) in hess.iter().enumerate() {
            if cx.as_const(h) != Some(0.0) {
                let (uj, uk) = (self.coords[jk / n].1, self.coords[jk % n].1);
                terms.push(cx.mul(h, cx.mul(uj, uk)));
            }
        }
        let quad = cx.sum(terms);
        let w = self.spin_sym.unwrap_or_else(|| cx.constant(0.0));
        let inv = cx.recip0(cx.sqrt(cx.mul(w, w)));
        cx.mul(cx.mul(cx.constant(0.5), cx.mul(inv, phi)), quad)
    }

    /// A statement failed to lower: make sure the failure was reported, so
    /// that no term is ever dropped silently.
    fn ensure_reported(&mut self, s: &Stmt) {
        if self.diags.is_empty() && self.unknown.is_empty() && !self.saw_placeholder {
            self.diags.push(
                Diag::error(
                    "E0199",
                    format!("internal error: {} could not be lowered", describe_stmt(s)),
                    s.span,
                    "here",
                )
                .with_help("this is a bug in rotor-gen; please report it with this model file"),
            );
        }
    }

    /// The span of the operator between two operands, found in the source.
    fn operator_span(&self, op: char, a: Span, b: Span) -> Option<Span> {
        let gap = self.src.get(a.end..b.start)?;
        gap.find(op).map(|i| Span::new(a.end + i, a.end + i + 1))
    }

    /// The value of a declared name, lowering its definition on first use.
    fn name_value(&mut self, name: &str, span: Span) -> Option<Val> {
        if name.is_empty() {
            // A parse placeholder: its error is reported already.
            self.saw_placeholder = true;
            return None;
        }
        if name == "pi" {
            return Some(Val::S(self.cx.constant(std::f64::consts::PI)));
        }
        let Some(&(idx, kind, _)) = self.decls.get(name) else {
            self.note_unknown(name, span);
            return None;
        };
        if self.const_of.is_some() {
            return self.not_constant(name, span);
        }
        match kind {
            DeclKind::Param | DeclKind::Spin | DeclKind::Coord | DeclKind::Rate => {
                return Some(Val::S(self.cx.symbol(name)));
            }
            DeclKind::Force => return self.force_used(name, span, idx),
            DeclKind::Derived | DeclKind::Let | DeclKind::Term => {}
        }
        let v = self.stmt_value(idx, Some(span));
        if self.keep_names && matches!(kind, DeclKind::Derived | DeclKind::Let) {
            if let Some(Val::S(value)) = v {
                if let Some(sym) = self.kept_name(idx, name, value) {
                    return Some(Val::S(sym));
                }
            }
        }
        v
    }

    /// The symbol standing for definition `idx` (a scalar of the
    /// parameters only, not a constant), recorded on first use; `None` if
    /// it must be written out.
    fn kept_name(&mut self, idx: usize, name: &str, value: Id) -> Option<Id> {
        if let Some(k) = self.named.iter().find(|k| k.0 == idx) {
            return Some(k.2);
        }
        let spin = self.spin_sym?;
        let cx = &self.cx;
        let varies = cx.as_const(value).is_some()
            || self
                .coords
                .iter()
                .flat_map(|&(q, u)| [q, u])
                .chain([spin])
                .any(|s| cx.depends_on_exact(value, s));
        if varies {
            return None;
        }
        let sym = cx.symbol(name);
        self.named.push((idx, name.to_string(), sym, value));
        Some(sym)
    }

    /// The value of statement `idx`'s definition, lowered on first use.
    /// `used_at` is where it is referred to (`None` for the statement itself).
    fn stmt_value(&mut self, idx: usize, used_at: Option<Span>) -> Option<Val> {
        match self.state[idx].clone() {
            State::Done(v) => Some(v),
            State::Failed => None,
            State::Busy => {
                self.state[idx] = State::Failed;
                self.cycle(idx, used_at)
            }
            State::Todo => {
                let stmt = &self.stmts[idx];
                self.state[idx] = State::Busy;
                self.stack.push(idx);
                let what = describe_stmt(stmt);
                let v = match &stmt.kind {
                    StmtKind::Let(e) | StmtKind::Report(Some(e)) => self.expr(e),
                    StmtKind::Derived(e)
                    | StmtKind::Kinetic(e)
                    | StmtKind::Potential(e, _)
                    | StmtKind::Dissipation(e) => self.scalar(e, &what).map(Val::S),
                    _ => None,
                };
                let v = match v {
                    Some(v) if self.symbolic_depth(v) > MAX_SYMBOLIC_DEPTH => {
                        self.symbolically_too_deep(idx, v)
                    }
                    v => v,
                };
                self.stack.pop();
                if matches!(self.state[idx], State::Failed) {
                    return None;
                }
                self.state[idx] = match v {
                    Some(v) => State::Done(v),
                    None => State::Failed,
                };
                v
            }
        }
    }

    /// Lower an expression. This recurses on the tree and into the
    /// definitions it uses first, so it keeps its own frame small: every
    /// message is built in an out-of-line function.
    fn expr(&mut self, e: &Expr) -> Option<Val> {
        if self.depth >= MAX_LOWER_DEPTH {
            return self.lowering_too_deep(e.span);
        }
        self.depth += 1;
        let v = match &e.kind {
            ExprKind::Num(x) => Some(Val::S(self.cx.constant(*x))),
            ExprKind::Ident(n) => self.name_value(n, e.span),
            ExprKind::Neg(a) => self.expr(a).map(|v| self.neg(v)),
            ExprKind::Binary(op, a, b) => {
                let (va, vb) = (self.expr(a), self.expr(b));
                match (va, vb) {
                    (Some(va), Some(vb)) => self.binary(*op, va, vb, a.span, b.span, e.span),
                    _ => None,
                }
            }
            ExprKind::Field(a, f, fspan) => match self.expr(a) {
                Some(v) => self.field(v, a.span, f, *fspan),
                None => None,
            },
            ExprKind::List(items) => self.list(items, e.span),
            ExprKind::Call(f, fspan, args) => self.call(f, *fspan, args, e.span),
        };
        self.depth -= 1;
        v
    }

    fn neg(&self, v: Val) -> Val {
        let cx = &self.cx;
        match v {
            Val::S(s) => Val::S(cx.neg(s)),
            Val::V(v) => Val::V(cx.vneg(v)),
            Val::M(m) => Val::M(cx.mscale(cx.constant(-1.0), m)),
        }
    }

    #[inline(never)]
    fn field(&mut self, v: Val, vspan: Span, f: &str, fspan: Span) -> Option<Val> {
        let i = match f {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => {
                let mut d = Diag::error(
                    "E0202",
                    format!("unknown component `.{f}`"),
                    fspan,
                    "not a component",
                );
                if let Some(s) = suggest(f, ["x", "y", "z"]) {
                    d = d.with_help(format!(
                        "did you mean `.{s}`? Vector components are `.x`, `.y`, `.z`"
                    ));
                } else {
                    d = d.with_help("vector components are `.x`, `.y`, `.z`");
                }
                return self.err(d);
            }
        };
        match v {
            Val::V(v) => Some(Val::S(v.0[i])),
            _ => self.err(
                Diag::error(
                    "E0202",
                    format!("`.{f}` needs a vector, found {}", v.kind()),
                    vspan,
                    format!("this is {}", v.kind()),
                )
                .with_help(match v {
                    Val::M(_) => "components exist only on vectors; take a row or column first, e.g. (M*[1, 0, 0]).x",
                    _ => "components exist only on vectors",
                }),
            ),
        }
    }

    #[cold]
    #[inline(never)]
    fn lowering_too_deep(&mut self, span: Span) -> Option<Val> {
        if self.too_deep {
            return None;
        }
        self.too_deep = true;
        let chain: Vec<&str> = self
            .stack
            .iter()
            .map(|&i| self.stmts[i].name.text.as_str())
            .collect();
        let msg = format!(
            "definitions nest more than {MAX_LOWER_DEPTH} operations deep: {} definitions each use a name defined further down ({})",
            chain.len(),
            abbreviated_chain(&chain)
        );
        self.err(
            Diag::error("E0005", msg, span, "too deep").with_help(
                "define names before the definitions that use them, or shorten the chain",
            ),
        )
    }

    #[inline(never)]
    fn note_unknown(&mut self, name: &str, span: Span) {
        match self.unknown_at.get(name) {
            Some(&k) => self.unknown[k].1.push(span),
            None => {
                self.unknown_at.insert(name.to_string(), self.unknown.len());
                self.unknown.push((name.to_string(), vec![span]));
            }
        }
    }

    #[cold]
    #[inline(never)]
    fn not_constant(&mut self, name: &str, span: Span) -> Option<Val> {
        let (what, whose) = self.const_of.clone().unwrap_or_default();
        let msg = format!("the {what} of `{whose}` must be a constant, but `{name}` is a name");
        self.err(
            Diag::error("E0102", msg, span, "not a constant")
                .with_help("write a number (expressions of numbers and `pi` are fine); use `derived` for values computed from parameters"),
        )
    }

    #[cold]
    #[inline(never)]
    fn force_used(&mut self, name: &str, span: Span, idx: usize) -> Option<Val> {
        self.err(
            Diag::error(
                "E0113",
                format!("`{name}` is a force and has no value to use in an expression"),
                span,
                "a force",
            )
            .with_secondary(self.stmts[idx].name.span, "declared here as a force")
            .with_help("name the force vector with `let` and use that name in both places"),
        )
    }

    /// Report the cycle through the definitions on the stack from `idx` on,
    /// named from the member declared first, for a stable message.
    #[cold]
    #[inline(never)]
    fn cycle(&mut self, idx: usize, used_at: Option<Span>) -> Option<Val> {
        let start = self.stack.iter().position(|&i| i == idx).unwrap_or(0);
        let mut members: Vec<usize> = self.stack[start..].to_vec();
        let first = (0..members.len())
            .min_by_key(|&k| self.stmts[members[k]].span.start)
            .unwrap_or(0);
        members.rotate_left(first);
        let chain: Vec<&str> = members
            .iter()
            .chain(members.first())
            .map(|&i| self.stmts[i].name.text.as_str())
            .collect();
        let name = &self.stmts[idx].name.text;
        let mut d = Diag::error(
            "E0103",
            format!("circular definition: {}", abbreviated_chain(&chain)),
            used_at.unwrap_or(self.stmts[idx].name.span),
            format!("`{name}` is used here while it is being defined"),
        )
        .with_help("break the cycle: one of these definitions must not use the others");
        for &i in members.iter().take(8) {
            let n = &self.stmts[i].name;
            d = d.with_secondary(n.span, format!("`{}` defined here", n.text));
        }
        self.err(d)
    }

    #[cold]
    #[inline(never)]
    fn symbolically_too_deep(&mut self, idx: usize, v: Val) -> Option<Val> {
        let d = self.symbolic_depth(v);
        let stmt = &self.stmts[idx];
        self.err(
            Diag::error(
                "E0005",
                format!(
                    "`{}` is an expression {d} operations deep once its names are substituted (the limit is {MAX_SYMBOLIC_DEPTH})",
                    stmt.name.text
                ),
                stmt.name.span,
                "too deep",
            )
            .with_help("this comes from a long chain of definitions each using the one before; shorten the chain"),
        )
    }

    /// The depth of the deepest expression in `v` (memoized, iterative).
    fn symbolic_depth(&mut self, v: Val) -> u32 {
        let roots: Vec<Id> = match v {
            Val::S(s) => vec![s],
            Val::V(v) => v.0.to_vec(),
            Val::M(m) => m.0.iter().flatten().copied().collect(),
        };
        let mut deepest = 0;
        for root in roots {
            let mut todo = vec![(root, false)];
            while let Some((id, expanded)) = todo.pop() {
                if self.node_depth.contains_key(&id) {
                    continue;
                }
                let node = self.cx.node(id);
                if expanded {
                    let d = node
                        .children()
                        .map(|c| self.node_depth.get(&c).copied().unwrap_or(0))
                        .max()
                        .unwrap_or(0);
                    self.node_depth.insert(id, d + 1);
                } else {
                    todo.push((id, true));
                    todo.extend(
                        node.children()
                            .filter(|c| !self.node_depth.contains_key(c))
                            .map(|c| (c, false)),
                    );
                }
            }
            deepest = deepest.max(self.node_depth[&root]);
        }
        deepest
    }

    fn list(&mut self, items: &[Expr], span: Span) -> Option<Val> {
        if items.len() != 3 {
            return self.wrong_length(items, span);
        }
        let mut vals = Vec::with_capacity(3);
        for i in items {
            vals.push(self.expr(i));
        }
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        self.assemble(items, &vals, span)
    }

    #[cold]
    #[inline(never)]
    fn wrong_length(&mut self, items: &[Expr], span: Span) -> Option<Val> {
        self.err(
            Diag::error(
                "E0203",
                format!("a vector has 3 components, found {}", items.len()),
                span,
                format!(
                    "{} component{}",
                    items.len(),
                    if items.len() == 1 { "" } else { "s" }
                ),
            )
            .with_help("write `[x, y, z]`, or a matrix as `[[a, b, c], [d, e, f], [g, h, i]]`"),
        )
    }

    #[inline(never)]
    fn assemble(&mut self, items: &[Expr], vals: &[Val], span: Span) -> Option<Val> {
        match (vals[0], vals[1], vals[2]) {
            (Val::S(a), Val::S(b), Val::S(c)) => Some(Val::V(Vec3([a, b, c]))),
            (Val::V(a), Val::V(b), Val::V(c)) => Some(Val::M(Mat3([a.0, b.0, c.0]))),
            _ => {
                let mut d = Diag::error(
                    "E0203",
                    "the entries of `[...]` must be all scalars (a vector) or all vectors (matrix rows)",
                    span,
                    "mixed entries",
                );
                for (item, v) in items.iter().zip(vals) {
                    d = d.with_secondary(item.span, v.kind());
                }
                self.err(d.with_help("write `[x, y, z]` or `[[a, b, c], [d, e, f], [g, h, i]]`"))
            }
        }
    }

    fn binary(
        &mut self,
        op: BinOp,
        a: Val,
        b: Val,
        sa: Span,
        sb: Span,
        whole: Span,
    ) -> Option<Val> {
        use Val::*;
        let cx = &self.cx;
        let r = match (op, a, b) {
            (BinOp::Add, S(x), S(y)) => S(cx.add(x, y)),
            (BinOp::Add, V(x), V(y)) => V(cx.vadd(x, y)),
            (BinOp::Add, M(x), M(y)) => M(cx.madd(x, y)),
            (BinOp::Sub, S(x), S(y)) => S(cx.sub(x, y)),
            (BinOp::Sub, V(x), V(y)) => V(cx.vsub(x, y)),
            (BinOp::Sub, M(x), M(y)) => M(cx.msub(x, y)),
            (BinOp::Mul, S(x), S(y)) => S(cx.mul(x, y)),
            (BinOp::Mul, S(x), V(y)) | (BinOp::Mul, V(y), S(x)) => V(cx.vscale(x, y)),
            (BinOp::Mul, S(x), M(y)) | (BinOp::Mul, M(y), S(x)) => M(cx.mscale(x, y)),
            (BinOp::Mul, M(x), V(y)) => V(cx.matvec(x, y)),
            (BinOp::Mul, M(x), M(y)) => M(cx.matmul(x, y)),
            (BinOp::Div, S(x), S(y)) => S(cx.div(x, y)),
            (BinOp::Div, V(x), S(y)) => V(cx.vscale(cx.inv(y), x)),
            (BinOp::Div, M(x), S(y)) => M(cx.mscale(cx.inv(y), x)),
            (BinOp::Pow, S(x), S(y)) => S(cx.pow(x, y)),
            _ => {
                let (sym, help) = match (op, a, b) {
                    (BinOp::Mul, V(_), V(_)) => (
                        '*',
                        "vectors multiply with dot(a, b) (a scalar), cross(a, b) (a vector) or outer(a, b) (a matrix)",
                    ),
                    (BinOp::Mul, V(_), M(_)) => {
                        ('*', "write the matrix on the left: M*v, or transpose(M)*v")
                    }
                    (BinOp::Div, _, _) => ('/', "only division by a scalar is defined"),
                    (BinOp::Pow, V(_), _) => ('^', "for |v|^2 write norm2(v)"),
                    (BinOp::Pow, _, _) => ('^', "powers take a scalar base and a scalar exponent"),
                    (BinOp::Add, _, _) => ('+', "both sides of `+` must be of the same kind"),
                    (BinOp::Sub, _, _) => ('-', "both sides of `-` must be of the same kind"),
                    (BinOp::Mul, _, _) => ('*', "check the kinds of the operands"),
                };
                let verb = match op {
                    BinOp::Add => "add",
                    BinOp::Sub => "subtract",
                    BinOp::Mul => "multiply",
                    BinOp::Div => "divide",
                    BinOp::Pow => "raise",
                };
                let primary = self.operator_span(sym, sa, sb).unwrap_or(whole);
                return self.err(
                    Diag::error(
                        "E0204",
                        format!("cannot apply `{sym}` to {} and {}", a.kind(), b.kind()),
                        primary,
                        format!("cannot {verb} these"),
                    )
                    .with_secondary(sa, a.kind())
                    .with_secondary(sb, b.kind())
                    .with_help(help),
                );
            }
        };
        Some(r)
    }

    fn call(&mut self, f: &str, fspan: Span, args: &[Expr], span: Span) -> Option<Val> {
        let sig = self.check_call(f, fspan, args, span)?;
        let mut vals = Vec::with_capacity(args.len());
        for a in args {
            vals.push(self.expr(a));
        }
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        self.apply(f, sig, &vals, fspan, args)
    }

    /// The signature of `f` if `f(args)` is a valid call (else reported).
    #[inline(never)]
    fn check_call(
        &mut self,
        f: &str,
        fspan: Span,
        args: &[Expr],
        span: Span,
    ) -> Option<&'static str> {
        let Some(&(_, sig)) = FUNCTIONS.iter().find(|(n, _)| *n == f) else {
            let help = match suggest(f, FUNCTIONS.iter().map(|(n, _)| *n)) {
                Some(s) => format!("did you mean `{s}`? Functions: {}", fn_list()),
                None => format!("functions: {}", fn_list()),
            };
            let mut d = Diag::error(
                "E0301",
                format!("unknown function `{f}`"),
                fspan,
                "not a function",
            )
            .with_help(help);
            if self.decls.contains_key(f) {
                d = d.with_help(format!(
                    "`{f}` is a name, not a function; to multiply write `{f}*(...)`"
                ));
            }
            self.err(d);
            return None;
        };
        let arity = match f {
            "identity" => 0,
            "dot" | "cross" | "outer" => 2,
            _ => 1,
        };
        if args.len() != arity {
            self.err(
                Diag::error(
                    "E0302",
                    format!(
                        "`{f}` takes {arity} argument{}, found {}",
                        if arity == 1 { "" } else { "s" },
                        args.len()
                    ),
                    span,
                    format!(
                        "{} argument{}",
                        args.len(),
                        if args.len() == 1 { "" } else { "s" }
                    ),
                )
                .with_help(format!("usage: {sig}")),
            );
            return None;
        }
        if f == "dt" {
            if let Some((what, whose)) = &self.const_of {
                let msg = format!("the {what} of `{whose}` must be a constant");
                self.err(
                    Diag::error("E0102", msg, span, "not a constant")
                        .with_help("write a number; dt() is a time derivative"),
                );
                return None;
            }
        }
        Some(sig)
    }

    /// The value of a checked call on lowered arguments.
    #[inline(never)]
    fn apply(
        &mut self,
        f: &str,
        sig: &str,
        vals: &[Val],
        fspan: Span,
        args: &[Expr],
    ) -> Option<Val> {
        use Val::*;
        let cx = &self.cx;
        let r = match (f, vals) {
            ("sin", [S(x)]) => S(cx.sin(*x)),
            ("cos", [S(x)]) => S(cx.cos(*x)),
            ("tan", [S(x)]) => S(cx.tan(*x)),
            ("sqrt", [S(x)]) => S(cx.sqrt(*x)),
            ("exp", [S(x)]) => S(cx.exp(*x)),
            ("ln", [S(x)]) => S(cx.ln(*x)),
            ("recip0", [S(x)]) => S(cx.recip0(*x)),
            ("dot", [V(a), V(b)]) => S(cx.dot(*a, *b)),
            ("cross", [V(a), V(b)]) => V(cx.cross(*a, *b)),
            ("norm2", [V(a)]) => S(cx.norm2(*a)),
            ("norm", [V(a)]) => S(cx.norm(*a)),
            ("transpose", [M(m)]) => M(cx.transpose(*m)),
            ("skew", [V(v)]) => M(cx.skew(*v)),
            ("vee", [M(m)]) => V(cx.vee(*m)),
            ("outer", [V(a), V(b)]) => M(cx.outer(*a, *b)),
            ("diag", [V(v)]) => M(cx.diag3(*v)),
            ("identity", []) => M(cx.identity3()),
            ("dt", [v]) => {
                let ids: Vec<Id> = match v {
                    S(s) => vec![*s],
                    V(v) => v.0.to_vec(),
                    M(m) => m.0.iter().flatten().copied().collect(),
                };
                if let Some(r) = self
                    .rate_syms
                    .iter()
                    .find(|&&r| ids.iter().any(|&i| cx.depends_on_exact(i, r)))
                {
                    let rn = cx.symbol_name(*r).unwrap_or_default();
                    return self.err(
                        Diag::error("E0303", format!("dt() of an expression that contains the rate `{rn}`"), args[0].span, format!("depends on `{rn}`"))
                            .with_help("its time derivative would need accelerations; apply dt() to positions (functions of the coordinates) only"),
                    );
                }
                match v {
                    S(s) => S(cx.time_derivative(*s, &self.coords)),
                    V(v) => V(cx.vtime_derivative(*v, &self.coords)),
                    M(m) => M(cx.mtime_derivative(*m, &self.coords)),
                }
            }
            _ => {
                let kinds: Vec<&str> = vals.iter().map(Val::kind).collect();
                let mut d = Diag::error(
                    "E0304",
                    format!("`{f}` cannot take {}", kinds.join(" and ")),
                    fspan,
                    "wrong argument kind",
                );
                for (a, k) in args.iter().zip(&kinds) {
                    d = d.with_secondary(a.span, *k);
                }
                return self.err(d.with_help(format!("usage: {sig}")));
            }
        };
        Some(r)
    }

    fn constant(&mut self, e: &Expr, what: &'static str, name: &str) -> Option<f64> {
        self.const_of = Some((what, name.to_string()));
        let v = self.scalar(e, &format!("the {what} of `{name}`"));
        self.const_of = None;
        let v = v?;
        let x = self.cx.as_const(v).unwrap_or(f64::NAN);
        if x.is_finite() {
            return Some(x);
        }
        let shown = if x.is_nan() {
            "not a number (NaN)".to_string()
        } else {
            format!("{x}")
        };
        self.diags.push(
            Diag::error("E0104", format!("the {what} of `{name}` is {shown}, not a finite number"), e.span, "not finite")
                .with_help("give a finite number; infinite values (e.g. Q = inf) can be set at run time with --set"),
        );
        None
    }

    /// The valid range of parameter `name`, or `None` (reported) if an end
    /// is not a constant or the range is empty.
    fn range(&mut self, r: &RangeDecl, name: &str) -> Option<ParamRange> {
        let mut end = |e: &Expr, what: &'static str| match e.kind {
            ExprKind::Num(x) if x.is_infinite() => Some(x),
            _ => self.constant(e, what, name),
        };
        let lo = end(&r.lo, "lower end of the valid range");
        let hi = end(&r.hi, "upper end of the valid range");
        let range = ParamRange {
            lo: lo?,
            lo_closed: r.lo_closed,
            hi: hi?,
            hi_closed: r.hi_closed,
        };
        if range.is_empty() {
            let why = if range.lo > range.hi {
                "the lower end is above the upper end"
            } else {
                "an open end excludes the only value"
            };
            self.diags.push(
                Diag::error(
                    "E0114",
                    format!(
                        "the valid range {} of `{name}` is empty: {why}",
                        &self.src[r.span.start..r.span.end]
                    ),
                    r.span,
                    "no value lies in this range",
                )
                .with_help(
                    "write the lower end first, e.g. `(0, inf]`; `[a, a]` is the single value a",
                ),
            );
            return None;
        }
        Some(range)
    }

    /// A parameter's default (`what` = "default", E0115) or a coordinate's
    /// start ("start", E0117) outside its valid range: `value` as shown,
    /// `at` where it is written (or the name, for an implicit start), `how`
    /// how to write one.
    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn value_outside(
        &mut self,
        code: &'static str,
        (what, how): (&str, &str),
        name: &str,
        value: &str,
        at: Span,
        range: &str,
        range_span: Span,
    ) {
        self.diags.push(
            Diag::error(
                code,
                format!("the {what} of `{name}`, {value}, is outside its valid range {range}"),
                at,
                "not in the valid range",
            )
            .with_secondary(range_span, format!("valid range of `{name}`"))
            .with_help(format!(
                "give a {what} inside the range{how}, or correct the range"
            )),
        );
    }

    /// Report every unknown name once, at its first use, with its other uses.
    fn report_unknown(&mut self) {
        let cands: Vec<&str> = self
            .decls
            .keys()
            .map(String::as_str)
            .chain(BUILTIN_CONSTS.iter().copied())
            .collect();
        let mut unknown: Vec<(String, Vec<Span>)> = std::mem::take(&mut self.unknown)
            .into_iter()
            .map(|(name, mut uses)| {
                uses.sort_by_key(|s| s.start);
                uses.dedup();
                (name, uses)
            })
            .collect();
        // Only the first MAX_ERRORS diagnostics (by position) are shown: a
        // spelling suggestion, which compares with every declared name, is
        // worked out only for the unknown names among them.
        let mut starts: Vec<usize> = self
            .diags
            .iter()
            .map(|d| d.primary.0.start)
            .chain(unknown.iter().map(|u| u.1[0].start))
            .collect();
        starts.sort_unstable();
        let shown_until = starts
            .get(crate::diag::MAX_ERRORS)
            .copied()
            .unwrap_or(usize::MAX);
        unknown.sort_by_key(|u| u.1[0].start);
        for (name, uses) in unknown {
            let shown = uses[0].start < shown_until;
            let suggestion = if shown {
                suggest(&name, cands.iter().copied())
            } else {
                None
            };
            let help = match suggestion {
                None if name == "inf" => "`inf` may only be a whole end of a parameter's valid range, as in `in (0, inf]`; infinite values are set at run time with --set".to_string(),
                Some(s) => format!("did you mean `{s}`?"),
                None if FUNCTIONS.iter().any(|(f, _)| *f == name) => {
                    format!("`{name}` is a function: call it as `{name}(...)`")
                }
                None => "declare it with `param`, `derived`, `coord`, `spin` or `let`".to_string(),
            };
            let mut d = Diag::error(
                "E0101",
                format!("unknown name `{name}`"),
                uses[0],
                "not declared",
            )
            .with_help(help);
            for &u in uses[1..].iter().take(MAX_OTHER_USES) {
                d = d.with_secondary(u, "also used here");
            }
            if uses.len() > MAX_OTHER_USES + 1 {
                d.message = format!("{} (used {} times)", d.message, uses.len());
            }
            self.diags.push(d);
        }
    }
}

/// A `potential` term that depends on a rate: an error.
#[cold]
fn potential_with_rate(name: &str, rate: &str, span: Span) -> Diag {
    Diag::error(
        "E0116",
        format!("the potential term `{name}` depends on the rate `{rate}`"),
        span,
        format!("depends on `{rate}`"),
    )
    .with_help(
        "a potential energy is a function of the coordinates (and the spin and parameters) only; \
         energy in the rates belongs in `kinetic`, velocity-dependent forces in `force` or `dissipation`",
    )
}

/// A `report` that depends on a rate: an error (outputs are positions).
#[cold]
fn report_with_rate(name: &str, rate: &str, span: Span) -> Diag {
    Diag::error(
        "E0118",
        format!("the report `{name}` depends on the rate `{rate}`"),
        span,
        format!("depends on `{rate}`"),
    )
    .with_help(
        "a report is an output read from the coordinates (C = dy/dq); a velocity sensor is not \
         supported: report the position and differentiate its response (H_v = 2*pi*i*f*H)",
    )
}

/// A `dissipation` term that depends on no rate: a warning (it is dropped).
#[cold]
fn dissipation_without_rates(name: &str, span: Span) -> Diag {
    Diag::warning(
        "W0002",
        format!("the dissipation term `{name}` does not depend on any rate; it is dropped"),
        span,
        "no rate in this term",
    )
    .with_help(
        "a dissipation function is quadratic in the rates (e.g. 0.5*c*norm2(dt(R))); \
         a term without rates dissipates nothing",
    )
}

/// A model whose energies, dissipation and forces do not use the spin (or
/// that declares none): a warning, since the tools still list frequencies
/// as seen from a frame turning at the spin.
#[cold]
fn spin_unused(spin: Option<&(String, Span)>, model_span: Span, frame: rotor_model::Frame) -> Diag {
    let help = match frame {
        rotor_model::Frame::Rotating => {
            "in the rotating frame the spin enters the kinetic energy (e.g. \
             m*dot(V, cross(omega, R)) and the centrifugal potential); without it the model \
             does not turn, and `ν = ν_rot + ν_s` shifts its frequencies by a spin it does \
             not have; if the coordinates are fixed in the laboratory, declare `frame lab`"
        }
        rotor_model::Frame::Lab => {
            "in a lab-frame model the spin enters where the energies use it (a spinning \
             body's kinetic energy, a rotating damper written as c_r*(V - cross(omega, r))); \
             without it nothing in the model spins, and every spin gives the same modes"
        }
    };
    match spin {
        Some((name, span)) => Diag::warning(
            "W0003",
            format!("no energy, dissipation or force uses the spin `{name}`"),
            *span,
            "declared but unused",
        )
        .with_help(help),
        None => Diag::warning(
            "W0003",
            "the model declares no `spin`",
            model_span,
            "no spin in this model",
        )
        .with_help(format!(
            "declare exactly one, e.g. `spin w  # rad/s`; {help}"
        )),
    }
}

/// A `kinetic` term that depends on no rate: a warning.
#[cold]
fn kinetic_without_rates(name: &str, span: Span) -> Diag {
    Diag::warning(
        "W0001",
        format!("the kinetic term `{name}` does not depend on any rate"),
        span,
        "no rate in this term",
    )
    .with_help(
        "a kinetic energy depends on the rates; a term in the coordinates only acts as a potential \
         with the opposite sign: if that is meant, write it as `potential` with its sign changed",
    )
}

/// How many further uses of an unknown name its error shows.
const MAX_OTHER_USES: usize = 8;

/// `a → b → c`, shortened to its ends when long.
fn abbreviated_chain(chain: &[&str]) -> String {
    if chain.len() > 8 {
        format!(
            "{} → … → {}",
            chain[..4].join(" → "),
            chain[chain.len() - 3..].join(" → ")
        )
    } else {
        chain.join(" → ")
    }
}

fn fn_list() -> String {
    FUNCTIONS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Why a name cannot be declared, if it is reserved.
fn reserved_because(name: &str) -> Option<String> {
    if BUILTIN_CONSTS.contains(&name) {
        Some(format!("`{name}` is the built-in constant π"))
    } else if FUNCTIONS.iter().any(|(f, _)| *f == name) {
        Some(format!("`{name}` is a built-in function"))
    } else if KEYWORDS.contains(&name) {
        Some(format!("`{name}` is a statement keyword"))
    } else if SYNTAX_WORDS.contains(&name) {
        Some(format!(
            "`{name}` is a word of the `coord` and `force` statements"
        ))
    } else {
        None
    }
}

/// Validate and lower parsed statements. `src` is used for formula texts
/// and to place operators in messages; `file_span` is where file-level
/// problems point when the file has no `model` statement.
///
/// The result is `Err` with every problem found, or `Err` with no
/// diagnostics when `stmts` holds parse placeholders (the statements of
/// syntax errors, already reported by [`crate::syntax::parse`]).
pub fn lower(stmts: &[Stmt], src: &str, file_span: Span) -> Result<SymModel, Vec<Diag>> {
    lower_with(stmts, src, file_span, false)
}

/// [`lower`] for reading the expressions: every scalar `let` and `derived`
/// parameter that is a function of the parameters alone (a moment of
/// inertia, a stiffness) stays a symbol of its own name, listed with its
/// value in [`SymModel::named`]. Not for code generation: the tapes take
/// the parameters, not these names.
pub fn lower_named(stmts: &[Stmt], src: &str, file_span: Span) -> Result<SymModel, Vec<Diag>> {
    lower_with(stmts, src, file_span, true)
}

fn lower_with(
    stmts: &[Stmt],
    src: &str,
    file_span: Span,
    keep_names: bool,
) -> Result<SymModel, Vec<Diag>> {
    let mut lw = Lower {
        cx: Ctx::new(),
        src,
        stmts,
        decls: HashMap::new(),
        state: vec![State::Todo; stmts.len()],
        stack: Vec::new(),
        diags: Vec::new(),
        coords: Vec::new(),
        rate_syms: Vec::new(),
        const_of: None,
        saw_placeholder: false,
        unknown: Vec::new(),
        unknown_at: HashMap::new(),
        depth: 0,
        too_deep: false,
        node_depth: HashMap::new(),
        keep_names,
        spin_sym: None,
        named: Vec::new(),
    };
    lw.saw_placeholder = stmts.iter().any(has_placeholder);
    let mut title = String::new();
    let mut model_line: Option<Span> = None;
    let (mut frame, mut frame_line) = (rotor_model::Frame::Rotating, None);
    let (mut units, mut units_line) = (None, None);
    let mut spin: Option<(String, Span)> = None;
    // Where file-level problems point: the `model` line, else the first
    // statement, else the start of the file.
    let model_span = stmts
        .iter()
        .find(|s| matches!(s.kind, StmtKind::Model(_)))
        .or(stmts.first())
        .map_or(file_span, |s| s.span);
    // Pass 1: declare every name, checking duplicates and reserved words.
    for (i, s) in stmts.iter().enumerate() {
        let kind = match &s.kind {
            StmtKind::Model(t) => {
                if once(
                    &mut lw.diags,
                    &mut model_line,
                    s,
                    "model",
                    "a model file has one title",
                ) {
                    title = t.clone();
                }
                continue;
            }
            StmtKind::Frame(f) => {
                if once(
                    &mut lw.diags,
                    &mut frame_line,
                    s,
                    "frame",
                    "a model is written in one frame",
                ) {
                    frame = *f;
                }
                continue;
            }
            StmtKind::Units(u) => {
                if once(
                    &mut lw.diags,
                    &mut units_line,
                    s,
                    "units",
                    "a model has one unit system",
                ) {
                    units = Some(*u);
                }
                continue;
            }
            StmtKind::Param { .. } => DeclKind::Param,
            StmtKind::Derived(_) => DeclKind::Derived,
            StmtKind::Spin => DeclKind::Spin,
            StmtKind::Coord { .. } => DeclKind::Coord,
            StmtKind::Let(_) | StmtKind::Report(Some(_)) => DeclKind::Let,
            StmtKind::Report(None) => continue,
            StmtKind::Kinetic(_) | StmtKind::Potential(..) | StmtKind::Dissipation(_) => {
                DeclKind::Term
            }
            StmtKind::Force { .. } => DeclKind::Force,
        };
        if s.name.text.is_empty() {
            // The stand-in for input that did not parse at all.
            lw.saw_placeholder = true;
            continue;
        }
        let mut names = vec![(s.name.clone(), kind)];
        if let StmtKind::Coord { rate, .. } = &s.kind {
            names.push((rate.clone(), DeclKind::Rate));
        }
        for (n, k) in names {
            if n.text.is_empty() {
                // The missing rate of a coordinate that failed to parse.
                lw.saw_placeholder = true;
                continue;
            }
            if let Some(why) = reserved_because(&n.text) {
                lw.diags.push(
                    Diag::error(
                        "E0105",
                        format!("`{}` is reserved and cannot be declared", n.text),
                        n.span,
                        "reserved name",
                    )
                    .with_help(format!("{why}; choose another name")),
                );
                continue;
            }
            if let Some(&(_, _, first)) = lw.decls.get(&n.text) {
                lw.diags.push(
                    Diag::error(
                        "E0106",
                        format!("`{}` is declared twice", n.text),
                        n.span,
                        "declared again here",
                    )
                    .with_secondary(first, "first declared here")
                    .with_help("every name in a model file must be unique"),
                );
                continue;
            }
            lw.decls.insert(n.text.clone(), (i, k, n.span));
        }
        if let StmtKind::Spin = s.kind {
            if let Some((_, first)) = &spin {
                lw.diags.push(
                    Diag::error(
                        "E0107",
                        "more than one `spin` declaration",
                        s.span,
                        "second spin",
                    )
                    .with_secondary(*first, "first declared here")
                    .with_help("a model has one spin rate; remove one of them"),
                );
            } else {
                spin = Some((s.name.text.clone(), s.name.span));
            }
        }
    }
    // Pass 2: parameters, coordinates.
    let mut params: Vec<ParamDecl> = Vec::new();
    let mut ranges = Vec::new();
    let mut coords = Vec::new();
    let mut rates = Vec::new();
    let mut start = Vec::new();
    let mut coord_ranges_decl = Vec::new();
    for s in stmts {
        match &s.kind {
            StmtKind::Param { value, range, unit } => {
                match lw.constant(value, "default", &s.name.text) {
                    Some(x) => {
                        if let Some(r) = range {
                            ranges.push((params.len(), s, value, r));
                        }
                        let sym = lw.cx.symbol(&s.name.text);
                        params.push(ParamDecl {
                            name: s.name.text.clone(),
                            default: x,
                            unit: unit.clone(),
                            range: None,
                            sym,
                        });
                    }
                    None => lw.ensure_reported(s),
                }
            }
            StmtKind::Coord {
                rate,
                start: st,
                range,
            } => {
                if let Some(r) = range {
                    coord_ranges_decl.push((coords.len(), s, st.as_ref(), r));
                }
                let q = lw.cx.symbol(&s.name.text);
                let u = lw.cx.symbol(&rate.text);
                coords.push((s.name.text.clone(), q));
                rates.push((rate.text.clone(), u));
                lw.coords.push((q, u));
                lw.rate_syms.push(u);
                let x0 = match st {
                    Some(e) => match lw.constant(e, "start value", &s.name.text) {
                        Some(x) => x,
                        None => {
                            lw.ensure_reported(s);
                            0.0
                        }
                    },
                    None => 0.0,
                };
                start.push(x0);
            }
            _ => {}
        }
    }
    // File-level checks only when every statement parsed: a statement with
    // a syntax error may be the missing coordinate or kinetic term.
    if coords.is_empty() && !lw.saw_placeholder {
        lw.diags.push(
            Diag::error(
                "E0108",
                "the model has no coordinates",
                model_span,
                if stmts.is_empty() {
                    "this file declares nothing"
                } else {
                    "this model declares no `coord`"
                },
            )
            .with_help("declare each generalized coordinate with `coord NAME rate RATE_NAME`"),
        );
    }
    let spin_name = spin
        .clone()
        .map_or_else(|| "omega_s".to_string(), |(n, _)| n);
    let spin_sym = lw.cx.symbol(&spin_name);
    lw.spin_sym = Some(spin_sym);
    // Pass 3: everything, in file order; a definition is lowered where it
    // is first used (this order fixes the arena's node order, and so the
    // generated code).
    let mut kinetic = Vec::new();
    let mut potential = Vec::new();
    let mut dissipation = Vec::new();
    let mut lossy = Vec::new();
    let mut forces = Vec::new();
    let mut derived = Vec::new();
    let mut reports = Vec::new();
    let mut warnings = Vec::new();
    let forbidden_in_derived: Vec<(Id, String)> = coords
        .iter()
        .chain(rates.iter())
        .map(|(n, s)| (*s, n.clone()))
        .chain([(spin_sym, spin_name.clone())])
        .collect();
    for (i, s) in stmts.iter().enumerate() {
        let name = s.name.text.as_str();
        match &s.kind {
            StmtKind::Derived(e) => match lw.stmt_value(i, None) {
                Some(Val::S(v)) => {
                    if let Some((_, dep)) = forbidden_in_derived
                        .iter()
                        .find(|(sym, _)| lw.cx.depends_on_exact(v, *sym))
                    {
                        lw.diags.push(
                            Diag::error("E0109", format!("derived parameter `{name}` depends on `{dep}`"), e.span, "not a function of parameters only")
                                .with_help("derived parameters are computed from parameters; use `let` for expressions in the coordinates or the spin"),
                        );
                    } else {
                        derived.push((
                            name.to_string(),
                            v,
                            src[e.span.start..e.span.end].to_string(),
                        ));
                    }
                }
                _ => lw.ensure_reported(s),
            },
            StmtKind::Let(_) if lw.stmt_value(i, None).is_none() => lw.ensure_reported(s),
            StmtKind::Kinetic(e) | StmtKind::Potential(e, _) | StmtKind::Dissipation(e) => {
                match lw.stmt_value(i, None) {
                    Some(Val::S(v)) => {
                        let rate = lw
                            .rate_syms
                            .iter()
                            .find(|&&r| lw.cx.depends_on_exact(v, r))
                            .copied();
                        match s.kind {
                            StmtKind::Kinetic(_) => {
                                if rate.is_none() && !lw.rate_syms.is_empty() {
                                    warnings.push(kinetic_without_rates(name, e.span));
                                }
                                kinetic.push((name.to_string(), v))
                            }
                            StmtKind::Potential(..) => match rate {
                                Some(r) => {
                                    let rn = lw.cx.symbol_name(r).unwrap_or_default();
                                    lw.diags.push(potential_with_rate(name, &rn, e.span));
                                }
                                None => {
                                    potential.push(v);
                                    if let StmtKind::Potential(_, Some(l)) = &s.kind {
                                        if let Some(phi) = lw.loss_factor(name, l) {
                                            // Its viscous equivalent at f = ν_s, a dissipation
                                            // term of its own name (docs/physics.md §3).
                                            let hess = lw.hessian(v);
                                            let d = lw.viscous_equivalent(&hess, phi);
                                            dissipation.push((name.to_string(), d));
                                            lossy.push((name.to_string(), hess, phi));
                                        }
                                    }
                                }
                            },
                            _ if rate.is_none() => {
                                warnings.push(dissipation_without_rates(name, e.span))
                            }
                            _ => dissipation.push((name.to_string(), v)),
                        }
                    }
                    _ => lw.ensure_reported(s),
                }
            }
            StmtKind::Force { parts, active } => {
                let mut lowered = Vec::with_capacity(parts.len());
                for (at, value) in parts {
                    let p = lw.vector(at, &format!("the point of application of `{name}`"));
                    let f = lw.vector(value, &describe_stmt(s));
                    let (Some(p), Some(f)) = (p, f) else {
                        lw.ensure_reported(s);
                        continue;
                    };
                    if let Some(r) = lw
                        .rate_syms
                        .iter()
                        .find(|&&r| p.0.iter().any(|&c| lw.cx.depends_on_exact(c, r)))
                    {
                        let rn = lw.cx.symbol_name(*r).unwrap_or_default();
                        lw.diags.push(
                            Diag::error(
                                "E0110",
                                format!("the point of force `{name}` depends on the rate `{rn}`"),
                                at.span,
                                format!("depends on `{rn}`"),
                            )
                            .with_help(
                                "the point of application is a position: a function of the coordinates only",
                            ),
                        );
                        continue;
                    }
                    lowered.push((p, f));
                }
                if lowered.len() == parts.len() {
                    forces.push(ForceDecl {
                        name: name.to_string(),
                        parts: lowered,
                        active: *active,
                    });
                }
            }
            StmtKind::Report(value) => {
                let (v, span) = match value {
                    Some(e) => (lw.stmt_value(i, None), e.span),
                    None => (lw.name_value(name, s.name.span), s.name.span),
                };
                match v {
                    Some(Val::M(_)) => lw.diags.push(
                        Diag::error(
                            "E0111",
                            format!("cannot report `{name}`: it is a matrix"),
                            span,
                            "this is a matrix",
                        )
                        .with_help(
                            "report scalars or vectors, e.g. a column of the matrix: M*[1, 0, 0]",
                        ),
                    ),
                    Some(v) => {
                        let comps: Vec<Id> = match &v {
                            Val::S(x) => vec![*x],
                            Val::V(x) => x.0.to_vec(),
                            Val::M(_) => Vec::new(),
                        };
                        let rate = lw
                            .rate_syms
                            .iter()
                            .find(|&&r| comps.iter().any(|&c| lw.cx.depends_on_exact(c, r)))
                            .copied();
                        match rate {
                            Some(r) => {
                                let rn = lw.cx.symbol_name(r).unwrap_or_default();
                                lw.diags.push(report_with_rate(name, &rn, span));
                            }
                            None => reports.push((name.to_string(), v)),
                        }
                    }
                    None => lw.ensure_reported(s),
                }
            }
            _ => {}
        }
    }
    let has_kinetic = stmts.iter().any(|s| matches!(s.kind, StmtKind::Kinetic(_)));
    if !has_kinetic && !coords.is_empty() && !lw.saw_placeholder {
        lw.diags.push(
            Diag::error(
                "E0112",
                "the model has no kinetic energy",
                model_span,
                "this model has no `kinetic` term",
            )
            .with_help(
                "add at least one `kinetic NAME = ...` term; without it the mass matrix is zero",
            ),
        );
    }
    // The parameters' valid ranges, last: their constants then come after
    // every node of the model in the arena, and so leave its order alone.
    for (k, s, value, r) in ranges {
        let name = &s.name.text;
        match lw.range(r, name) {
            Some(range) => {
                if !range.contains(params[k].default) {
                    let shown = &src[r.span.start..r.span.end];
                    let default = &src[value.span.start..value.span.end];
                    lw.value_outside(
                        "E0115",
                        ("default", ""),
                        name,
                        default,
                        value.span,
                        shown,
                        r.span,
                    );
                }
                params[k].range = Some(range);
            }
            None => lw.ensure_reported(s),
        }
    }
    let mut coord_ranges = vec![None; coords.len()];
    for (k, s, st, r) in coord_ranges_decl {
        let name = &s.name.text;
        match lw.range(r, name) {
            Some(range) => {
                if !range.contains(start[k]) {
                    let shown = &src[r.span.start..r.span.end];
                    let (value, at) = match st {
                        Some(e) => (&src[e.span.start..e.span.end], e.span),
                        None => ("0 (no `start` given)", s.name.span),
                    };
                    lw.value_outside(
                        "E0117",
                        ("start", " (`start VALUE`)"),
                        name,
                        value,
                        at,
                        shown,
                        r.span,
                    );
                }
                coord_ranges[k] = Some(range);
            }
            None => lw.ensure_reported(s),
        }
    }
    lw.report_unknown();
    if !lw.diags.is_empty() || lw.saw_placeholder {
        let mut d = lw.diags;
        d.sort_by_key(|d| d.primary.0.start);
        return Err(d);
    }
    let named = lw.named.into_iter().map(|k| (k.1, k.2, k.3)).collect();
    let cx = lw.cx;
    let (t, u) = (cx.sum(kinetic.iter().map(|k| k.1)), cx.sum(potential));
    let dd = cx.sum(dissipation.iter().map(|d| d.1));
    let uses_spin = [t, u, dd]
        .into_iter()
        .chain(forces.iter().flat_map(|f| f.values().chain(f.points())))
        .any(|v| cx.depends_on_exact(v, spin_sym));
    if !uses_spin && !coords.is_empty() {
        warnings.push(spin_unused(spin.as_ref(), model_span, frame));
    }
    Ok(SymModel {
        ctx: cx,
        title,
        frame,
        units,
        coords,
        rates,
        spin: (spin_name, spin_sym),
        params,
        derived,
        start,
        coord_ranges,
        kinetic: t,
        kinetic_terms: kinetic,
        potential: u,
        forces,
        dissipation: dd,
        dissipation_terms: dissipation,
        loss_terms: lossy,
        reports,
        warnings,
        named,
    })
}
