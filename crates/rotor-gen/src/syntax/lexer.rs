//! The lexer: the source as tokens, one method per kind of token.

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
    pub(super) fn describe(&self) -> String {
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
pub(super) struct Comment {
    pub(super) line_start: usize,
    pub(super) text: String,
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

/// The token the lexer puts where it reported an error (an invalid number):
/// an empty identifier, which the parser turns into a placeholder expression
/// (see [`super::Expr::is_placeholder`]) so that nothing else complains
/// about it.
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

/// A bracket left open at the end of a statement (the help is the caller's).
fn unclosed(c: char, sp: Span) -> Diag {
    Diag::error(
        "E0003",
        format!("unclosed `{c}`"),
        sp,
        "opened here and never closed",
    )
}

/// The help of [`unclosed`].
fn close_help(c: char) -> String {
    format!("add `{}` before the end of the statement", closer(c))
}

/// A number literal that is out of range or malformed: `what` it is and
/// the help.
fn bad_number(message: String, span: Span, label: &str, help: &str) -> Diag {
    Diag::error("E0004", message, span, label).with_help(help)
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

/// The lexer's state: where it is, what it has found.
struct Lexer<'s, 'd> {
    src: &'s str,
    bytes: &'s [u8],
    diags: &'d mut Vec<Diag>,
    toks: Vec<Token>,
    comments: Vec<Comment>,
    /// Runs of unexpected characters met so far.
    unexpected: usize,
    /// The first run not reported one by one.
    first_unshown: Span,
    /// Open brackets: the character, where, and whether it opens the valid
    /// range (`in (0, inf]`), which either closer closes.
    depth: Vec<(char, Span, bool)>,
    line_start: usize,
    /// The byte offset of the next character.
    i: usize,
}

/// Split the source into tokens. Errors are collected; the token stream is
/// still usable (bad characters are skipped).
pub(super) fn lex(src: &str, diags: &mut Vec<Diag>) -> (Vec<Token>, Vec<Comment>) {
    let mut lx = Lexer {
        src,
        bytes: src.as_bytes(),
        diags,
        toks: Vec::new(),
        comments: Vec::new(),
        unexpected: 0,
        first_unshown: Span::default(),
        depth: Vec::new(),
        line_start: 0,
        i: 0,
    };
    while lx.i < lx.bytes.len() {
        if lx.diags.len() > MAX_ERRORS {
            // Enough for one reading: the compilation aborts.
            break;
        }
        lx.token();
    }
    lx.finish()
}

impl Lexer<'_, '_> {
    /// Read the token (or blank, or comment) at `self.i`.
    fn token(&mut self) {
        let i = self.i;
        let c = self.src[i..].chars().next().unwrap_or('\0');
        match c {
            // A byte-order mark at the start of the file is not text.
            '\u{feff}' if i == 0 => self.i += c.len_utf8(),
            '\n' => self.newline(),
            ' ' | '\t' | '\r' => self.i += 1,
            '#' => self.comment(),
            '(' | '[' => self.open(c),
            ')' | ']' => self.close(c),
            ',' | '=' | '+' | '-' | '*' | '/' | '^' => self.punct(c),
            '.' if !self.bytes.get(i + 1).is_some_and(u8::is_ascii_digit) => self.punct(c),
            '"' => self.string(),
            c if c.is_ascii_digit() || c == '.' => self.number(),
            c if c.is_alphabetic() || c == '_' => self.ident(),
            _ => self.unexpected_run(c),
        }
    }

    /// A `Newline` token at `span`, unless the statement is already ended.
    fn end_statement(&mut self, span: Span) {
        if !matches!(
            self.toks.last(),
            Some(Token {
                tok: Tok::Newline,
                ..
            }) | None
        ) {
            self.toks.push(Token {
                tok: Tok::Newline,
                span,
            });
        }
    }

    fn newline(&mut self) {
        let i = self.i;
        // Inside brackets a newline continues the statement, unless the
        // next line starts a new statement: a keyword can never appear
        // inside an expression, so the brackets were left open.
        if !self.depth.is_empty() && starts_statement(&self.src[i + 1..]) {
            for (c, sp, _) in self.depth.drain(..).rev().take(MAX_ERRORS + 1) {
                self.diags.push(
                    unclosed(c, sp)
                        .with_secondary(
                            Span::new(i, i),
                            "the statement ends here: the next line starts a new one",
                        )
                        .with_help(close_help(c)),
                );
            }
        }
        if self.depth.is_empty() {
            self.end_statement(Span::new(i, i + 1));
        }
        self.i += 1;
        self.line_start = self.i;
    }

    fn comment(&mut self) {
        let (src, i) = (self.src, self.i);
        let end = src[i..].find('\n').map_or(src.len(), |e| i + e);
        self.comments.push(Comment {
            line_start: self.line_start,
            text: src[i + 1..end].trim().to_string(),
        });
        self.i = end;
    }

    /// A one-character punctuation token.
    fn punct(&mut self, c: char) {
        self.toks.push(Token {
            tok: Tok::Punct(c),
            span: Span::new(self.i, self.i + 1),
        });
        self.i += 1;
    }

    fn open(&mut self, c: char) {
        let range = matches!(self.toks.last(), Some(Token { tok: Tok::Ident(w), .. }) if w == "in");
        self.depth.push((c, Span::new(self.i, self.i + 1), range));
        self.punct(c);
    }

    fn close(&mut self, c: char) {
        let i = self.i;
        let open = opener(c);
        match self.depth.last() {
            Some((o, _, range)) if *o == open || *range => {
                self.depth.pop();
            }
            Some((o, sp, _)) => {
                self.diags.push(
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
                self.depth.pop();
            }
            None => self.diags.push(
                Diag::error(
                    "E0003",
                    format!("unmatched `{c}`"),
                    Span::new(i, i + 1),
                    "nothing to close",
                )
                .with_help(format!("remove it, or add the opening `{}`", opener(c))),
            ),
        }
        self.punct(c);
    }

    fn string(&mut self) {
        let (src, i) = (self.src, self.i);
        let rest = &src[i + 1..];
        match rest.find(['"', '\n']) {
            Some(e) if rest.as_bytes()[e] == b'"' => {
                self.toks.push(Token {
                    tok: Tok::Str(rest[..e].to_string()),
                    span: Span::new(i, i + e + 2),
                });
                self.i += e + 2;
            }
            _ => {
                let end = rest.find('\n').map_or(src.len(), |e| i + 1 + e);
                self.diags.push(
                    Diag::error(
                        "E0002",
                        "unterminated string",
                        Span::new(i, end),
                        "string starts here",
                    )
                    .with_help("close the string with `\"` on the same line"),
                );
                self.i = end;
            }
        }
    }

    /// The end of the number literal starting at `self.i`: digits and
    /// dots, then an exponent if one follows in full.
    fn number_end(&self) -> usize {
        let bytes = self.bytes;
        let mut j = self.i;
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
        j
    }

    fn number(&mut self) {
        let (src, bytes, start) = (self.src, self.bytes, self.i);
        let j = self.number_end();
        // A number glued to letters (`2x`) is a typo worth naming.
        let mut end = j;
        while end < bytes.len() && (bytes[end].is_ascii_alphanumeric() || bytes[end] == b'_') {
            end += 1;
        }
        let text = &src[start..j];
        if end > j {
            self.diags.push(bad_number(
                format!("invalid number `{}`", &src[start..end]),
                Span::new(start, end),
                "not a number",
                &format!("write a product with `*`: `{}*{}`", text, &src[j..end]),
            ));
            self.toks.push(poison(Span::new(start, end)));
        } else {
            let tok = self.number_value(text, Span::new(start, j));
            self.toks.push(tok);
        }
        self.i = end;
    }

    /// The token of the number literal `text` at `span`: its value, or a
    /// reported error and the poison token.
    fn number_value(&mut self, text: &str, span: Span) -> Token {
        let mantissa = text.split(['e', 'E']).next().unwrap_or("");
        let nonzero = mantissa.bytes().any(|b| (b'1'..=b'9').contains(&b));
        let d = match text.parse::<f64>() {
            Ok(x) if x == 0.0 && nonzero => bad_number(
                format!("number `{text}` is too small"),
                span,
                "out of range",
                "numbers are 64-bit floats: the smallest above 0 is about 4.9e-324; write 0 for zero",
            ),
            Ok(x) if x.is_finite() => {
                return Token {
                    tok: Tok::Num(x),
                    span,
                };
            }
            Ok(_) => bad_number(
                format!("number `{text}` is too large"),
                span,
                "out of range",
                "numbers are 64-bit floats: the largest is about 1.8e308",
            ),
            Err(_) => bad_number(
                format!("invalid number `{text}`"),
                span,
                "not a number",
                "numbers look like `3`, `0.5`, `1e-3`, with at most one `.`",
            ),
        };
        self.diags.push(d);
        poison(span)
    }

    /// One more run of characters outside the language: reported one by
    /// one up to [`MAX_UNEXPECTED`], the rest counted.
    fn unexpected(&mut self, d: Diag) {
        self.unexpected += 1;
        if self.unexpected <= MAX_UNEXPECTED {
            self.diags.push(d);
        } else if self.unexpected == MAX_UNEXPECTED + 1 {
            self.first_unshown = d.primary.0;
        }
    }

    fn ident(&mut self) {
        let (src, start) = (self.src, self.i);
        let mut j = start;
        while let Some(ch) = src[j..].chars().next() {
            if ch.is_alphanumeric() || ch == '_' || ch == '\'' {
                j += ch.len_utf8();
            } else if ch == '\u{fffd}' {
                // Invalid UTF-8 inside a name (say a Latin-1 `ä`): report
                // it, but keep the name whole so that its other uses,
                // equally spelt, still match.
                self.unexpected(not_utf8(Span::new(j, j + ch.len_utf8()), 1));
                j += ch.len_utf8();
            } else {
                break;
            }
        }
        self.toks.push(Token {
            tok: Tok::Ident(src[start..j].to_string()),
            span: Span::new(start, j),
        });
        self.i = j;
    }

    /// A run of characters outside the language, starting with `c`: one
    /// mistake; after a control character (say the escape of a terminal
    /// colour code) the whole word is.
    fn unexpected_run(&mut self, c: char) {
        let (src, i) = (self.src, self.i);
        let mut end = i + c.len_utf8();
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
        self.unexpected(d);
        self.i = end;
    }

    /// The errors of the whole file (unshown runs, unclosed brackets) and
    /// the final tokens.
    fn finish(mut self) -> (Vec<Token>, Vec<Comment>) {
        let len = self.src.len();
        if self.unexpected > MAX_UNEXPECTED {
            self.diags.push(
                Diag::error(
                    "E0001",
                    format!(
                        "{} more runs of unexpected characters, from here on, are not shown",
                        self.unexpected - MAX_UNEXPECTED
                    ),
                    self.first_unshown,
                    "the first not shown",
                )
                .with_help("is this a model file? Model files are small UTF-8 text files"),
            );
        }
        for (c, sp, _) in std::mem::take(&mut self.depth)
            .into_iter()
            .take(MAX_ERRORS + 1)
        {
            self.diags.push(unclosed(c, sp).with_help(close_help(c)));
        }
        self.end_statement(Span::new(len, len));
        self.toks.push(Token {
            tok: Tok::Eof,
            span: Span::new(len, len),
        });
        (self.toks, self.comments)
    }
}
