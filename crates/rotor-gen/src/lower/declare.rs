//! Passes 1 and 2 of the lowering: every name declared (duplicates and
//! reserved words refused), then the parameters and the coordinates; and,
//! last of all, their declared ranges.

use symlag::Id;

use crate::diag::{Diag, Span};
use crate::syntax::{Expr, ExprKind, Name, RangeDecl, Stmt, StmtKind};

use super::messages::reserved_because;
use super::{DeclKind, Lower, ParamDecl, ParamRange};

/// The names an expression refers to (no recursion: trees may be deep).
pub(super) fn names_in<'e>(e: &'e Expr, out: &mut Vec<&'e str>) {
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
pub(super) fn has_placeholder(s: &Stmt) -> bool {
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
pub(super) fn once(
    diags: &mut Vec<Diag>,
    first: &mut Option<Span>,
    s: &Stmt,
    what: &str,
    why: &str,
) -> bool {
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
pub(super) fn deferred_expr(s: &Stmt) -> Option<&Expr> {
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

/// What pass 1 finds besides the declarations: the statements a model has
/// once, and the spin.
pub(super) struct Header {
    /// Title from `model "..."`.
    pub(super) title: String,
    /// The frame (`frame`; rotating by default).
    pub(super) frame: rotor_model::Frame,
    /// The unit system (`units`), if declared.
    pub(super) units: Option<rotor_model::Units>,
    /// The spin's name and where it is declared.
    pub(super) spin: Option<(String, Span)>,
}

/// What pass 2 finds: the parameters and the coordinates.
#[derive(Default)]
pub(super) struct Variables<'a> {
    pub(super) params: Vec<ParamDecl>,
    /// The parameters with a declared range: index in `params`, the
    /// statement, its default, its range (checked last).
    pub(super) ranges: Vec<(usize, &'a Stmt, &'a Expr, &'a RangeDecl)>,
    pub(super) coords: Vec<(String, Id)>,
    pub(super) rates: Vec<(String, Id)>,
    pub(super) start: Vec<f64>,
    /// The coordinates with a declared range: index in `coords`, the
    /// statement, its start, its range (checked last).
    pub(super) coord_ranges: Vec<(usize, &'a Stmt, Option<&'a Expr>, &'a RangeDecl)>,
}

impl<'a> Lower<'a> {
    /// Pass 1: declare every name, checking duplicates and reserved words.
    pub(super) fn declare(&mut self) -> Header {
        let mut head = Header {
            title: String::new(),
            frame: rotor_model::Frame::Rotating,
            units: None,
            spin: None,
        };
        let (mut model_line, mut frame_line, mut units_line) = (None, None, None);
        let stmts = self.stmts;
        for (i, s) in stmts.iter().enumerate() {
            let kind = match &s.kind {
                StmtKind::Model(t) => {
                    if once(
                        &mut self.diags,
                        &mut model_line,
                        s,
                        "model",
                        "a model file has one title",
                    ) {
                        head.title = t.clone();
                    }
                    continue;
                }
                StmtKind::Frame(f) => {
                    if once(
                        &mut self.diags,
                        &mut frame_line,
                        s,
                        "frame",
                        "a model is written in one frame",
                    ) {
                        head.frame = *f;
                    }
                    continue;
                }
                StmtKind::Units(u) => {
                    if once(
                        &mut self.diags,
                        &mut units_line,
                        s,
                        "units",
                        "a model has one unit system",
                    ) {
                        head.units = Some(*u);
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
                self.saw_placeholder = true;
                continue;
            }
            self.declare_names(i, s, kind);
            if let StmtKind::Spin = s.kind {
                self.declare_spin(s, &mut head.spin);
            }
        }
        head
    }

    /// The names statement `i` declares (its name, a coordinate's rate).
    fn declare_names(&mut self, i: usize, s: &Stmt, kind: DeclKind) {
        let mut names = vec![(s.name.clone(), kind)];
        if let StmtKind::Coord { rate, .. } = &s.kind {
            names.push((rate.clone(), DeclKind::Rate));
        }
        for (n, k) in names {
            if n.text.is_empty() {
                // The missing rate of a coordinate that failed to parse.
                self.saw_placeholder = true;
                continue;
            }
            if let Some(why) = reserved_because(&n.text) {
                self.diags.push(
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
            if let Some(&(_, _, first)) = self.decls.get(&n.text) {
                self.diags.push(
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
            self.decls.insert(n.text.clone(), (i, k, n.span));
        }
    }

    /// The `spin` statement `s`: the first is the spin, another one E0107.
    fn declare_spin(&mut self, s: &Stmt, spin: &mut Option<(String, Span)>) {
        if let Some((_, first)) = spin {
            self.diags.push(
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
            *spin = Some((s.name.text.clone(), s.name.span));
        }
    }

    /// Pass 2: the parameters and the coordinates, with their constants.
    pub(super) fn variables(&mut self) -> Variables<'a> {
        let mut vars = Variables::default();
        let stmts = self.stmts;
        for s in stmts {
            match &s.kind {
                StmtKind::Param { value, range, unit } => {
                    self.param(s, value, range.as_ref(), unit, &mut vars);
                }
                StmtKind::Coord { rate, start, range } => {
                    self.coordinate(s, rate, start.as_ref(), range.as_ref(), &mut vars);
                }
                _ => {}
            }
        }
        vars
    }

    /// `param NAME = value [in RANGE]`: its default and symbol.
    fn param(
        &mut self,
        s: &'a Stmt,
        value: &'a Expr,
        range: Option<&'a RangeDecl>,
        unit: &str,
        vars: &mut Variables<'a>,
    ) {
        match self.constant(value, "default", &s.name.text) {
            Some(x) => {
                if let Some(r) = range {
                    vars.ranges.push((vars.params.len(), s, value, r));
                }
                let sym = self.cx.symbol(&s.name.text);
                vars.params.push(ParamDecl {
                    name: s.name.text.clone(),
                    default: x,
                    unit: unit.to_string(),
                    range: None,
                    sym,
                });
            }
            None => self.ensure_reported(s),
        }
    }

    /// `coord NAME rate RATE [start value] [in RANGE]`: its symbols and
    /// start.
    fn coordinate(
        &mut self,
        s: &'a Stmt,
        rate: &Name,
        st: Option<&'a Expr>,
        range: Option<&'a RangeDecl>,
        vars: &mut Variables<'a>,
    ) {
        if let Some(r) = range {
            vars.coord_ranges.push((vars.coords.len(), s, st, r));
        }
        let q = self.cx.symbol(&s.name.text);
        let u = self.cx.symbol(&rate.text);
        vars.coords.push((s.name.text.clone(), q));
        vars.rates.push((rate.text.clone(), u));
        self.coords.push((q, u));
        self.rate_syms.push(u);
        let x0 = match st {
            Some(e) => match self.constant(e, "start value", &s.name.text) {
                Some(x) => x,
                None => {
                    self.ensure_reported(s);
                    0.0
                }
            },
            None => 0.0,
        };
        vars.start.push(x0);
    }

    /// The declared ranges of the parameters and the coordinates, checked
    /// last: their constants then come after every node of the model in
    /// the arena, and so leave its order alone. The coordinates' ranges,
    /// one per coordinate.
    pub(super) fn check_ranges(&mut self, vars: &mut Variables<'a>) -> Vec<Option<ParamRange>> {
        let src = self.src;
        for (k, s, value, r) in std::mem::take(&mut vars.ranges) {
            let written = (&src[value.span.start..value.span.end], value.span);
            let default = vars.params[k].default;
            vars.params[k].range =
                self.checked_range(s, r, default, written, "E0115", ("default", ""));
        }
        let mut coord_ranges = vec![None; vars.coords.len()];
        for (k, s, st, r) in std::mem::take(&mut vars.coord_ranges) {
            let written = match st {
                Some(e) => (&src[e.span.start..e.span.end], e.span),
                None => ("0 (no `start` given)", s.name.span),
            };
            let what = ("start", " (`start VALUE`)");
            coord_ranges[k] = self.checked_range(s, r, vars.start[k], written, "E0117", what);
        }
        coord_ranges
    }

    /// The declared range `r` of statement `s`'s name, holding `value`
    /// (`written` so at a place) or error `code` (`what` it is and how to
    /// write one, as [`Lower::value_outside`] takes them); `None` if the
    /// range itself is wrong (reported).
    fn checked_range(
        &mut self,
        s: &Stmt,
        r: &RangeDecl,
        value: f64,
        (written, at): (&str, Span),
        code: &'static str,
        what: (&str, &str),
    ) -> Option<ParamRange> {
        let name = &s.name.text;
        let Some(range) = self.range(r, name) else {
            self.ensure_reported(s);
            return None;
        };
        if !range.contains(value) {
            let src = self.src;
            let shown = &src[r.span.start..r.span.end];
            self.value_outside(code, what, name, written, at, shown, r.span);
        }
        Some(range)
    }

    /// The valid range of parameter `name`, or `None` (reported) if an end
    /// is not a constant or the range is empty.
    pub(super) fn range(&mut self, r: &RangeDecl, name: &str) -> Option<ParamRange> {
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
}
