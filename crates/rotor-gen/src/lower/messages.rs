//! The lowering's messages: each built out of line (`#[cold]`), so that the
//! recursive lowering keeps its frames small; the unknown names, reported
//! once each at the end.

use crate::diag::{Diag, Span, suggest};
use crate::syntax::{Expr, KEYWORDS, Stmt, StmtKind};

use super::{
    BUILTIN_CONSTS, FUNCTIONS, Lower, MAX_LOWER_DEPTH, MAX_SYMBOLIC_DEPTH, SYNTAX_WORDS, Val,
};

/// What a statement's value is called in messages: "the potential term `U`".
pub(super) fn describe_stmt(s: &Stmt) -> String {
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

impl Lower<'_> {
    /// A statement failed to lower: make sure the failure was reported, so
    /// that no term is ever dropped silently.
    pub(super) fn ensure_reported(&mut self, s: &Stmt) {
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

    #[cold]
    #[inline(never)]
    pub(super) fn lowering_too_deep(&mut self, span: Span) -> Option<Val> {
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
    pub(super) fn note_unknown(&mut self, name: &str, span: Span) {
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
    pub(super) fn not_constant(&mut self, name: &str, span: Span) -> Option<Val> {
        let (what, whose) = self.const_of.clone().unwrap_or_default();
        let msg = format!("the {what} of `{whose}` must be a constant, but `{name}` is a name");
        self.err(
            Diag::error("E0102", msg, span, "not a constant")
                .with_help("write a number (expressions of numbers and `pi` are fine); use `derived` for values computed from parameters"),
        )
    }

    #[cold]
    #[inline(never)]
    pub(super) fn force_used(&mut self, name: &str, span: Span, idx: usize) -> Option<Val> {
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
    pub(super) fn cycle(&mut self, idx: usize, used_at: Option<Span>) -> Option<Val> {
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
    pub(super) fn symbolically_too_deep(&mut self, idx: usize, v: Val) -> Option<Val> {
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

    #[cold]
    #[inline(never)]
    pub(super) fn wrong_length(&mut self, items: &[Expr], span: Span) -> Option<Val> {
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

    /// A parameter's default (`what` = "default", E0115) or a coordinate's
    /// start ("start", E0117) outside its valid range: `value` as shown,
    /// `at` where it is written (or the name, for an implicit start), `how`
    /// how to write one.
    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn value_outside(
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
    pub(super) fn report_unknown(&mut self) {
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
pub(super) fn potential_with_rate(name: &str, rate: &str, span: Span) -> Diag {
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
pub(super) fn report_with_rate(name: &str, rate: &str, span: Span) -> Diag {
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
pub(super) fn dissipation_without_rates(name: &str, span: Span) -> Diag {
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
pub(super) fn spin_unused(
    spin: Option<&(String, Span)>,
    model_span: Span,
    frame: rotor_model::Frame,
) -> Diag {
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
pub(super) fn kinetic_without_rates(name: &str, span: Span) -> Diag {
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

/// Why a name cannot be declared, if it is reserved.
pub(super) fn reserved_because(name: &str) -> Option<String> {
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

/// A model without coordinates (`empty`: the file declares nothing).
#[cold]
pub(super) fn no_coordinates(empty: bool, model_span: Span) -> Diag {
    Diag::error(
        "E0108",
        "the model has no coordinates",
        model_span,
        if empty {
            "this file declares nothing"
        } else {
            "this model declares no `coord`"
        },
    )
    .with_help("declare each generalized coordinate with `coord NAME rate RATE_NAME`")
}

/// A model with coordinates but no `kinetic` term.
#[cold]
pub(super) fn no_kinetic_energy(model_span: Span) -> Diag {
    Diag::error(
        "E0112",
        "the model has no kinetic energy",
        model_span,
        "this model has no `kinetic` term",
    )
    .with_help("add at least one `kinetic NAME = ...` term; without it the mass matrix is zero")
}
