//! Lexer, abstract syntax tree and recursive-descent parser for model files.
//!
//! The language is line-oriented: one statement per line, newlines inside
//! `(...)` and `[...]` continue the statement, `#` starts a comment (on a
//! `param` line the comment is the parameter's unit). A hand-written parser
//! was chosen over a combinator library because it gives precise spans and
//! statement-level error recovery (every error of a file in one run) with no
//! dependencies, and the grammar is small.

use crate::diag::{Diag, Span};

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

const MAX_NESTING: usize = 64;

/// Split the source into tokens. Errors are collected; the token stream is
/// still usable (bad characters are skipped).
fn lex(src: &str, diags: &mut Vec<Diag>) -> (Vec<Token>, Vec<Comment>) {
    let bytes = src.as_bytes();
    let mut toks = Vec::new();
    let mut comments = Vec::new();
    let mut depth: Vec<(char, Span)> = Vec::new();
    let mut line_start = 0;
    let mut i = 0;
    while i < bytes.len() {
        let c = src[i..].chars().next().unwrap_or('\0');
        let len = c.len_utf8();
        match c {
            '\n' => {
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
                depth.push((c, Span::new(i, i + 1)));
                toks.push(Token {
                    tok: Tok::Punct(c),
                    span: Span::new(i, i + 1),
                });
                i += 1;
            }
            ')' | ']' => {
                let open = if c == ')' { '(' } else { '[' };
                match depth.last() {
                    Some((o, _)) if *o == open => {
                        depth.pop();
                    }
                    Some((o, sp)) => {
                        diags.push(
                            Diag::error(
                                "E0003",
                                format!("mismatched `{c}`"),
                                Span::new(i, i + 1),
                                "does not close",
                            )
                            .with_secondary(*sp, format!("this `{o}` is still open"))
                            .with_help(format!(
                                "close `{o}` with `{}` first",
                                if *o == '(' { ')' } else { ']' }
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
                        .with_help("remove it, or add the opening bracket"),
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
                if end > j {
                    diags.push(
                        Diag::error(
                            "E0004",
                            format!("invalid number `{}`", &src[start..end]),
                            Span::new(start, end),
                            "not a number",
                        )
                        .with_help("write a product with `*`, e.g. `2*x`"),
                    );
                    toks.push(Token {
                        tok: Tok::Num(0.0),
                        span: Span::new(start, end),
                    });
                } else {
                    match text.parse::<f64>() {
                        Ok(x) => toks.push(Token {
                            tok: Tok::Num(x),
                            span: Span::new(start, j),
                        }),
                        Err(_) => {
                            diags.push(
                                Diag::error(
                                    "E0004",
                                    format!("invalid number `{text}`"),
                                    Span::new(start, j),
                                    "not a number",
                                )
                                .with_help("numbers look like `3`, `0.5`, `1e-3`"),
                            );
                            toks.push(Token {
                                tok: Tok::Num(0.0),
                                span: Span::new(start, j),
                            });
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
                let shown = if c.is_control() || c == '\u{fffd}' {
                    format!("{:?}", c)
                } else {
                    format!("`{c}`")
                };
                diags.push(
                    Diag::error("E0001", format!("unexpected character {shown}"), Span::new(i, i + len), "not part of the language")
                        .with_help("model files use letters, digits, `_`, `( ) [ ] , = + - * / ^ .`, `\"` and `#` comments"),
                );
                i += len;
            }
        }
        if depth.len() > MAX_NESTING {
            let (_, sp) = depth[depth.len() - 1];
            diags.push(
                Diag::error(
                    "E0005",
                    format!("brackets nested more than {MAX_NESTING} deep"),
                    sp,
                    "too deep",
                )
                .with_help("split the expression with `let` definitions"),
            );
            // Stop lexing: the rest cannot be parsed sensibly.
            toks.push(Token {
                tok: Tok::Eof,
                span: Span::new(i, i),
            });
            return (toks, comments);
        }
    }
    for (c, sp) in depth {
        diags.push(
            Diag::error(
                "E0003",
                format!("unclosed `{c}`"),
                sp,
                "opened here and never closed",
            )
            .with_help(format!("add `{}`", if c == '(' { ')' } else { ']' })),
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
    /// `param NAME = value  # unit`.
    Param {
        /// Constant default.
        value: Expr,
        /// Trailing comment.
        unit: String,
    },
    /// `derived NAME = expr` (of parameters).
    Derived(Expr),
    /// `spin NAME`: the spin rate ω_s in rad/s.
    Spin,
    /// `coord NAME rate RATE [start value]`.
    Coord {
        /// The rate symbol.
        rate: Name,
        /// Equilibrium start.
        start: Option<Expr>,
    },
    /// `let NAME = expr`.
    Let(Expr),
    /// `kinetic NAME = expr`: a term of T.
    Kinetic(Expr),
    /// `potential NAME = expr`: a term of U.
    Potential(Expr),
    /// `force NAME at POINT = FORCE`.
    Force {
        /// Point of application.
        at: Expr,
        /// Force vector.
        value: Expr,
    },
    /// `dissipation NAME = expr`: a term of D.
    Dissipation(Expr),
    /// `report NAME [= expr]`.
    Report(Option<Expr>),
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

struct Parser<'a> {
    toks: &'a [Token],
    pos: usize,
    diags: &'a mut Vec<Diag>,
}

type PResult<T> = Result<T, ()>;

impl Parser<'_> {
    fn peek(&self) -> &Token {
        &self.toks[self.pos]
    }

    fn bump(&mut self) -> Token {
        let t = self.toks[self.pos].clone();
        if !matches!(t.tok, Tok::Eof) {
            self.pos += 1;
        }
        t
    }

    fn err<T>(&mut self, d: Diag) -> PResult<T> {
        self.diags.push(d);
        Err(())
    }

    fn expected(&mut self, what: &str, help: &str) -> PResult<()> {
        let t = self.peek().clone();
        self.err(
            Diag::error(
                "E0010",
                format!("expected {what}, found {}", t.tok.describe()),
                t.span,
                format!("expected {what}"),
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
            self.expected(&format!("`{c}`"), help)?;
            Err(())
        }
    }

    fn name(&mut self, what: &str, help: &str) -> PResult<Name> {
        match self.peek().tok.clone() {
            Tok::Ident(s) => {
                let sp = self.bump().span;
                Ok(Name { text: s, span: sp })
            }
            _ => {
                self.expected(what, help)?;
                Err(())
            }
        }
    }

    fn end_of_statement(&mut self) -> PResult<()> {
        match self.peek().tok {
            Tok::Newline | Tok::Eof => {
                self.bump();
                Ok(())
            }
            _ => {
                let t = self.peek().clone();
                self.err(
                    Diag::error(
                        "E0011",
                        format!("unexpected {} after the statement", t.tok.describe()),
                        t.span,
                        "expected end of line",
                    )
                    .with_help("one statement per line; continue a long expression inside `( )`"),
                )
            }
        }
    }

    fn recover(&mut self) {
        while !matches!(self.peek().tok, Tok::Newline | Tok::Eof) {
            self.bump();
        }
        self.bump();
    }

    fn statement(&mut self) -> PResult<Stmt> {
        let kw = self.name(
            "a statement keyword",
            &format!("statements start with one of: {}", KEYWORDS.join(", ")),
        )?;
        let start = kw.span.start;
        let assign_help = |k: &str| format!("write `{k} NAME = expression`");
        let kind_and_name = match kw.text.as_str() {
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
                _ => {
                    self.expected("a quoted title", "write `model \"A title\"`")?;
                    return Err(());
                }
            },
            "param" => {
                let name = self.name("a parameter name", "write `param NAME = value  # unit`")?;
                self.expect_punct('=', "write `param NAME = value  # unit`")?;
                let value = self.expr()?;
                (
                    StmtKind::Param {
                        value,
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
                let help = "write `coord NAME rate RATE_NAME [start VALUE]`";
                let name = self.name("a coordinate name", help)?;
                match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "rate" => {
                        self.bump();
                    }
                    _ => {
                        let t = self.peek().clone();
                        return self.err(
                            Diag::error(
                                "E0012",
                                format!("coordinate `{}` has no rate", name.text),
                                t.span,
                                "expected `rate NAME`",
                            )
                            .with_secondary(name.span, "coordinate declared here")
                            .with_help(help),
                        );
                    }
                }
                let rate = self.name("the rate's name", help)?;
                let start = match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "start" => {
                        self.bump();
                        Some(self.expr()?)
                    }
                    _ => None,
                };
                (StmtKind::Coord { rate, start }, name)
            }
            "force" => {
                let help = "write `force NAME at POINT = FORCE_VECTOR`";
                let name = self.name("a force name", help)?;
                match self.peek().tok.clone() {
                    Tok::Ident(s) if s == "at" => {
                        self.bump();
                    }
                    _ => {
                        let t = self.peek().clone();
                        return self
                            .err(
                                Diag::error(
                                    "E0013",
                                    format!("force `{}` has no point of application", name.text),
                                    t.span,
                                    "expected `at POINT`",
                                )
                                .with_secondary(name.span, "force declared here")
                                .with_help(format!(
                                    "{help}; the point (a vector in the coordinates) gives the lever arms ∂P/∂q"
                                )),
                            );
                    }
                }
                let at = self.expr()?;
                self.expect_punct('=', help)?;
                let value = self.expr()?;
                (StmtKind::Force { at, value }, name)
            }
            "report" => {
                let name = self.name(
                    "a name to report",
                    "write `report NAME` (a `let`) or `report NAME = expression`",
                )?;
                let value = if self.eat_punct('=') {
                    Some(self.expr()?)
                } else {
                    None
                };
                (StmtKind::Report(value), name)
            }
            k @ ("derived" | "let" | "kinetic" | "potential" | "dissipation") => {
                let name = self.name("a name", &assign_help(k))?;
                self.expect_punct('=', &assign_help(k))?;
                let e = self.expr()?;
                let kind = match k {
                    "derived" => StmtKind::Derived(e),
                    "let" => StmtKind::Let(e),
                    "kinetic" => StmtKind::Kinetic(e),
                    "potential" => StmtKind::Potential(e),
                    _ => StmtKind::Dissipation(e),
                };
                (kind, name)
            }
            other => {
                let sug = suggest(other, KEYWORDS.iter().copied());
                let help = match sug {
                    Some(s) => format!(
                        "did you mean `{s}`? Statements start with one of: {}",
                        KEYWORDS.join(", ")
                    ),
                    None => format!("statements start with one of: {}", KEYWORDS.join(", ")),
                };
                return self.err(
                    Diag::error(
                        "E0014",
                        format!("unknown statement `{other}`"),
                        kw.span,
                        "not a statement keyword",
                    )
                    .with_help(help),
                );
            }
        };
        let end = self.toks[self.pos.saturating_sub(1)].span.end;
        self.end_of_statement()?;
        let (kind, name) = kind_and_name;
        Ok(Stmt {
            name,
            kind,
            span: Span::new(start, end.max(start)),
            keyword: kw,
        })
    }

    // expr := term (('+'|'-') term)*
    fn expr(&mut self) -> PResult<Expr> {
        let mut lhs = self.term()?;
        loop {
            let op = match self.peek().tok {
                Tok::Punct('+') => BinOp::Add,
                Tok::Punct('-') => BinOp::Sub,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.term()?;
            let span = lhs.span.to(rhs.span);
            lhs = Expr {
                kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                span,
            };
        }
    }

    // term := unary (('*'|'/') unary)*
    fn term(&mut self) -> PResult<Expr> {
        let mut lhs = self.unary()?;
        loop {
            let op = match self.peek().tok {
                Tok::Punct('*') => BinOp::Mul,
                Tok::Punct('/') => BinOp::Div,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.unary()?;
            let span = lhs.span.to(rhs.span);
            lhs = Expr {
                kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                span,
            };
        }
    }

    // unary := '-' unary | power
    fn unary(&mut self) -> PResult<Expr> {
        if self.peek().tok == Tok::Punct('-') {
            let sp = self.bump().span;
            let e = self.unary()?;
            let span = sp.to(e.span);
            return Ok(Expr {
                kind: ExprKind::Neg(Box::new(e)),
                span,
            });
        }
        if self.peek().tok == Tok::Punct('+') {
            self.bump();
            return self.unary();
        }
        self.power()
    }

    // power := postfix ('^' unary)?   (right-associative, binds tighter than unary minus on the left)
    fn power(&mut self) -> PResult<Expr> {
        let base = self.postfix()?;
        if self.eat_punct('^') {
            let exp = self.unary()?;
            let span = base.span.to(exp.span);
            return Ok(Expr {
                kind: ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(exp)),
                span,
            });
        }
        Ok(base)
    }

    // postfix := atom ('.' NAME)*
    fn postfix(&mut self) -> PResult<Expr> {
        let mut e = self.atom()?;
        while self.eat_punct('.') {
            let f = self.name("a component name", "components are `.x`, `.y`, `.z`")?;
            let span = e.span.to(f.span);
            e = Expr {
                kind: ExprKind::Field(Box::new(e), f.text, f.span),
                span,
            };
        }
        Ok(e)
    }

    fn atom(&mut self) -> PResult<Expr> {
        let t = self.peek().clone();
        match t.tok {
            Tok::Num(x) => {
                self.bump();
                Ok(Expr {
                    kind: ExprKind::Num(x),
                    span: t.span,
                })
            }
            Tok::Ident(s) => {
                self.bump();
                if self.peek().tok == Tok::Punct('(') {
                    self.bump();
                    let args = self.list(')')?;
                    let end = self.toks[self.pos - 1].span;
                    Ok(Expr {
                        kind: ExprKind::Call(s, t.span, args),
                        span: t.span.to(end),
                    })
                } else {
                    Ok(Expr {
                        kind: ExprKind::Ident(s),
                        span: t.span,
                    })
                }
            }
            Tok::Punct('(') => {
                self.bump();
                let e = self.expr()?;
                let close = self.expect_punct(')', "close the parenthesis")?;
                Ok(Expr {
                    kind: e.kind,
                    span: t.span.to(close),
                })
            }
            Tok::Punct('[') => {
                self.bump();
                let items = self.list(']')?;
                let end = self.toks[self.pos - 1].span;
                Ok(Expr {
                    kind: ExprKind::List(items),
                    span: t.span.to(end),
                })
            }
            _ => {
                self.expected(
                    "an expression",
                    "expressions are numbers, names, calls like `sin(x)`, vectors `[x, y, z]`",
                )?;
                Err(())
            }
        }
    }

    fn list(&mut self, close: char) -> PResult<Vec<Expr>> {
        let mut items = Vec::new();
        if self.eat_punct(close) {
            return Ok(items);
        }
        loop {
            items.push(self.expr()?);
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

/// The closest candidate by edit distance, if it is close enough to be a typo.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(word, c);
        if d <= (word.len().max(c.len()) / 3).max(1) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Parse a whole model file. Returns the statements that parsed; every
/// syntax error is appended to `diags`.
pub fn parse(src: &str, diags: &mut Vec<Diag>) -> Vec<Stmt> {
    let (toks, comments) = lex(src, diags);
    let mut p = Parser {
        toks: &toks,
        pos: 0,
        diags,
    };
    let mut stmts = Vec::new();
    while p.peek().tok != Tok::Eof {
        if p.peek().tok == Tok::Newline {
            p.bump();
            continue;
        }
        match p.statement() {
            Ok(mut s) => {
                if let StmtKind::Param { unit, .. } = &mut s.kind {
                    let ls = src[..s.span.start].rfind('\n').map_or(0, |i| i + 1);
                    if let Some(c) = comments.iter().find(|c| c.line_start == ls) {
                        *unit = c.text.clone();
                    }
                }
                stmts.push(s);
            }
            Err(()) => p.recover(),
        }
    }
    stmts
}
