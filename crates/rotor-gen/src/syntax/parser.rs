//! The parser: statements, one method per statement keyword, with
//! statement-level error recovery (the expressions are in `expr.rs`).

use crate::diag::{Diag, MAX_ERRORS, Span, suggest};

use super::ast::{Expr, Name, RangeDecl, Stmt, StmtKind};
use super::lexer::{KEYWORDS, Tok, Token, lex};

pub(super) struct Parser<'a> {
    src: &'a str,
    pub(super) toks: &'a [Token],
    pub(super) pos: usize,
    diags: &'a mut Vec<Diag>,
    /// Where the lexer reported errors: a statement holding one gets no
    /// parser error, which would only restate the lexer's.
    lex_errors: Vec<usize>,
    /// Start of the statement being parsed.
    stmt_start: usize,
    /// Nesting of brackets and exponents in the current statement.
    pub(super) nesting: usize,
    /// What the current statement declares, as far as it parsed, so that a
    /// statement with a syntax error still declares its name.
    partial: Option<Partial>,
    /// The last error was at the end of a line: indented lines after it are
    /// the rest of the unfinished expression, not statements.
    failed_at_eol: bool,
    /// The statement parsed but was followed by junk on its line.
    trailing_junk: bool,
}

/// The declared parts of a statement that failed to parse.
struct Partial {
    keyword: Name,
    name: Name,
    rate: Option<Name>,
}

pub(super) type PResult<T> = Result<T, ()>;

/// What a statement says when the word it needs next (`rate`, `at`) is
/// missing: error `code`, "`problem`: expected `WORD`, found …", pointing
/// where `what` is missing, with the declared name as a secondary label
/// (`declared` says what it is) when the error points elsewhere.
struct MissingWord<'n> {
    code: &'static str,
    what: &'static str,
    problem: String,
    help: String,
    declared: (&'n Name, &'static str),
}

