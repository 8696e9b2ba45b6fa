//! Lexer, abstract syntax tree and recursive-descent parser for model files.
//!
//! The language is line-oriented: one statement per line, newlines inside
//! `(...)` and `[...]` continue the statement, `#` starts a comment (on a
//! `param` line the comment is the parameter's unit). A hand-written parser
//! was chosen over a combinator library because it gives precise spans and
//! statement-level error recovery (every error of a file in one run) with no
//! dependencies, and the grammar is small.

use crate::diag::{Diag, MAX_ERRORS, Span};

/// A token kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Tok {
    /// Identifier or keyword.
    Ident(String),
    /// Number literal.
    Num(f64),
    /// String literal (without quotes).
    Str(String),
    /// Punctuation: one of `( ) [ ] , = + - * / ^ .`
    Punct(char),
    /// End of a statement.
    Newline,
    /// End of input.
    Eof,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Num(x) => format!("number `{x}`"),
            Tok::Str(_) => "a string".into(),
            Tok::Punct(c) => format!("`{c}`"),
            Tok::Newline => "end of line".into(),
            Tok::Eof => "end of file".into(),
        }
    }
}

/// A token with its span.
#[derive(Debug, Clone)]
pub struct Token {
    /// Kind.
    pub tok: Tok,
    /// Byte range in the source.
    pub span: Span,
}

/// A trailing comment: its line's start offset and its text.
#[derive(Debug, Clone)]
struct Comment {
    line_start: usize,
    text: String,
}

/// At most this many "unexpected character" errors are listed one by one.
const MAX_UNEXPECTED: usize = 20;

/// Whether `c` can start a token (or is a blank, or starts a comment).
fn starts_token(c: char) -> bool {
    c.is_alphanumeric()
        || matches!(
            c,
            '_' | ' '
                | '\t'
                | '\r'
                | '#'
                | '"'
                | '('
                | ')'
                | '['
                | ']'
                | ','
                | '='
                | '+'
                | '-'
                | '*'
                | '/'
                | '^'
                | '.'
        )
}

/// Bytes that were not valid UTF-8 (decoded as U+FFFD).
fn not_utf8(span: Span, count: usize) -> Diag {
    Diag::error(
        "E0001",
        if count == 1 {
            "a character that is not valid UTF-8".to_string()
        } else {
            format!("{count} characters that are not valid UTF-8 (or not part of the language)")
        },
        span,
        "not UTF-8",
    )
    .with_help(
        "model files are UTF-8 text: re-save the file as UTF-8 (`\u{fffd}` marks the bad bytes)",
    )
}

