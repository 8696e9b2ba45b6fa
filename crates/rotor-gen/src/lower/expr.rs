//! Lowering expressions: names (a definition lowered at its first use),
//! operators, components, vectors and matrices, calls of the built-in
//! functions, constants.

use symlag::{Id, Mat3, Vec3};

use crate::diag::{Diag, Span, suggest};
use crate::syntax::{BinOp, Expr, ExprKind, StmtKind};

use super::messages::describe_stmt;
use super::{DeclKind, FUNCTIONS, Lower, MAX_LOWER_DEPTH, MAX_SYMBOLIC_DEPTH, State, Val};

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

impl Lower<'_> {
    pub(super) fn err(&mut self, d: Diag) -> Option<Val> {
        self.diags.push(d);
        None
    }

    pub(super) fn scalar(&mut self, e: &Expr, what: &str) -> Option<Id> {
        let v = self.expr(e)?;
        expect_kind(&mut self.diags, v, "scalar", e.span, what)?;
        match v {
            Val::S(s) => Some(s),
            _ => None,
        }
    }

    pub(super) fn vector(&mut self, e: &Expr, what: &str) -> Option<Vec3> {
        let v = self.expr(e)?;
        expect_kind(&mut self.diags, v, "vector", e.span, what)?;
        match v {
            Val::V(s) => Some(s),
            _ => None,
        }
    }

    /// The span of the operator between two operands, found in the source.
    pub(super) fn operator_span(&self, op: char, a: Span, b: Span) -> Option<Span> {
        let gap = self.src.get(a.end..b.start)?;
        gap.find(op).map(|i| Span::new(a.end + i, a.end + i + 1))
    }

    /// The value of a declared name, lowering its definition on first use.
    pub(super) fn name_value(&mut self, name: &str, span: Span) -> Option<Val> {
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
    pub(super) fn kept_name(&mut self, idx: usize, name: &str, value: Id) -> Option<Id> {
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
    pub(super) fn stmt_value(&mut self, idx: usize, used_at: Option<Span>) -> Option<Val> {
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
    pub(super) fn expr(&mut self, e: &Expr) -> Option<Val> {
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

    pub(super) fn neg(&self, v: Val) -> Val {
        let cx = &self.cx;
        match v {
            Val::S(s) => Val::S(cx.neg(s)),
            Val::V(v) => Val::V(cx.vneg(v)),
            Val::M(m) => Val::M(cx.mscale(cx.constant(-1.0), m)),
        }
    }

    #[inline(never)]
    pub(super) fn field(&mut self, v: Val, vspan: Span, f: &str, fspan: Span) -> Option<Val> {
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

    /// The depth of the deepest expression in `v` (memoized, iterative).
    pub(super) fn symbolic_depth(&mut self, v: Val) -> u32 {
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

    pub(super) fn list(&mut self, items: &[Expr], span: Span) -> Option<Val> {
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

    #[inline(never)]
    pub(super) fn assemble(&mut self, items: &[Expr], vals: &[Val], span: Span) -> Option<Val> {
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

    pub(super) fn binary(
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

    pub(super) fn call(&mut self, f: &str, fspan: Span, args: &[Expr], span: Span) -> Option<Val> {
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
    pub(super) fn check_call(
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
    pub(super) fn apply(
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

    pub(super) fn constant(&mut self, e: &Expr, what: &'static str, name: &str) -> Option<f64> {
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
}

fn fn_list() -> String {
    FUNCTIONS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}