impl Parser<'_> {
    pub(super) fn peek(&self) -> &Token {
        &self.toks[self.pos]
    }

    pub(super) fn prev(&self) -> Option<&Token> {
        self.pos.checked_sub(1).map(|i| &self.toks[i])
    }

    pub(super) fn bump(&mut self) -> Token {
        let t = self.toks[self.pos].clone();
        if !matches!(t.tok, Tok::Eof) {
            self.pos += 1;
        }
        t
    }

    fn at_line_end(&self) -> bool {
        matches!(self.peek().tok, Tok::Newline | Tok::Eof)
    }

    pub(super) fn err<T>(&mut self, d: Diag) -> PResult<T> {
        let upto = self.peek().span.end.max(d.primary.0.end);
        let restates_lexer = self
            .lex_errors
            .iter()
            .any(|&s| s >= self.stmt_start && s < upto.max(self.stmt_start + 1));
        if !restates_lexer {
            self.diags.push(d);
        }
        self.failed_at_eol = self.at_line_end();
        Err(())
    }

    /// Where to point when `what` is missing: at the token found, or, at
    /// the end of a line, at the last token of the line ("after this").
    fn missing_at(&self, what: &str) -> (Span, String) {
        match (self.at_line_end(), self.prev()) {
            (true, Some(p)) if !matches!(p.tok, Tok::Newline) => {
                (p.span, format!("expected {what} after this"))
            }
            _ => (self.peek().span, format!("expected {what}")),
        }
    }

    /// The error for `what` missing here, its message made from a
    /// description of the token found.
    fn missing(
        &self,
        code: &'static str,
        what: &str,
        message: impl FnOnce(&str) -> String,
    ) -> Diag {
        let found = self.peek().tok.describe();
        let (span, label) = self.missing_at(what);
        Diag::error(code, message(&found), span, label)
    }

    pub(super) fn expected<T>(&mut self, what: &str, help: &str) -> PResult<T> {
        let d = self
            .missing("E0010", what, |found| {
                format!("expected {what}, found {found}")
            })
            .with_help(help);
        self.err(d)
    }

    pub(super) fn eat_punct(&mut self, c: char) -> bool {
        if self.peek().tok == Tok::Punct(c) {
            self.bump();
            true
        } else {
            false
        }
    }

    pub(super) fn expect_punct(&mut self, c: char, help: &str) -> PResult<Span> {
        if self.peek().tok == Tok::Punct(c) {
            Ok(self.bump().span)
        } else {
            self.expected(&format!("`{c}`"), help)
        }
    }

    /// Whether the next token is the word `w` (consumed if so).
    fn eat_word(&mut self, w: &str) -> bool {
        if matches!(&self.peek().tok, Tok::Ident(s) if s == w) {
            self.bump();
            true
        } else {
            false
        }
    }

    /// The word `w`, which the statement needs next; else the error
    /// `missing` describes.
    fn expect_word(&mut self, w: &str, missing: MissingWord) -> PResult<()> {
        if self.eat_word(w) {
            return Ok(());
        }
        let MissingWord {
            code,
            what,
            problem,
            help,
            declared: (name, declared),
        } = missing;
        let mut d = self
            .missing(code, what, |found| {
                format!("{problem}: expected `{w}`, found {found}")
            })
            .with_help(help);
        if d.primary.0 != name.span {
            d = d.with_secondary(name.span, declared);
        }
        self.err(d)
    }

    pub(super) fn name(&mut self, what: &str, help: &str) -> PResult<Name> {
        match self.peek().tok.clone() {
            Tok::Ident(s) => {
                let sp = self.bump().span;
                Ok(Name { text: s, span: sp })
            }
            _ => self.expected(what, help),
        }
    }

    fn end_of_statement(&mut self) -> PResult<()> {
        if self.at_line_end() {
            self.bump();
            return Ok(());
        }
        let t = self.peek().clone();
        let help = match t.tok {
            Tok::Ident(_) | Tok::Num(_) => {
                "one statement per line: write a unit or a note after `#`, and join operands with an operator"
            }
            _ => "one statement per line; continue a long expression inside `( )`",
        };
        self.err(
            Diag::error(
                "E0011",
                format!("unexpected {} after the statement", t.tok.describe()),
                t.span,
                "expected the end of the line",
            )
            .with_help(help),
        )
    }

    fn recover(&mut self) {
        while !self.at_line_end() {
            self.bump();
        }
        self.bump();
    }

    /// Skip indented lines that do not start with a keyword: after an
    /// expression that stopped at the end of a line they are its rest.
    fn skip_continuation_lines(&mut self) {
        while let Tok::Ident(_) | Tok::Num(_) | Tok::Punct(_) | Tok::Str(_) = self.peek().tok {
            let start = self.peek().span.start;
            let line_start = self.src[..start].rfind('\n').map_or(0, |i| i + 1);
            let indented = start > line_start;
            let keyword =
                matches!(&self.peek().tok, Tok::Ident(s) if KEYWORDS.contains(&s.as_str()));
            if !indented || keyword {
                return;
            }
            self.recover();
        }
    }

    fn statement(&mut self) -> PResult<Stmt> {
        self.stmt_start = self.peek().span.start;
        self.nesting = 0;
        self.partial = None;
        self.failed_at_eol = false;
        self.trailing_junk = false;
        let kw = self.name(
            "a statement keyword",
            &format!(
                "every statement starts with one of: {}",
                KEYWORDS.join(", ")
            ),
        )?;
        if kw.text.is_empty() {
            // The lexer's placeholder for an invalid number: reported.
            return Err(());
        }
        let start = kw.span.start;
        let (kind, name) = if KEYWORDS.contains(&kw.text.as_str()) {
            self.body(&kw, &kw.text.clone())?
        } else {
            self.unknown_statement(&kw)?
        };
        let end = self.toks[self.pos.saturating_sub(1)].span.end;
        let stmt = Stmt {
            name,
            kind,
            span: Span::new(start, end.max(start)),
            keyword: kw,
        };
        if self.end_of_statement().is_err() {
            // The statement itself is complete: keep it, skip the junk.
            self.trailing_junk = true;
        }
        Ok(stmt)
    }

    /// A misspelt keyword: report it, then read the rest as the keyword it
    /// most likely is, so its name is declared and its mistakes are found.
    fn unknown_statement(&mut self, kw: &Name) -> PResult<(StmtKind, Name)> {
        let other = kw.text.as_str();
        let sug = suggest(other, KEYWORDS.iter().copied());
        let list = KEYWORDS.join(", ");
        let help = match sug {
            Some(s) => format!("did you mean `{s}`? Statements start with one of: {list}"),
            None => format!("statements start with one of: {list}"),
        };
        let _ = self.err::<()>(
            Diag::error(
                "E0014",
                format!("unknown statement `{other}`"),
                kw.span,
                "not a statement keyword",
            )
            .with_help(help),
        );
        if let Some(s) = sug {
            let (pos, n) = (self.pos, self.diags.len());
            if let Ok(r) = self.body(kw, s) {
                if self.at_line_end() {
                    return Ok(r);
                }
            }
            // Not that statement after all: forget what the guess found.
            self.pos = pos;
            self.diags.truncate(n);
        }
        self.partial = match self.peek().tok.clone() {
            Tok::Ident(text) => Some(Partial {
                keyword: kw.clone(),
                name: Name {
                    text,
                    span: self.peek().span,
                },
                rate: None,
            }),
            _ => None,
        };
        self.failed_at_eol = false;
        Err(())
    }

    fn declared(&mut self, kw: &Name, name: &Name) {
        self.partial = Some(Partial {
            keyword: kw.clone(),
            name: name.clone(),
            rate: None,
        });
    }

    /// The rest of a statement after its keyword `k`.
    fn body(&mut self, kw: &Name, k: &str) -> PResult<(StmtKind, Name)> {
        match k {
            "model" => self.model(),
            "frame" => self.frame(),
            "units" => self.units(),
            "param" => self.param(kw),
            "spin" => {
                let name = self.name(
                    "the spin-rate name",
                    "write `spin w` (the spin rate in rad/s)",
                )?;
                Ok((StmtKind::Spin, name))
            }
            "coord" => self.coord(kw),
            "force" => self.force(kw),
            "report" => self.report(kw),
            _ => self.assignment(kw, k),
        }
    }

    /// `model "title"`.
    fn model(&mut self) -> PResult<(StmtKind, Name)> {
        match self.peek().tok.clone() {
            Tok::Str(s) => {
                let sp = self.bump().span;
                Ok((
                    StmtKind::Model(s),
                    Name {
                        text: String::new(),
                        span: sp,
                    },
                ))
            }
            _ => self.expected("a quoted title", "write `model \"A title\"`"),
        }
    }

    /// The word of a statement that picks one of a few (`frame lab`,
    /// `units si`): `a {what}`, one of `choices` (`lookup` knows them), or
    /// error E0120. The statement's name is empty, at the word.
    fn setting<T>(
        &mut self,
        what: &str,
        choices: &str,
        help: &str,
        lookup: impl FnOnce(&str) -> Option<T>,
    ) -> PResult<(T, Name)> {
        let w = self.name(&format!("a {what}"), help)?;
        let Some(value) = lookup(&w.text) else {
            let d = Diag::error(
                "E0120",
                format!("unknown {what} `{}`: expected {choices}", w.text),
                w.span,
                format!("not a {what}"),
            )
            .with_help(help);
            return self.err(d);
        };
        Ok((
            value,
            Name {
                text: String::new(),
                span: w.span,
            },
        ))
    }

    /// `frame lab` or `frame rotating`.
    fn frame(&mut self) -> PResult<(StmtKind, Name)> {
        use rotor_model::Frame;
        let help = "write `frame lab` (coordinates and forces in the laboratory) or \
                    `frame rotating` (co-rotating with the spin: the default)";
        let (frame, name) = self.setting("frame", "`lab` or `rotating`", help, |w| match w {
            "lab" => Some(Frame::Lab),
            "rotating" => Some(Frame::Rotating),
            _ => None,
        })?;
        Ok((StmtKind::Frame(frame), name))
    }

    /// `units cgs` or `units si`.
    fn units(&mut self) -> PResult<(StmtKind, Name)> {
        use rotor_model::Units;
        let help = "write `units cgs` (cm, g, s; energies in erg) or `units si` \
                    (m, kg, s; energies in J)";
        let (units, name) = self.setting("unit system", "`cgs` or `si`", help, |w| {
            Units::ALL.into_iter().find(|u| u.as_str() == w)
        })?;
        Ok((StmtKind::Units(units), name))
    }

    /// `param NAME = value [in RANGE]`.
    fn param(&mut self, kw: &Name) -> PResult<(StmtKind, Name)> {
        let help = "write `param NAME = value  # unit`";
        let name = self.name("a parameter name", help)?;
        self.declared(kw, &name);
        self.expect_punct('=', help)?;
        let value = self.expr()?;
        let range = self.optional_range()?;
        Ok((
            StmtKind::Param {
                value,
                range,
                unit: String::new(),
            },
            name,
        ))
    }

    /// `in RANGE`, if the next word is `in`.
    fn optional_range(&mut self) -> PResult<Option<RangeDecl>> {
        Ok(if self.eat_word("in") {
            Some(self.range()?)
        } else {
            None
        })
    }

    /// `coord NAME rate RATE [start value] [in RANGE]`.
    fn coord(&mut self, kw: &Name) -> PResult<(StmtKind, Name)> {
        let help = "write `coord NAME rate RATE_NAME [start VALUE] [in RANGE]`";
        let name = self.name("a coordinate name", help)?;
        self.declared(kw, &name);
        self.expect_word(
            "rate",
            MissingWord {
                code: "E0012",
                what: "`rate NAME`",
                problem: format!("coordinate `{}` has no rate", name.text),
                help: format!(
                    "every coordinate names its rate (its time derivative): `coord {0} rate d{0}`",
                    name.text
                ),
                declared: (&name, "coordinate declared here"),
            },
        )?;
        let rate = self.name("the rate's name", help)?;
        if let Some(p) = &mut self.partial {
            p.rate = Some(rate.clone());
        }
        let start = if self.eat_word("start") {
            Some(self.expr()?)
        } else {
            None
        };
        let range = self.optional_range()?;
        Ok((StmtKind::Coord { rate, start, range }, name))
    }

    /// `force NAME at POINT = FORCE [, at POINT = FORCE …] [active]`.
    fn force(&mut self, kw: &Name) -> PResult<(StmtKind, Name)> {
        let help = "write `force NAME at POINT = FORCE_VECTOR`";
        let name = self.name("a force name", help)?;
        self.declared(kw, &name);
        self.expect_word(
            "at",
            MissingWord {
                code: "E0013",
                what: "`at POINT`",
                problem: format!("force `{}` has no point of application", name.text),
                help: format!(
                    "{help}; the point (a vector in the coordinates) gives the lever arms ∂P/∂q"
                ),
                declared: (&name, "force declared here"),
            },
        )?;
        let at = self.expr()?;
        self.expect_punct('=', help)?;
        let value = self.expr()?;
        let mut parts = vec![(at, value)];
        // Further points of the same force: `, at POINT = FORCE`.
        while self.eat_punct(',') {
            let more = "a force acting at several points lists them: \
                        `force NAME at P1 = F1, at P2 = F2`";
            if !self.eat_word("at") {
                return self.expected("`at POINT` after the comma", more);
            }
            let at = self.expr()?;
            self.expect_punct('=', more)?;
            parts.push((at, self.expr()?));
        }
        let active = self.eat_word("active");
        Ok((StmtKind::Force { parts, active }, name))
    }

    /// `report NAME [= expr]`.
    fn report(&mut self, kw: &Name) -> PResult<(StmtKind, Name)> {
        let name = self.name(
            "a name to report",
            "write `report NAME` (a `let`) or `report NAME = expression`",
        )?;
        self.declared(kw, &name);
        let value = if self.eat_punct('=') {
            Some(self.expr()?)
        } else {
            None
        };
        Ok((StmtKind::Report(value), name))
    }

    /// `k NAME = expr` for the keywords `derived`, `let`, `kinetic`,
    /// `potential` (then `[loss PHI]`) and `dissipation`.
    fn assignment(&mut self, kw: &Name, k: &str) -> PResult<(StmtKind, Name)> {
        let assign_help = format!("write `{k} NAME = expression`");
        let name = self.name("a name", &assign_help)?;
        self.declared(kw, &name);
        self.expect_punct('=', &assign_help)?;
        let e = self.expr()?;
        let kind = match k {
            "derived" => StmtKind::Derived(e),
            "let" => StmtKind::Let(e),
            "kinetic" => StmtKind::Kinetic(e),
            "potential" => {
                // An optional structural loss factor: `loss EXPR`.
                let loss = if self.eat_word("loss") {
                    Some(self.expr()?)
                } else {
                    None
                };
                StmtKind::Potential(e, loss)
            }
            _ => StmtKind::Dissipation(e),
        };
        Ok((kind, name))
    }
}

