//! Diagnostics for model files: every error with a stable code, a labelled
//! span, optional secondary spans and a help line, rendered with file, line,
//! column and a highlighted snippet (codespan-reporting).

use std::fmt;

use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term;

/// A byte range in a source file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// The range `start..end`.
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }

    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

/// One problem found in a model file.
#[derive(Debug, Clone, PartialEq)]
pub struct Diag {
    /// Stable code, e.g. `E0101`.
    pub code: &'static str,
    /// What is wrong.
    pub message: String,
    /// The main place and its label.
    pub primary: (Span, String),
    /// Related places.
    pub secondary: Vec<(Span, String)>,
    /// What would be valid.
    pub help: Option<String>,
}

impl Diag {
    /// A new error at `span`.
    pub fn error(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diag {
            code,
            message: message.into(),
            primary: (span, label.into()),
            secondary: Vec::new(),
            help: None,
        }
    }

    /// Add a related place.
    pub fn with_secondary(mut self, span: Span, label: impl Into<String>) -> Self {
        self.secondary.push((span, label.into()));
        self
    }

    /// Add the help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

/// A model file that failed to compile, with all its diagnostics.
#[derive(Debug, Clone)]
pub struct ModelError {
    /// The file name used in messages.
    pub file: String,
    /// The source text.
    pub source: String,
    /// Every problem found, in source order.
    pub diags: Vec<Diag>,
}

impl ModelError {
    /// Render every diagnostic as plain text (no colour), as a terminal shows it.
    pub fn render(&self) -> String {
        let file = SimpleFile::new(self.file.as_str(), self.source.as_str());
        let config = term::Config::default();
        let len = self.source.len();
        let clamp = |s: Span| s.start.min(len)..s.end.min(len).max(s.start.min(len));
        let mut out = String::new();
        for d in &self.diags {
            let mut labels =
                vec![Label::primary((), clamp(d.primary.0)).with_message(&d.primary.1)];
            labels.extend(
                d.secondary
                    .iter()
                    .map(|(s, m)| Label::secondary((), clamp(*s)).with_message(m)),
            );
            let mut diag = Diagnostic::error()
                .with_message(&d.message)
                .with_code(d.code)
                .with_labels(labels);
            if let Some(h) = &d.help {
                diag = diag.with_notes(vec![format!("help: {h}")]);
            }
            match term::emit_into_string(&config, &file, &diag) {
                Ok(s) => out.push_str(&s),
                Err(e) => out.push_str(&format!(
                    "error[{}]: {} (could not render snippet: {e})\n",
                    d.code, d.message
                )),
            }
        }
        let n = self.diags.len();
        out.push_str(&format!(
            "{n} error{} in {}\n",
            if n == 1 { "" } else { "s" },
            self.file
        ));
        out
    }

    /// Line and column (1-based) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.source[..offset.min(self.source.len())];
        let line = before.matches('\n').count() + 1;
        let col = before
            .rfind('\n')
            .map_or(before.chars().count(), |i| before[i + 1..].chars().count())
            + 1;
        (line, col)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for ModelError {}
