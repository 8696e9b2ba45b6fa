//! Validation and lowering: statements → a symbolic model in a `symlag`
//! arena. Every problem is collected; nothing panics on user input.
//!
//! Three passes over the statements (`declare.rs`: every name, then the
//! parameters and coordinates; `terms.rs`: everything else in file order),
//! the expressions lowered in `expr.rs`, the messages in `messages.rs`.

mod declare;
mod expr;
mod messages;
mod terms;

use std::collections::HashMap;

use symlag::{Ctx, Id, Mat3, Vec3};

use crate::diag::{Diag, Span};
use crate::syntax::{Stmt, StmtKind};

use messages::{no_coordinates, no_kinetic_energy, spin_unused};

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
    lw.saw_placeholder = stmts.iter().any(declare::has_placeholder);
    // Where file-level problems point: the `model` line, else the first
    // statement, else the start of the file.
    let model_span = stmts
        .iter()
        .find(|s| matches!(s.kind, StmtKind::Model(_)))
        .or(stmts.first())
        .map_or(file_span, |s| s.span);
    let head = lw.declare();
    let mut vars = lw.variables();
    // File-level checks only when every statement parsed: a statement with
    // a syntax error may be the missing coordinate or kinetic term.
    if vars.coords.is_empty() && !lw.saw_placeholder {
        lw.diags.push(no_coordinates(stmts.is_empty(), model_span));
    }
    let spin_name = head
        .spin
        .clone()
        .map_or_else(|| "omega_s".to_string(), |(n, _)| n);
    let spin_sym = lw.cx.symbol(&spin_name);
    lw.spin_sym = Some(spin_sym);
    let forbidden_in_derived: Vec<(Id, String)> = vars
        .coords
        .iter()
        .chain(vars.rates.iter())
        .map(|(n, s)| (*s, n.clone()))
        .chain([(spin_sym, spin_name.clone())])
        .collect();
    let terms = lw.terms(&forbidden_in_derived);
    let has_kinetic = stmts.iter().any(|s| matches!(s.kind, StmtKind::Kinetic(_)));
    if !has_kinetic && !vars.coords.is_empty() && !lw.saw_placeholder {
        lw.diags.push(no_kinetic_energy(model_span));
    }
    let coord_ranges = lw.check_ranges(&mut vars);
    lw.report_unknown();
    if !lw.diags.is_empty() || lw.saw_placeholder {
        let mut d = lw.diags;
        d.sort_by_key(|d| d.primary.0.start);
        return Err(d);
    }
    let named = lw.named.into_iter().map(|k| (k.1, k.2, k.3)).collect();
    let model = Model {
        head,
        vars,
        terms,
        coord_ranges,
        spin: (spin_name, spin_sym),
        named,
    };
    Ok(model.assemble(lw.cx, model_span))
}

/// A model that lowered without errors, in the parts the passes found.
struct Model<'a> {
    head: declare::Header,
    vars: declare::Variables<'a>,
    terms: terms::Terms,
    coord_ranges: Vec<Option<ParamRange>>,
    spin: (String, Id),
    named: Vec<(String, Id, Id)>,
}

impl Model<'_> {
    /// The symbolic model: T, U and D summed, and the warning for a spin
    /// nothing uses (`model_span` is where it points without a `spin`).
    fn assemble(self, cx: Ctx, model_span: Span) -> SymModel {
        let Model {
            head,
            vars,
            mut terms,
            coord_ranges,
            spin,
            named,
        } = self;
        let (t, u) = (
            cx.sum(terms.kinetic.iter().map(|k| k.1)),
            cx.sum(terms.potential),
        );
        let dd = cx.sum(terms.dissipation.iter().map(|d| d.1));
        let uses_spin = [t, u, dd]
            .into_iter()
            .chain(
                terms
                    .forces
                    .iter()
                    .flat_map(|f| f.values().chain(f.points())),
            )
            .any(|v| cx.depends_on_exact(v, spin.1));
        if !uses_spin && !vars.coords.is_empty() {
            terms
                .warnings
                .push(spin_unused(head.spin.as_ref(), model_span, head.frame));
        }
        SymModel {
            ctx: cx,
            title: head.title,
            frame: head.frame,
            units: head.units,
            coords: vars.coords,
            rates: vars.rates,
            spin,
            params: vars.params,
            derived: terms.derived,
            start: vars.start,
            coord_ranges,
            kinetic: t,
            kinetic_terms: terms.kinetic,
            potential: u,
            forces: terms.forces,
            dissipation: dd,
            dissipation_terms: terms.dissipation,
            loss_terms: terms.lossy,
            reports: terms.reports,
            warnings: terms.warnings,
            named,
        }
    }
}
