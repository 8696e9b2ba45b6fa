//! Validation and lowering: statements → a symbolic model in a `symlag`
//! arena. Every problem is collected; nothing panics on user input.

use std::collections::HashMap;

use symlag::{Ctx, Id, Mat3, Vec3};

use crate::diag::{Diag, Span};
use crate::syntax::{BinOp, Expr, ExprKind, KEYWORDS, Stmt, StmtKind, suggest};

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
    /// Its symbol.
    pub sym: Id,
}

/// A generalized force contribution: a force vector at a point.
#[derive(Debug, Clone)]
pub struct ForceDecl {
    /// Name.
    pub name: String,
    /// Point of application `P(q)`.
    pub at: Vec3,
    /// Force `F(q, q̇)`.
    pub value: Vec3,
}

/// The model as symbolic expressions, ready for differentiation.
#[derive(Debug)]
pub struct SymModel {
    /// The arena holding every expression below.
    pub ctx: Ctx,
    /// Title from `model "..."`.
    pub title: String,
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
    /// Kinetic energy T.
    pub kinetic: Id,
    /// Potential energy U.
    pub potential: Id,
    /// Applied forces.
    pub forces: Vec<ForceDecl>,
    /// Dissipation function D.
    pub dissipation: Id,
    /// Reported quantities.
    pub reports: Vec<(String, Val)>,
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

#[derive(Clone, Copy, PartialEq)]
enum DeclKind {
    Param,
    Derived,
    Spin,
    Coord,
    Rate,
    Let,
    Term,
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
    stmts: &'a [Stmt],
    decls: HashMap<String, (usize, DeclKind, Span)>,
    state: Vec<State>,
    stack: Vec<usize>,
    diags: Vec<Diag>,
    coords: Vec<(Id, Id)>,
    rate_syms: Vec<Id>,
    /// True while lowering a constant (a default or start value).
    const_only: bool,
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
                    "reduce the vector with dot(a, b), norm2(v) or a component like v.x"
                }
                (Val::S(_), "vector") => "build a vector with [x, y, z]",
                _ => "check the expression's type",
            }),
        );
        None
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

    /// The value of a declared name, lowering its definition on first use.
    fn name_value(&mut self, name: &str, span: Span) -> Option<Val> {
        let cx = &self.cx;
        if name == "pi" {
            return Some(Val::S(cx.constant(std::f64::consts::PI)));
        }
        let Some(&(idx, kind, _)) = self.decls.get(name) else {
            let cands: Vec<&str> = self
                .decls
                .keys()
                .map(String::as_str)
                .chain(BUILTIN_CONSTS.iter().copied())
                .collect();
            let help = match suggest(name, cands.iter().copied()) {
                Some(s) => format!("did you mean `{s}`?"),
                None if FUNCTIONS.iter().any(|(f, _)| *f == name) => {
                    format!("`{name}` is a function: call it as `{name}(...)`")
                }
                None => "declare it with `param`, `derived`, `coord`, `spin` or `let`".to_string(),
            };
            return self.err(
                Diag::error(
                    "E0101",
                    format!("unknown name `{name}`"),
                    span,
                    "not declared",
                )
                .with_help(help),
            );
        };
        if self.const_only {
            return self.err(
                Diag::error("E0102", format!("a default value must be a constant, but `{name}` is a name"), span, "not a constant")
                    .with_help("write a number (expressions of numbers and `pi` are fine); use `derived` for values computed from parameters"),
            );
        }
        match kind {
            DeclKind::Param | DeclKind::Spin | DeclKind::Coord | DeclKind::Rate => {
                return Some(Val::S(cx.symbol(name)));
            }
            DeclKind::Derived | DeclKind::Let | DeclKind::Term => {}
        }
        match self.state[idx].clone() {
            State::Done(v) => Some(v),
            State::Failed => None,
            State::Busy => {
                let start = self.stack.iter().position(|&i| i == idx).unwrap_or(0);
                let chain: Vec<&str> = self.stack[start..]
                    .iter()
                    .map(|&i| self.stmts[i].name.text.as_str())
                    .chain([name])
                    .collect();
                let mut d = Diag::error(
                    "E0103",
                    format!(
                        "`{name}` is defined in terms of itself: {}",
                        chain.join(" → ")
                    ),
                    span,
                    "used here while it is being defined",
                )
                .with_help("break the cycle: one of these definitions must not use the others");
                d = d.with_secondary(self.stmts[idx].name.span, format!("`{name}` defined here"));
                self.state[idx] = State::Failed;
                self.err(d)
            }
            State::Todo => {
                self.state[idx] = State::Busy;
                self.stack.push(idx);
                let stmt = &self.stmts[idx];
                let v = match &stmt.kind {
                    StmtKind::Derived(e) => self.scalar(e, "a derived parameter").map(Val::S),
                    StmtKind::Let(e) => self.expr(e),
                    StmtKind::Kinetic(e) | StmtKind::Potential(e) | StmtKind::Dissipation(e) => {
                        self.scalar(e, "an energy term").map(Val::S)
                    }
                    StmtKind::Report(Some(e)) => self.expr(e),
                    _ => None,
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

    fn expr(&mut self, e: &Expr) -> Option<Val> {
        match &e.kind {
            ExprKind::Num(x) => Some(Val::S(self.cx.constant(*x))),
            ExprKind::Ident(n) => self.name_value(n, e.span),
            ExprKind::Neg(a) => {
                let v = self.expr(a)?;
                let cx = &self.cx;
                Some(match v {
                    Val::S(s) => Val::S(cx.neg(s)),
                    Val::V(v) => Val::V(cx.vneg(v)),
                    Val::M(m) => Val::M(cx.mscale(cx.constant(-1.0), m)),
                })
            }
            ExprKind::Binary(op, a, b) => {
                let (va, vb) = (self.expr(a), self.expr(b));
                let (va, vb) = (va?, vb?);
                self.binary(*op, va, vb, a.span, b.span, e.span)
            }
            ExprKind::Field(a, f, fspan) => {
                let v = self.expr(a)?;
                let i = match f.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    _ => {
                        return self.err(
                            Diag::error(
                                "E0202",
                                format!("unknown component `.{f}`"),
                                *fspan,
                                "not a component",
                            )
                            .with_help("vector components are `.x`, `.y`, `.z`"),
                        );
                    }
                };
                match v {
                    Val::V(v) => Some(Val::S(v.0[i])),
                    _ => self.err(
                        Diag::error(
                            "E0202",
                            format!("`.{f}` needs a vector, found {}", v.kind()),
                            a.span,
                            format!("this is {}", v.kind()),
                        )
                        .with_help("components exist only on vectors"),
                    ),
                }
            }
            ExprKind::List(items) => self.list(items, e.span),
            ExprKind::Call(f, fspan, args) => self.call(f, *fspan, args, e.span),
        }
    }

    fn list(&mut self, items: &[Expr], span: Span) -> Option<Val> {
        if items.len() != 3 {
            return self.err(
                Diag::error(
                    "E0203",
                    format!("a vector has 3 components, found {}", items.len()),
                    span,
                    "here",
                )
                .with_help("write `[x, y, z]`, or a matrix as `[[a, b, c], [d, e, f], [g, h, i]]`"),
            );
        }
        let vals: Vec<Option<Val>> = items.iter().map(|i| self.expr(i)).collect();
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        match (vals[0], vals[1], vals[2]) {
            (Val::S(a), Val::S(b), Val::S(c)) => Some(Val::V(Vec3([a, b, c]))),
            (Val::V(a), Val::V(b), Val::V(c)) => Some(Val::M(Mat3([a.0, b.0, c.0]))),
            _ => self.err(
                Diag::error("E0203", "the entries of `[...]` must be all scalars (a vector) or all vectors (matrix rows)", span, "mixed entries")
                    .with_help("write `[x, y, z]` or `[[a, b, c], [d, e, f], [g, h, i]]`"),
            ),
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
                    (BinOp::Mul, V(_), V(_)) => {
                        ("*", "vectors multiply with dot(a, b) or cross(a, b)")
                    }
                    (BinOp::Mul, V(_), M(_)) => {
                        ("*", "write the matrix on the left: M*v, or transpose(M)*v")
                    }
                    (BinOp::Div, _, _) => ("/", "only division by a scalar is defined"),
                    (BinOp::Pow, V(_), _) => ("^", "for |v|^2 write norm2(v)"),
                    (BinOp::Pow, _, _) => ("^", "powers take a scalar base and a scalar exponent"),
                    (BinOp::Add, _, _) => ("+", "both sides of `+` must be of the same kind"),
                    (BinOp::Sub, _, _) => ("-", "both sides of `-` must be of the same kind"),
                    (BinOp::Mul, _, _) => ("*", "check the kinds of the operands"),
                };
                return self.err(
                    Diag::error(
                        "E0204",
                        format!("cannot apply `{sym}` to {} and {}", a.kind(), b.kind()),
                        whole,
                        "invalid operation",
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
        let Some(&(_, sig)) = FUNCTIONS.iter().find(|(n, _)| *n == f) else {
            let help = match suggest(f, FUNCTIONS.iter().map(|(n, _)| *n)) {
                Some(s) => format!("did you mean `{s}`? Functions: {}", fn_list()),
                None => format!("functions: {}", fn_list()),
            };
            return self.err(
                Diag::error(
                    "E0301",
                    format!("unknown function `{f}`"),
                    fspan,
                    "not a function",
                )
                .with_help(help),
            );
        };
        let arity = match f {
            "identity" => 0,
            "dot" | "cross" | "outer" => 2,
            _ => 1,
        };
        if args.len() != arity {
            return self.err(
                Diag::error(
                    "E0302",
                    format!(
                        "`{f}` takes {arity} argument{}, found {}",
                        if arity == 1 { "" } else { "s" },
                        args.len()
                    ),
                    span,
                    "wrong number of arguments",
                )
                .with_help(format!("usage: {sig}")),
            );
        }
        if f == "dt" && self.const_only {
            return self.err(
                Diag::error(
                    "E0102",
                    "a default value must be a constant",
                    span,
                    "not a constant",
                )
                .with_help("write a number"),
            );
        }
        let vals: Vec<Option<Val>> = args.iter().map(|a| self.expr(a)).collect();
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        use Val::*;
        let cx = &self.cx;
        let r = match (f, vals.as_slice()) {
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
                    .find(|&&r| ids.iter().any(|&i| cx.depends_on(i, r)))
                {
                    let rn = cx.symbol_name(*r).unwrap_or_default();
                    return self.err(
                        Diag::error("E0303", format!("dt() of an expression that contains the rate `{rn}`"), args[0].span, "depends on a rate")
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
                return self.err(
                    Diag::error(
                        "E0304",
                        format!("`{f}` cannot take {}", kinds.join(" and ")),
                        span,
                        "wrong argument kind",
                    )
                    .with_help(format!("usage: {sig}")),
                );
            }
        };
        Some(r)
    }

    fn constant(&mut self, e: &Expr, what: &str, name: &str) -> Option<f64> {
        self.const_only = true;
        let v = self.scalar(e, what);
        self.const_only = false;
        let v = v?;
        match self.cx.as_const(v) {
            Some(x) if x.is_finite() => Some(x),
            Some(x) => {
                self.diags.push(
                    Diag::error("E0104", format!("the {what} of `{name}` is {x}, not a finite number"), e.span, "not finite")
                        .with_help("give a finite number; infinite values (e.g. Q = inf) can be set at run time with --set"),
                );
                None
            }
            None => {
                self.diags.push(
                    Diag::error(
                        "E0102",
                        format!("the {what} of `{name}` must be a constant"),
                        e.span,
                        "not a constant",
                    )
                    .with_help("write a number"),
                );
                None
            }
        }
    }
}

fn fn_list() -> String {
    FUNCTIONS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Validate and lower parsed statements. `src` is used for formula texts.
pub fn lower(stmts: &[Stmt], src: &str, file_span: Span) -> Result<SymModel, Vec<Diag>> {
    let mut lw = Lower {
        cx: Ctx::new(),
        stmts,
        decls: HashMap::new(),
        state: vec![State::Todo; stmts.len()],
        stack: Vec::new(),
        diags: Vec::new(),
        coords: Vec::new(),
        rate_syms: Vec::new(),
        const_only: false,
    };
    let mut title = String::new();
    let mut spin: Option<(String, Span)> = None;
    // Pass 1: declare every name, checking duplicates and reserved words.
    for (i, s) in stmts.iter().enumerate() {
        let kind = match &s.kind {
            StmtKind::Model(t) => {
                title = t.clone();
                continue;
            }
            StmtKind::Param { .. } => DeclKind::Param,
            StmtKind::Derived(_) => DeclKind::Derived,
            StmtKind::Spin => DeclKind::Spin,
            StmtKind::Coord { .. } => DeclKind::Coord,
            StmtKind::Let(_) | StmtKind::Report(Some(_)) => DeclKind::Let,
            StmtKind::Report(None) => continue,
            StmtKind::Kinetic(_)
            | StmtKind::Potential(_)
            | StmtKind::Dissipation(_)
            | StmtKind::Force { .. } => DeclKind::Term,
        };
        let mut names = vec![(s.name.clone(), kind)];
        if let StmtKind::Coord { rate, .. } = &s.kind {
            names.push((rate.clone(), DeclKind::Rate));
        }
        for (n, k) in names {
            let reserved = BUILTIN_CONSTS.contains(&n.text.as_str())
                || FUNCTIONS.iter().any(|(f, _)| *f == n.text)
                || KEYWORDS.contains(&n.text.as_str())
                || ["rate", "start", "at"].contains(&n.text.as_str());
            if reserved {
                lw.diags.push(
                    Diag::error(
                        "E0105",
                        format!("`{}` is reserved and cannot be declared", n.text),
                        n.span,
                        "reserved name",
                    )
                    .with_help("choose another name"),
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
                    .with_help("a model has one spin rate"),
                );
            } else {
                spin = Some((s.name.text.clone(), s.name.span));
            }
        }
    }
    // Pass 2: parameters, coordinates.
    let mut params = Vec::new();
    let mut coords = Vec::new();
    let mut rates = Vec::new();
    let mut start = Vec::new();
    for s in stmts {
        match &s.kind {
            StmtKind::Param { value, unit } => {
                if let Some(x) = lw.constant(value, "default", &s.name.text) {
                    let sym = lw.cx.symbol(&s.name.text);
                    params.push(ParamDecl {
                        name: s.name.text.clone(),
                        default: x,
                        unit: unit.clone(),
                        sym,
                    });
                }
            }
            StmtKind::Coord { rate, start: st } => {
                let q = lw.cx.symbol(&s.name.text);
                let u = lw.cx.symbol(&rate.text);
                coords.push((s.name.text.clone(), q));
                rates.push((rate.text.clone(), u));
                lw.coords.push((q, u));
                lw.rate_syms.push(u);
                let x0 = match st {
                    Some(e) => lw.constant(e, "start value", &s.name.text).unwrap_or(0.0),
                    None => 0.0,
                };
                start.push(x0);
            }
            _ => {}
        }
    }
    if coords.is_empty() {
        lw.diags.push(
            Diag::error(
                "E0108",
                "the model has no coordinates",
                file_span,
                "in this file",
            )
            .with_help("declare each generalized coordinate with `coord NAME rate RATE_NAME`"),
        );
    }
    let spin_name = spin.map_or_else(|| "omega_s".to_string(), |(n, _)| n);
    let spin_sym = lw.cx.symbol(&spin_name);
    // Pass 3: everything else, in file order.
    let mut kinetic = Vec::new();
    let mut potential = Vec::new();
    let mut dissipation = Vec::new();
    let mut forces = Vec::new();
    let mut derived = Vec::new();
    let mut reports = Vec::new();
    let forbidden_in_derived: Vec<(Id, String)> = coords
        .iter()
        .chain(rates.iter())
        .map(|(n, s)| (*s, n.clone()))
        .chain([(spin_sym, spin_name.clone())])
        .collect();
    for s in stmts {
        let name = s.name.text.as_str();
        match &s.kind {
            StmtKind::Derived(e) => {
                if let Some(Val::S(v)) = lw.name_value(name, s.name.span) {
                    if let Some((_, dep)) = forbidden_in_derived
                        .iter()
                        .find(|(sym, _)| lw.cx.depends_on(v, *sym))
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
            }
            StmtKind::Let(_) => {
                lw.name_value(name, s.name.span);
            }
            StmtKind::Kinetic(_) | StmtKind::Potential(_) | StmtKind::Dissipation(_) => {
                if let Some(Val::S(v)) = lw.name_value(name, s.name.span) {
                    match s.kind {
                        StmtKind::Kinetic(_) => kinetic.push(v),
                        StmtKind::Potential(_) => potential.push(v),
                        _ => dissipation.push(v),
                    }
                }
            }
            StmtKind::Force { at, value } => {
                let p = lw.vector(at, "the point of application");
                let f = lw.vector(value, "a force");
                if let (Some(p), Some(f)) = (p, f) {
                    if let Some(r) = lw
                        .rate_syms
                        .iter()
                        .find(|&&r| p.0.iter().any(|&c| lw.cx.depends_on(c, r)))
                    {
                        let rn = lw.cx.symbol_name(*r).unwrap_or_default();
                        lw.diags.push(
                            Diag::error(
                                "E0110",
                                format!("the point of force `{name}` depends on the rate `{rn}`"),
                                at.span,
                                "a point must be a position",
                            )
                            .with_help(
                                "the point of application is a function of the coordinates only",
                            ),
                        );
                    } else {
                        forces.push(ForceDecl {
                            name: name.to_string(),
                            at: p,
                            value: f,
                        });
                    }
                }
            }
            StmtKind::Report(value) => {
                let v = match value {
                    Some(_) => lw.name_value(name, s.name.span),
                    None => lw.name_value(name, s.name.span),
                };
                match v {
                    Some(Val::M(_)) => lw.diags.push(
                        Diag::error(
                            "E0111",
                            format!("cannot report `{name}`: it is a matrix"),
                            s.span,
                            "a matrix",
                        )
                        .with_help("report scalars or vectors"),
                    ),
                    Some(v) => reports.push((name.to_string(), v)),
                    None => {}
                }
            }
            _ => {}
        }
    }
    if kinetic.is_empty() && !coords.is_empty() {
        lw.diags.push(
            Diag::error(
                "E0112",
                "the model has no kinetic energy",
                file_span,
                "in this file",
            )
            .with_help(
                "add at least one `kinetic NAME = ...` term; without it the mass matrix is zero",
            ),
        );
    }
    if !lw.diags.is_empty() {
        let mut d = lw.diags;
        d.sort_by_key(|d| d.primary.0.start);
        return Err(d);
    }
    let cx = lw.cx;
    let (t, u, dd) = (cx.sum(kinetic), cx.sum(potential), cx.sum(dissipation));
    Ok(SymModel {
        ctx: cx,
        title,
        coords,
        rates,
        spin: (spin_name, spin_sym),
        params,
        derived,
        start,
        kinetic: t,
        potential: u,
        forces,
        dissipation: dd,
        reports,
    })
}