/// Bidirectional-text controls: shown escaped, never raw, in messages.
pub(crate) fn is_bidi_control(c: char) -> bool {
    matches!(c, '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// A character as a message shows it: escaped if it is invisible or a control.
fn shown_char(c: char) -> String {
    if c.is_control() || c == '\u{fffd}' || is_bidi_control(c) || c.is_whitespace() {
        format!("U+{:04X}", c as u32)
    } else {
        format!("`{c}`")
    }
}

/// How deep brackets and exponents may nest (the parser recurses on them).
const MAX_NESTING: usize = 64;

/// How deep an expression tree may be. Lowering and the symbolic algebra
/// recurse on the tree, so this bounds their stack use; sums of more terms
/// than [`BALANCE_TERMS`] are kept shallow by balancing.
const MAX_EXPR_DEPTH: usize = 200;

/// Sums with more terms than this are parsed as a balanced tree (same value,
/// depth `log2(n)` instead of `n`), so a long machine-written sum works.
const BALANCE_TERMS: usize = 64;

/// The token the lexer puts where it reported an error (an invalid number):
/// an empty identifier, which the parser turns into a placeholder expression
/// (see [`Expr::is_placeholder`]) so that nothing else complains about it.
fn poison(span: Span) -> Token {
    Token {
        tok: Tok::Ident(String::new()),
        span,
    }
}

fn closer(open: char) -> char {
    if open == '(' { ')' } else { ']' }
}

fn opener(close: char) -> char {
    if close == ')' { '(' } else { '[' }
}

/// Whether a line starts with a statement keyword followed by a blank or a
/// quote (keywords are reserved, so such a line is never part of an expression).
fn starts_statement(line: &str) -> bool {
    let line = line.trim_start_matches([' ', '\t', '\r']);
    KEYWORDS.iter().any(|k| {
        line.strip_prefix(k)
            .is_some_and(|rest| rest.starts_with([' ', '\t', '"']))
    })
}

/// Split the source into tokens. Errors are collected; the token stream is
/// still usable (bad characters are skipped).
fn lex(src: &str, diags: &mut Vec<Diag>) -> (Vec<Token>, Vec<Comment>) {
    let bytes = src.as_bytes();
    let mut toks = Vec::new();
    let mut comments = Vec::new();
    let mut unexpected = 0usize;
    let mut first_unshown = Span::default();
    // Open brackets: the character, where, and whether it opens the valid
    // range (`in (0, inf]`), which either closer closes.
    let mut depth: Vec<(char, Span, bool)> = Vec::new();
    let mut line_start = 0;
    let mut i = 0;
    while i < bytes.len() {
        if diags.len() > MAX_ERRORS {
            // Enough for one reading: the compilation aborts.
            break;
        }
        let c = src[i..].chars().next().unwrap_or('\0');
        let len = c.len_utf8();
        match c {
            // A byte-order mark at the start of the file is not text.
            '\u{feff}' if i == 0 => i += len,
            '\n' => {
                // Inside brackets a newline continues the statement, unless
                // the next line starts a new statement: a keyword can never
                // appear inside an expression, so the brackets were left open.
                if !depth.is_empty() && starts_statement(&src[i + 1..]) {
                    for (c, sp, _) in depth.drain(..).rev().take(MAX_ERRORS + 1) {
                        diags.push(
                            Diag::error(
                                "E0003",
                                format!("unclosed `{c}`"),
                                sp,
                                "opened here and never closed",
                            )
                            .with_secondary(
                                Span::new(i, i),
                                "the statement ends here: the next line starts a new one",
                            )
                            .with_help(format!(
                                "add `{}` before the end of the statement",
                                closer(c)
                            )),
                        );
                    }
                }
                if depth.is_empty()
                    && !matches!(
                        toks.last(),
                        Some(Token {
                            tok: Tok::Newline,
                            ..
                        }) | None
                    )
                {
                    toks.push(Token {
                        tok: Tok::Newline,
                        span: Span::new(i, i + 1),
                    });
                }
                i += 1;
                line_start = i;
            }
            ' ' | '\t' | '\r' => i += 1,
            '#' => {
                let end = src[i..].find('\n').map_or(src.len(), |e| i + e);
                comments.push(Comment {
                    line_start,
                    text: src[i + 1..end].trim().to_string(),
                });
                i = end;
            }
            '(' | '[' => {
                let range =
                    matches!(toks.last(), Some(Token { tok: Tok::Ident(w), .. }) if w == "in");
                depth.push((c, Span::new(i, i + 1), range));
                toks.push(Token {
                    tok: Tok::Punct(c),
                    span: Span::new(i, i + 1),
                });
                i += 1;
            }
            ')' | ']' => {
                let open = if c == ')' { '(' } else { '[' };
                match depth.last() {
                    Some((o, _, range)) if *o == open || *range => {
                        depth.pop();
                    }
                    Some((o, sp, _)) => {
                        diags.push(
                            Diag::error(
                                "E0003",
                                format!("mismatched `{c}`"),
                                Span::new(i, i + 1),
                                "does not close",
                            )
                            .with_secondary(*sp, format!("this `{o}` is still open"))
                            .with_help(format!(
                                "close `{o}` with `{}`, or open `{c}` with `{}`",
                                closer(*o),
                                opener(c)
                            )),
                        );
                        depth.pop();
                    }
                    None => diags.push(
                        Diag::error(
                            "E0003",
                            format!("unmatched `{c}`"),
                            Span::new(i, i + 1),
                            "nothing to close",
                        )
                        .with_help(format!("remove it, or add the opening `{}`", opener(c))),
                    ),
                }
                toks.push(Token {
                    tok: Tok::Punct(c),
                    span: Span::new(i, i + 1),
                });
                i += 1;
            }
            ',' | '=' | '+' | '-' | '*' | '/' | '^' => {
                toks.push(Token {
                    tok: Tok::Punct(c),
                    span: Span::new(i, i + 1),
                });
                i += 1;
            }
            '.' if !bytes.get(i + 1).is_some_and(u8::is_ascii_digit) => {
                toks.push(Token {
                    tok: Tok::Punct('.'),
                    span: Span::new(i, i + 1),
                });
                i += 1;
            }
            '"' => {
                let rest = &src[i + 1..];
                match rest.find(['"', '\n']) {
                    Some(e) if rest.as_bytes()[e] == b'"' => {
                        toks.push(Token {
                            tok: Tok::Str(rest[..e].to_string()),
                            span: Span::new(i, i + e + 2),
                        });
                        i += e + 2;
                    }
                    _ => {
                        let end = rest.find('\n').map_or(src.len(), |e| i + 1 + e);
                        diags.push(
                            Diag::error(
                                "E0002",
                                "unterminated string",
                                Span::new(i, end),
                                "string starts here",
                            )
                            .with_help("close the string with `\"` on the same line"),
                        );
                        i = end;
                    }
                }
            }
            c if c.is_ascii_digit() || c == '.' => {
                let start = i;
                let mut j = i;
                while j < bytes.len() && (bytes[j].is_ascii_digit() || bytes[j] == b'.') {
                    j += 1;
                }
                if j < bytes.len() && (bytes[j] == b'e' || bytes[j] == b'E') {
                    let mut k = j + 1;
                    if k < bytes.len() && (bytes[k] == b'+' || bytes[k] == b'-') {
                        k += 1;
                    }
                    if k < bytes.len() && bytes[k].is_ascii_digit() {
                        while k < bytes.len() && bytes[k].is_ascii_digit() {
                            k += 1;
                        }
                        j = k;
                    }
                }
                // A number glued to letters (`2x`) is a typo worth naming.
                let mut end = j;
                while end < bytes.len()
                    && (bytes[end].is_ascii_alphanumeric() || bytes[end] == b'_')
                {
                    end += 1;
                }
                let text = &src[start..j];
                let value = text.parse::<f64>();
                if end > j {
                    diags.push(
                        Diag::error(
                            "E0004",
                            format!("invalid number `{}`", &src[start..end]),
                            Span::new(start, end),
                            "not a number",
                        )
                        .with_help(format!(
                            "write a product with `*`: `{}*{}`",
                            text,
                            &src[j..end]
                        )),
                    );
                    toks.push(poison(Span::new(start, end)));
                } else {
                    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
                    let nonzero = mantissa.bytes().any(|b| (b'1'..=b'9').contains(&b));
                    match value {
                        Ok(x) if x == 0.0 && nonzero => {
                            diags.push(
                                Diag::error(
                                    "E0004",
                                    format!("number `{text}` is too small"),
                                    Span::new(start, j),
                                    "out of range",
                                )
                                .with_help(
                                    "numbers are 64-bit floats: the smallest above 0 is about 4.9e-324; write 0 for zero",
                                ),
                            );
                            toks.push(poison(Span::new(start, j)));
                        }
                        Ok(x) if x.is_finite() => toks.push(Token {
                            tok: Tok::Num(x),
                            span: Span::new(start, j),
                        }),
                        Ok(_) => {
                            diags.push(
                                Diag::error(
                                    "E0004",
                                    format!("number `{text}` is too large"),
                                    Span::new(start, j),
                                    "out of range",
                                )
                                .with_help(
                                    "numbers are 64-bit floats: the largest is about 1.8e308",
                                ),
                            );
                            toks.push(poison(Span::new(start, j)));
                        }
                        Err(_) => {
                            diags.push(
                                Diag::error(
                                    "E0004",
                                    format!("invalid number `{text}`"),
                                    Span::new(start, j),
                                    "not a number",
                                )
                                .with_help(
                                    "numbers look like `3`, `0.5`, `1e-3`, with at most one `.`",
                                ),
                            );
                            toks.push(poison(Span::new(start, j)));
                        }
                    }
                }
                i = end;
            }
            c if c.is_alphabetic() || c == '_' => {
                let start = i;
                let mut j = i;
                while let Some(ch) = src[j..].chars().next() {
                    if ch.is_alphanumeric() || ch == '_' || ch == '\'' {
                        j += ch.len_utf8();
                    } else if ch == '\u{fffd}' {
                        // Invalid UTF-8 inside a name (say a Latin-1 `ä`):
                        // report it, but keep the name whole so that its
                        // other uses, equally spelt, still match.
                        unexpected += 1;
                        if unexpected <= MAX_UNEXPECTED {
                            diags.push(not_utf8(Span::new(j, j + ch.len_utf8()), 1));
                        } else if unexpected == MAX_UNEXPECTED + 1 {
                            first_unshown = Span::new(j, j + ch.len_utf8());
                        }
                        j += ch.len_utf8();
                    } else {
                        break;
                    }
                }
                toks.push(Token {
                    tok: Tok::Ident(src[start..j].to_string()),
                    span: Span::new(start, j),
                });
                i = j;
            }
            _ => {
                // A run of characters outside the language is one mistake;
                // after a control character (say the escape of a terminal
                // colour code) the whole word is.
                let mut end = i + len;
                let mut count = 1;
                while let Some(n) = src[end..].chars().next() {
                    let word = c.is_control() && !n.is_whitespace();
                    if n == '\n' || (starts_token(n) && !word) {
                        break;
                    }
                    end += n.len_utf8();
                    count += 1;
                }
                let d = if c == '\u{fffd}' {
                    not_utf8(Span::new(i, end), count)
                } else {
                    let shown = shown_char(c);
                    let message = if count == 1 {
                        format!("unexpected character {shown}")
                    } else {
                        format!("{count} unexpected characters, starting with {shown}")
                    };
                    Diag::error("E0001", message, Span::new(i, end), "not part of the language")
                        .with_help("model files use letters, digits, `_`, `( ) [ ] , = + - * / ^ .`, `\"` and `#` comments")
                };
                unexpected += 1;
                if unexpected <= MAX_UNEXPECTED {
                    diags.push(d);
                } else if unexpected == MAX_UNEXPECTED + 1 {
                    first_unshown = Span::new(i, end);
                }
                i = end;
            }
        }
    }
    if unexpected > MAX_UNEXPECTED {
        diags.push(
            Diag::error(
                "E0001",
                format!(
                    "{} more runs of unexpected characters, from here on, are not shown",
                    unexpected - MAX_UNEXPECTED
                ),
                first_unshown,
                "the first not shown",
            )
            .with_help("is this a model file? Model files are small UTF-8 text files"),
        );
    }
    for (c, sp, _) in depth.into_iter().take(MAX_ERRORS + 1) {
        diags.push(
            Diag::error(
                "E0003",
                format!("unclosed `{c}`"),
                sp,
                "opened here and never closed",
            )
            .with_help(format!(
                "add `{}` before the end of the statement",
                closer(c)
            )),
        );
    }
    if !matches!(
        toks.last(),
        Some(Token {
            tok: Tok::Newline,
            ..
        }) | None
    ) {
        toks.push(Token {
            tok: Tok::Newline,
            span: Span::new(src.len(), src.len()),
        });
    }
    toks.push(Token {
        tok: Tok::Eof,
        span: Span::new(src.len(), src.len()),
    });
    (toks, comments)
}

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

/// The statement keywords.
pub const KEYWORDS: &[&str] = &[
    "model",
    "frame",
    "units",
    "param",
    "derived",
    "spin",
    "coord",
    "let",
    "kinetic",
    "potential",
    "force",
    "dissipation",
    "report",
];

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

struct Parser<'a> {
    src: &'a str,
    toks: &'a [Token],
    pos: usize,
    diags: &'a mut Vec<Diag>,
    /// Where the lexer reported errors: a statement holding one gets no
    /// parser error, which would only restate the lexer's.
    lex_errors: Vec<usize>,
    /// Start of the statement being parsed.
    stmt_start: usize,
    /// Nesting of brackets and exponents in the current statement.
    nesting: usize,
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

type PResult<T> = Result<T, ()>;

/// A parsed expression with the depth of its tree.
struct Sub {
    e: Expr,
    d: usize,
}

fn is_operator(t: &Tok) -> Option<char> {
    match t {
        Tok::Punct(c @ ('+' | '-' | '*' | '/' | '^')) => Some(*c),
        _ => None,
    }
}

impl Parser<'_> {
    fn peek(&self) -> &Token {
        &self.toks[self.pos]
    }

    fn prev(&self) -> Option<&Token> {
        self.pos.checked_sub(1).map(|i| &self.toks[i])
    }

    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos].clone();
        if !matches!(t.tok, Tok::Eof) {
            self.pos += 1;
        }
        t
    }

    fn at_line_end(&self) -> bool {
        matches!(self.peek().tok, Tok::Newline | Tok::Eof)
    }

    fn err<T>(&mut self, d: Diag) -> PResult<T> {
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

    fn expected<T>(&mut self, what: &str, help: &str) -> PResult<T> {
        let found = self.peek().tok.describe();
        let (span, label) = self.missing_at(what);
        self.err(
            Diag::error(
                "E0010",
                format!("expected {what}, found {found}"),
                span,
                label,
            )
            .with_help(help),
        )
    }

    fn eat_punct(&mut self, c: char) -> bool {
        if self.peek().tok == Tok::Punct(c) {
            self.bump();
            true
        } else {
            false
        }
    }

    fn expect_punct(&mut self, c: char, help: &str) -> PResult<Span> {
        if self.peek().tok == Tok::Punct(c) {
            Ok(self.bump().span)
        } else {
            self.expected(&format!("`{c}`"), help)
        }
    }

    fn name(&mut self, what: &str, help: &str) -> PResult<Name> {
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

    fn body(&mut self, kw: &Name, k: &str) -> PResult<(StmtKind, Name)> {
        let assign_help = |k: &str| format!("write `{k} NAME = expression`");
        Ok(match k {
            "model" => match self.peek().tok.clone() {
                Tok::Str(s) => {
                    let sp = self.bump().span;
                    (
                        StmtKind::Model(s),
                        Name {
                            text: String::new(),
                            span: sp,
                        },
                    )
                }
                _ => return self.expected("a quoted title", "write `model \"A title\"`"),
            },
            "frame" => {
                use rotor_model::Frame;
                let help = "write `frame lab` (coordinates and forces in the laboratory) or \
                            `frame rotating` (co-rotating with the spin: the default)";
                let w = self.name("a frame", help)?;
                let frame = match w.text.as_str() {
                    "lab" => Frame::Lab,
                    "rotating" => Frame::Rotating,
                    other => {
                        let d = Diag::error(
                            "E0120",
                            format!("unknown frame `{other}`: expected `lab` or `rotating`"),
                            w.span,
                            "not a frame",
                        )
                        .with_help(help);
                        return self.err(d);
                    }
                };
                (
                    StmtKind::Frame(frame),
                    Name {
                        text: String::new(),
                        span: w.span,
                    },
                )
            }
            "units" => {
                use rotor_model::Units;
                let help = "write `units cgs` (cm, g, s; energies in erg) or `units si` \
                            (m, kg, s; energies in J)";
                let w = self.name("a unit system", help)?;
                let Some(units) = Units::ALL.into_iter().find(|u| u.as_str() == w.text) else {
                    let d = Diag::error(
                        "E0120",
                        format!("unknown unit system `{}`: expected `cgs` or `si`", w.text),
                        w.span,
                        "not a unit system",
                    )
                    .with_help(help);
                    return self.err(d);
                };
                (
                    StmtKind::Units(units),
                    Name {
                        text: String::new(),
                        span: w.span,
                    },
                )
            }
            "param" => {
                let help = "write `param NAME = value  # unit`";
                let name = self.name("a parameter name", help)?;
                self.declared(kw, &name);
                self.expect_punct('=', help)?;
                let value = self.expr()?;
                let range = match &self.peek().tok {
                    Tok::Ident(s) if s == "in" => {
                        self.bump();
                        Some(self.range()?)
                    }
                    _ => None,
                };
                (
                    StmtKind::Param {
                        value,
                        range,
                        unit: String::new(),
                    },
                    name,
                )
            }
            "spin" => {
                let name = self.name(
                    "the spin-rate name",
                    "write `spin w` (the spin rate in rad/s)",
                )?;
                (StmtKind::Spin, name)
            }
            "coord" => {
                let help = "write `coord NAME rate RATE_NAME [start VALUE] [in RANGE]`";
                let name = self.name("a coordinate name", help)?;
                self.declared(kw, &name);
                match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "rate" => {
                        self.bump();
                    }
                    _ => {
                        let found = self.peek().tok.describe();
                        let (span, label) = self.missing_at("`rate NAME`");
                        let mut d = Diag::error(
                            "E0012",
                            format!(
                                "coordinate `{}` has no rate: expected `rate`, found {found}",
                                name.text
                            ),
                            span,
                            label,
                        )
                        .with_help(format!(
                            "every coordinate names its rate (its time derivative): `coord {0} rate d{0}`",
                            name.text
                        ));
                        if span != name.span {
                            d = d.with_secondary(name.span, "coordinate declared here");
                        }
                        return self.err(d);
                    }
                }
                let rate = self.name("the rate's name", help)?;
                if let Some(p) = &mut self.partial {
                    p.rate = Some(rate.clone());
                }
                let start = match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "start" => {
                        self.bump();
                        Some(self.expr()?)
                    }
                    _ => None,
                };
                let range = match &self.peek().tok {
                    Tok::Ident(s) if s == "in" => {
                        self.bump();
                        Some(self.range()?)
                    }
                    _ => None,
                };
                (StmtKind::Coord { rate, start, range }, name)
            }
            "force" => {
                let help = "write `force NAME at POINT = FORCE_VECTOR`";
                let name = self.name("a force name", help)?;
                self.declared(kw, &name);
                match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "at" => {
                        self.bump();
                    }
                    _ => {
                        let found = self.peek().tok.describe();
                        let (span, label) = self.missing_at("`at POINT`");
                        let mut d = Diag::error(
                            "E0013",
                            format!(
                                "force `{}` has no point of application: expected `at`, found {found}",
                                name.text
                            ),
                            span,
                            label,
                        )
                        .with_help(format!(
                            "{help}; the point (a vector in the coordinates) gives the lever arms ∂P/∂q"
                        ));
                        if span != name.span {
                            d = d.with_secondary(name.span, "force declared here");
                        }
                        return self.err(d);
                    }
                }
                let at = self.expr()?;
                self.expect_punct('=', help)?;
                let value = self.expr()?;
                let mut parts = vec![(at, value)];
                // Further points of the same force: `, at POINT = FORCE`.
                while self.eat_punct(',') {
                    let more = "a force acting at several points lists them: \
                                `force NAME at P1 = F1, at P2 = F2`";
                    match self.peek().tok.clone() {
                        Tok::Ident(s) if s == "at" => {
                            self.bump();
                        }
                        _ => return self.expected("`at POINT` after the comma", more),
                    }
                    let at = self.expr()?;
                    self.expect_punct('=', more)?;
                    parts.push((at, self.expr()?));
                }
                let active = matches!(&self.peek().tok, Tok::Ident(s) if s == "active");
                if active {
                    self.bump();
                }
                (StmtKind::Force { parts, active }, name)
            }
            "report" => {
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
                (StmtKind::Report(value), name)
            }
            _ => {
                let name = self.name("a name", &assign_help(k))?;
                self.declared(kw, &name);
                self.expect_punct('=', &assign_help(k))?;
                let e = self.expr()?;
                let kind = match k {
                    "derived" => StmtKind::Derived(e),
                    "let" => StmtKind::Let(e),
                    "kinetic" => StmtKind::Kinetic(e),
                    "potential" => {
                        // An optional structural loss factor: `loss EXPR`.
                        let loss = match &self.peek().tok {
                            Tok::Ident(w) if w == "loss" => {
                                self.bump();
                                Some(self.expr()?)
                            }
                            _ => None,
                        };
                        StmtKind::Potential(e, loss)
                    }
                    _ => StmtKind::Dissipation(e),
                };
                (kind, name)
            }
        })
    }

    fn expr(&mut self) -> PResult<Expr> {
        Ok(self.sum()?.e)
    }

    // range := ('(' | '[') bound ',' bound (')' | ']')
    fn range(&mut self) -> PResult<RangeDecl> {
        let help = "write the valid range as an interval after `in`: `(0, inf]`, `[0, 1)`, `[-inf, inf]` (`(` `)` exclude the end, `[` `]` include it)";
        let open = self.peek().clone();
        let lo_closed = match open.tok {
            Tok::Punct('(') => false,
            Tok::Punct('[') => true,
            _ => return self.expected("`(` or `[` opening the valid range", help),
        };
        self.bump();
        let lo = self.bound()?;
        self.expect_punct(',', help)?;
        let hi = self.bound()?;
        let close = self.peek().clone();
        let hi_closed = match close.tok {
            Tok::Punct(')') => false,
            Tok::Punct(']') => true,
            _ => return self.expected("`)` or `]` closing the valid range", help),
        };
        self.bump();
        Ok(RangeDecl {
            lo,
            lo_closed,
            hi,
            hi_closed,
            span: open.span.to(close.span),
        })
    }

    /// An end of a range: `inf`, `-inf`, `+inf` or a constant expression.
    fn bound(&mut self) -> PResult<Expr> {
        let at = |k: usize| self.toks.get(self.pos + k).map(|t| &t.tok);
        let is_inf = |t: Option<&Tok>| matches!(t, Some(Tok::Ident(s)) if s == "inf");
        let ends = |t: Option<&Tok>| matches!(t, Some(Tok::Punct(',' | ')' | ']')));
        let sign = match at(0) {
            Some(Tok::Punct('-')) => Some(-1.0),
            Some(Tok::Punct('+')) => Some(1.0),
            _ => None,
        };
        let k = usize::from(sign.is_some());
        if is_inf(at(k)) && ends(at(k + 1)) {
            let start = self.peek().span;
            if sign.is_some() {
                self.bump();
            }
            let end = self.bump().span;
            return Ok(Expr {
                kind: ExprKind::Num(sign.unwrap_or(1.0) * f64::INFINITY),
                span: start.to(end),
            });
        }
        self.expr()
    }

    /// A node over `children`, failing if the tree gets too deep.
    fn node(&mut self, kind: ExprKind, span: Span, child_depth: usize) -> PResult<Sub> {
        let d = child_depth + 1;
        if d > MAX_EXPR_DEPTH {
            return self.err(
                Diag::error(
                    "E0005",
                    format!("expression nested more than {MAX_EXPR_DEPTH} operations deep"),
                    span,
                    "too deep",
                )
                .with_help("split it into smaller `let` definitions"),
            );
        }
        Ok(Sub {
            e: Expr { kind, span },
            d,
        })
    }

    fn binary(&mut self, op: BinOp, l: Sub, r: Sub) -> PResult<Sub> {
        let span = l.e.span.to(r.e.span);
        let d = l.d.max(r.d);
        self.node(ExprKind::Binary(op, Box::new(l.e), Box::new(r.e)), span, d)
    }

    // sum := term (('+'|'-') term)*
    fn sum(&mut self) -> PResult<Sub> {
        if self.nesting > MAX_NESTING {
            let t = self.prev().unwrap_or(self.peek()).clone();
            return self.err(
                Diag::error(
                    "E0005",
                    format!("brackets nested more than {MAX_NESTING} deep"),
                    t.span,
                    "too deep",
                )
                .with_help("split the expression into smaller `let` definitions"),
            );
        }
        self.nesting += 1;
        let r = self.sum_inner();
        self.nesting -= 1;
        r
    }

    fn sum_inner(&mut self) -> PResult<Sub> {
        let first = self.term()?;
        let mut rest = Vec::new();
        loop {
            let op = match self.peek().tok {
                Tok::Punct('+') => BinOp::Add,
                Tok::Punct('-') => BinOp::Sub,
                _ => break,
            };
            let op_span = self.bump().span;
            rest.push((op, op_span, self.term()?));
        }
        if rest.len() < BALANCE_TERMS {
            let mut lhs = first;
            for (op, _, rhs) in rest {
                lhs = self.binary(op, lhs, rhs)?;
            }
            return Ok(lhs);
        }
        // A long sum: a + b - c + ... as a balanced tree of a, b, -c, ...
        let mut items = vec![first];
        for (op, op_span, t) in rest {
            items.push(match op {
                BinOp::Sub => {
                    let span = op_span.to(t.e.span);
                    self.node(ExprKind::Neg(Box::new(t.e)), span, t.d)?
                }
                _ => t,
            });
        }
        while items.len() > 1 {
            let mut next = Vec::with_capacity(items.len().div_ceil(2));
            let mut it = items.into_iter();
            while let Some(a) = it.next() {
                next.push(match it.next() {
                    Some(b) => self.binary(BinOp::Add, a, b)?,
                    None => a,
                });
            }
            items = next;
        }
        Ok(items.pop().expect("a sum has a first term"))
    }

    // term := unary (('*'|'/') unary)*
    fn term(&mut self) -> PResult<Sub> {
        let mut lhs = self.unary()?;
        loop {
            let op = match self.peek().tok {
                Tok::Punct('*') => BinOp::Mul,
                Tok::Punct('/') => BinOp::Div,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.unary()?;
            lhs = self.binary(op, lhs, rhs)?;
        }
    }

    // unary := ('-'|'+')* power; an even number of minus signs cancels
    fn unary(&mut self) -> PResult<Sub> {
        let mut first: Option<Span> = None;
        let mut minus = 0usize;
        loop {
            match self.peek().tok {
                Tok::Punct('-') => {
                    let sp = self.bump().span;
                    first.get_or_insert(sp);
                    minus += 1;
                }
                Tok::Punct('+') => {
                    self.bump();
                }
                _ => break,
            }
        }
        let e = self.power()?;
        match first {
            None => Ok(e),
            Some(sp) => {
                let span = sp.to(e.e.span);
                if minus % 2 == 1 {
                    self.node(ExprKind::Neg(Box::new(e.e)), span, e.d)
                } else {
                    Ok(Sub {
                        e: Expr {
                            kind: e.e.kind,
                            span,
                        },
                        d: e.d,
                    })
                }
            }
        }
    }

    // power := postfix ('^' unary)?   (right-associative, binds tighter than unary minus on the left)
    fn power(&mut self) -> PResult<Sub> {
        let base = self.postfix()?;
        if self.eat_punct('^') {
            if self.nesting > MAX_NESTING {
                let t = self.prev().unwrap_or(self.peek()).clone();
                return self.err(
                    Diag::error(
                        "E0005",
                        format!("exponents nested more than {MAX_NESTING} deep"),
                        t.span,
                        "too deep",
                    )
                    .with_help("split the expression into smaller `let` definitions"),
                );
            }
            self.nesting += 1;
            let exp = self.unary();
            self.nesting -= 1;
            return self.binary(BinOp::Pow, base, exp?);
        }
        Ok(base)
    }

    // postfix := atom ('.' NAME)*
    fn postfix(&mut self) -> PResult<Sub> {
        let mut e = self.atom()?;
        while self.eat_punct('.') {
            let f = self.name("a component name", "components are `.x`, `.y`, `.z`")?;
            let span = e.e.span.to(f.span);
            e = self.node(ExprKind::Field(Box::new(e.e), f.text, f.span), span, e.d)?;
        }
        Ok(e)
    }

    fn atom(&mut self) -> PResult<Sub> {
        let t = self.peek().clone();
        match t.tok {
            Tok::Num(x) => {
                self.bump();
                Ok(Sub {
                    e: Expr {
                        kind: ExprKind::Num(x),
                        span: t.span,
                    },
                    d: 1,
                })
            }
            Tok::Ident(s) => {
                self.bump();
                if !s.is_empty() && self.peek().tok == Tok::Punct('(') {
                    self.bump();
                    let args = self.list(')')?;
                    let end = self.toks[self.pos - 1].span;
                    let d = args.iter().map(|a| a.d).max().unwrap_or(0);
                    let args = args.into_iter().map(|a| a.e).collect();
                    self.node(ExprKind::Call(s, t.span, args), t.span.to(end), d)
                } else {
                    Ok(Sub {
                        e: Expr {
                            kind: ExprKind::Ident(s),
                            span: t.span,
                        },
                        d: 1,
                    })
                }
            }
            Tok::Punct('(') => {
                self.bump();
                let e = self.sum()?;
                let close = self.expect_punct(
                    ')',
                    "join operands with an operator, or close the parenthesis with `)`",
                )?;
                Ok(Sub {
                    e: Expr {
                        kind: e.e.kind,
                        span: t.span.to(close),
                    },
                    d: e.d,
                })
            }
            Tok::Punct('[') => {
                self.bump();
                let items = self.list(']')?;
                let end = self.toks[self.pos - 1].span;
                let d = items.iter().map(|a| a.d).max().unwrap_or(0);
                let items = items.into_iter().map(|a| a.e).collect();
                self.node(ExprKind::List(items), t.span.to(end), d)
            }
            _ => {
                let prev = self.prev().map(|p| p.tok.clone());
                let help = match (&t.tok, prev) {
                    (Tok::Newline | Tok::Eof, Some(p)) => match is_operator(&p) {
                        Some(op) => format!(
                            "`{op}` needs an operand after it; to continue an expression on the next line, put the whole expression inside `( )`"
                        ),
                        None if p == Tok::Punct('=') => {
                            "write a value after `=`, e.g. `= 0.5` or `= m*g`".to_string()
                        }
                        None if p == Tok::Punct(',') => {
                            "remove the `,` or add the missing item".to_string()
                        }
                        None => "the expression is incomplete".to_string(),
                    },
                    (Tok::Punct(c @ ('*' | '/' | '^')), _) => {
                        format!("`{c}` needs an operand on each side")
                    }
                    (Tok::Punct(c @ (')' | ']' | ',')), _) => {
                        format!("an operand is missing before `{c}`")
                    }
                    _ => "expressions are numbers, names, calls like `sin(x)`, vectors `[x, y, z]`"
                        .to_string(),
                };
                self.expected("an expression", &help)
            }
        }
    }

    fn list(&mut self, close: char) -> PResult<Vec<Sub>> {
        let mut items = Vec::new();
        if self.eat_punct(close) {
            return Ok(items);
        }
        loop {
            items.push(self.sum()?);
            if self.eat_punct(',') {
                continue;
            }
            self.expect_punct(
                close,
                &format!("separate items with `,` and close with `{close}`"),
            )?;
            return Ok(items);
        }
    }
}

