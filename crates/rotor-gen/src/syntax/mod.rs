//! Lexer, abstract syntax tree and recursive-descent parser for model files.
//!
//! The language is line-oriented: one statement per line, newlines inside
//! `(...)` and `[...]` continue the statement, `#` starts a comment (on a
//! `param` line the comment is the parameter's unit). A hand-written parser
//! was chosen over a combinator library because it gives precise spans and
//! statement-level error recovery (every error of a file in one run) with no
//! dependencies, and the grammar is small.
//!
//! `lexer.rs` splits the source into tokens, `ast.rs` is the tree,
//! `parser.rs` reads statements and `expr.rs` expressions.

mod ast;
mod expr;
mod lexer;
mod parser;

pub use crate::diag::suggest;
pub use ast::{BinOp, Expr, ExprKind, Name, RangeDecl, Stmt, StmtKind};
pub(crate) use lexer::is_bidi_control;
pub use lexer::{KEYWORDS, Tok, Token};
pub use parser::parse;
