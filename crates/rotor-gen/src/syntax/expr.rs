//! The expression grammar: sums, terms, powers, calls, vectors and the
//! valid ranges `in (LO, HI]`, each kept shallow enough for the recursion
//! of lowering and the symbolic algebra.

use crate::diag::{Diag, Span};

use super::ast::{BinOp, Expr, ExprKind, RangeDecl};
use super::lexer::Tok;
use super::parser::{PResult, Parser};

/// How deep brackets and exponents may nest (the parser recurses on them).
const MAX_NESTING: usize = 64;

/// How deep an expression tree may be. Lowering and the symbolic algebra
/// recurse on the tree, so this bounds their stack use; sums of more terms
/// than [`BALANCE_TERMS`] are kept shallow by balancing.
const MAX_EXPR_DEPTH: usize = 200;

/// Sums with more terms than this are parsed as a balanced tree (same value,
/// depth `log2(n)` instead of `n`), so a long machine-written sum works.
const BALANCE_TERMS: usize = 64;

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
    pub(super) fn expr(&mut self) -> PResult<Expr> {
        Ok(self.sum()?.e)
    }

    // range := ('(' | '[') bound ',' bound (')' | ']')
    pub(super) fn range(&mut self) -> PResult<RangeDecl> {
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

    /// Brackets or exponents (`what`) nested past [`MAX_NESTING`].
    fn too_nested<T>(&mut self, what: &str) -> PResult<T> {
        let t = self.prev().unwrap_or(self.peek()).clone();
        self.err(
            Diag::error(
                "E0005",
                format!("{what} nested more than {MAX_NESTING} deep"),
                t.span,
                "too deep",
            )
            .with_help("split the expression into smaller `let` definitions"),
        )
    }

    // sum := term (('+'|'-') term)*
    fn sum(&mut self) -> PResult<Sub> {
        if self.nesting > MAX_NESTING {
            return self.too_nested("brackets");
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
                return self.too_nested("exponents");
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