/// The statement a failed statement stands for: its name (and a rate)
/// declared, every expression a placeholder.
fn placeholder_stmt(p: Partial) -> Option<Stmt> {
    if p.name.text.is_empty() {
        return None;
    }
    let ph = || Expr::placeholder(p.name.span);
    let kind = match p.keyword.text.as_str() {
        "param" => StmtKind::Param {
            value: ph(),
            range: None,
            unit: String::new(),
        },
        "derived" => StmtKind::Derived(ph()),
        "coord" => StmtKind::Coord {
            rate: p.rate.clone().unwrap_or(Name {
                text: String::new(),
                span: p.name.span,
            }),
            start: None,
            range: None,
        },
        "kinetic" => StmtKind::Kinetic(ph()),
        "potential" => StmtKind::Potential(ph(), None),
        "dissipation" => StmtKind::Dissipation(ph()),
        "force" => StmtKind::Force {
            parts: vec![(ph(), ph())],
            active: false,
        },
        "report" => StmtKind::Report(Some(ph())),
        _ => StmtKind::Let(ph()),
    };
    Some(Stmt {
        span: p.keyword.span.to(p.name.span),
        name: p.name,
        kind,
        keyword: p.keyword,
    })
}

/// A file that is not model text at all: error `d`, and the one stand-in
/// statement that keeps the model from compiling.
fn not_model_text(diags: &mut Vec<Diag>, d: Diag) -> Vec<Stmt> {
    let span = d.primary.0;
    diags.push(d);
    let empty = Name {
        text: String::new(),
        span,
    };
    vec![Stmt {
        name: empty.clone(),
        kind: StmtKind::Let(Expr::placeholder(span)),
        span,
        keyword: empty,
    }]
}