/// The closest candidate by edit distance, if it is close enough to be a
/// typo: within a third of the length (a swap of two neighbouring letters
/// counts as one edit) or an extension of the candidate, and never a
/// complete rewrite of the word unless only the case differs.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let n = word.chars().count();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c == word || c.is_empty() {
            continue;
        }
        let d = edit_distance(word, c);
        let m = c.chars().count();
        // A word that extends a candidate of three or more letters (`sinus`
        // for `sin`) is a typo too.
        let prefix = n.min(m) >= 3 && (word.starts_with(c) || c.starts_with(word));
        let limit = if prefix {
            n.max(m) - n.min(m)
        } else {
            n.max(m) / 3
        };
        let plausible = d < n || word.eq_ignore_ascii_case(c);
        if d <= limit && plausible && best.is_none_or(|(bd, b)| (d, c) < (bd, b)) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Optimal string alignment distance: insertions, deletions, substitutions
/// and swaps of adjacent characters, each costing one.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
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

/// Parse a whole model file. Returns the statements; every syntax error is
/// appended to `diags`. A statement with a syntax error is returned as a
/// stand-in that declares its name with [`Expr::placeholder`] expressions,
/// so later uses of the name do not pile up "unknown name" errors.
pub fn parse(src: &str, diags: &mut Vec<Diag>) -> Vec<Stmt> {
    if let Some(at) = src.find('\0') {
        // Binary data: one error, not one per byte.
        let span = Span::new(at, at + 1);
        diags.push(
            Diag::error(
                "E0007",
                "this is not a model file: it contains binary data (a NUL byte)",
                span,
                "NUL byte",
            )
            .with_help("model files are UTF-8 text; check that this is the right file"),
        );
        return vec![Stmt {
            name: Name {
                text: String::new(),
                span,
            },
            kind: StmtKind::Let(Expr::placeholder(span)),
            span,
            keyword: Name {
                text: String::new(),
                span,
            },
        }];
    }
    if let Some(at) = src.find('\r').filter(|_| !src.contains('\n')) {
        // Lines ended by CR alone (classic Mac OS): the whole file would
        // read as one line.
        let span = Span::new(at, at + 1);
        diags.push(
            Diag::error(
                "E0008",
                "this file's line endings are CR alone (classic Mac OS); model files end lines with LF or CR LF",
                span,
                "the first line ends here",
            )
            .with_help("convert the line endings to LF (Unix) or CR LF (Windows), e.g. with `tr '\\r' '\\n'`"),
        );
        return vec![Stmt {
            name: Name {
                text: String::new(),
                span,
            },
            kind: StmtKind::Let(Expr::placeholder(span)),
            span,
            keyword: Name {
                text: String::new(),
                span,
            },
        }];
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