/// Parse a whole model file. Returns the statements; every syntax error is
/// appended to `diags`. A statement with a syntax error is returned as a
/// stand-in that declares its name with [`Expr::placeholder`] expressions,
/// so later uses of the name do not pile up "unknown name" errors.
pub fn parse(src: &str, diags: &mut Vec<Diag>) -> Vec<Stmt> {
    if let Some(at) = src.find('\0') {
        // Binary data: one error, not one per byte.
        return not_model_text(
            diags,
            Diag::error(
                "E0007",
                "this is not a model file: it contains binary data (a NUL byte)",
                Span::new(at, at + 1),
                "NUL byte",
            )
            .with_help("model files are UTF-8 text; check that this is the right file"),
        );
    }
    if let Some(at) = src.find('\r').filter(|_| !src.contains('\n')) {
        // Lines ended by CR alone (classic Mac OS): the whole file would
        // read as one line.
        return not_model_text(
            diags,
            Diag::error(
                "E0008",
                "this file's line endings are CR alone (classic Mac OS); model files end lines with LF or CR LF",
                Span::new(at, at + 1),
                "the first line ends here",
            )
            .with_help("convert the line endings to LF (Unix) or CR LF (Windows), e.g. with `tr '\\r' '\\n'`"),
        );
    }
    let n0 = diags.len();
    let (toks, comments) = lex(src, diags);
    let lex_errors = diags[n0..].iter().map(|d| d.primary.0.start).collect();
    let mut p = Parser {
        src,
        toks: &toks,
        pos: 0,
        diags,
        lex_errors,
        stmt_start: 0,
        nesting: 0,
        partial: None,
        failed_at_eol: false,
        trailing_junk: false,
    };
    let mut stmts = Vec::new();
    while p.peek().tok != Tok::Eof && p.diags.len() <= MAX_ERRORS {
        if p.peek().tok == Tok::Newline {
            p.bump();
            continue;
        }
        match p.statement() {
            Ok(mut s) => {
                if let StmtKind::Param { unit, .. } = &mut s.kind {
                    let ls = src[..s.span.start].rfind('\n').map_or(0, |i| i + 1);
                    // Comments are in file order.
                    if let Ok(k) = comments.binary_search_by_key(&ls, |c| c.line_start) {
                        *unit = comments[k].text.clone();
                    }
                }
                stmts.push(s);
                if p.trailing_junk {
                    p.recover();
                }
            }
            Err(()) => {
                let eol = p.failed_at_eol;
                if let Some(s) = p.partial.take().and_then(placeholder_stmt) {
                    stmts.push(s);
                }
                p.recover();
                if eol {
                    p.skip_continuation_lines();
                }
            }
        }
    }
    stmts
}
