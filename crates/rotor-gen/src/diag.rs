//! Diagnostics for model files: every error with a stable code, a labelled
//! span, optional secondary spans and a help line, rendered with file, line,
//! column and a highlighted snippet (codespan-reporting). Snippets never show
//! control characters raw and cut very long lines around the labels.

use std::fmt;

use codespan_reporting::diagnostic::{Diagnostic, Label};
use codespan_reporting::files::{self, Files};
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
    /// A warning (the model still compiles) rather than an error.
    pub warning: bool,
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
            warning: false,
        }
    }

    /// A new warning at `span`: something suspicious that still compiles.
    pub fn warning(
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diag {
            warning: true,
            ..Diag::error(code, message, span, label)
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
    /// Every problem found, in source order (at most [`MAX_ERRORS`]).
    pub diags: Vec<Diag>,
    /// More errors were found (or the file was not read to its end) than
    /// the [`MAX_ERRORS`] in `diags`.
    pub truncated: bool,
}

/// At most this many errors of a file are reported; then the compilation
/// stops ("aborting after N errors"), as a compiler does.
pub const MAX_ERRORS: usize = 50;

/// Render diagnostics (errors or warnings) of `source` as plain text, each
/// with its snippet; no summary line.
pub fn render_diags(file: &str, source: &str, diags: &[Diag]) -> String {
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        // Each diagnostic cuts long lines around its own labels only, so a
        // line with thousands of errors is not shown whole for each of them.
        let mut points: Vec<usize> = Vec::new();
        for (s, _) in std::iter::once(&d.primary).chain(&d.secondary) {
            points.push(s.start);
            points.push(s.end);
        }
        let view = View::new(file, source, &points);
        let mut labels =
            vec![Label::primary((), view.range(d.primary.0)).with_message(&d.primary.1)];
        labels.extend(
            d.secondary
                .iter()
                .map(|(s, m)| Label::secondary((), view.range(*s)).with_message(m)),
        );
        let diag = if d.warning {
            Diagnostic::warning()
        } else {
            Diagnostic::error()
        };
        let mut diag = diag
            .with_message(&d.message)
            .with_code(d.code)
            .with_labels(labels);
        if let Some(h) = &d.help {
            diag = diag.with_notes(vec![format!("help: {h}")]);
        }
        match term::emit_into_string(&config, &view, &diag) {
            Ok(s) => out.push_str(&s),
            Err(e) => out.push_str(&format!(
                "{}[{}]: {} (could not render snippet: {e})\n",
                if d.warning { "warning" } else { "error" },
                d.code,
                d.message
            )),
        }
    }
    out
}

impl ModelError {
    /// Render every diagnostic as plain text (no colour), as a terminal shows it.
    ///
    /// Snippets show the source as it is, except that control and
    /// bidirectional-text characters are shown as `�` (they must never reach
    /// a terminal raw) and lines longer than a screen are cut to the parts
    /// around the labels (`…` marks what is left out). Line and column
    /// numbers are always those of the real file.
    pub fn render(&self) -> String {
        let mut out = render_diags(&self.file, &self.source, &self.diags);
        let n = self.diags.len();
        if self.truncated {
            out.push_str(&format!(
                "error: aborting after {n} errors; fix these and check again for more\n"
            ));
        }
        out.push_str(&format!(
            "{n} error{} in {}\n",
            if n == 1 { "" } else { "s" },
            self.file
        ));
        out
    }

    /// Line and column (1-based) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.source[..floor_char_boundary(&self.source, offset)];
        let line = before.matches('\n').count() + 1;
        let col = before
            .rfind('\n')
            .map_or(before.chars().count(), |i| before[i + 1..].chars().count())
            + 1;
        (line, col)
    }
}

/// The largest char boundary of `s` at or below `i` (clamped to `s.len()`).
fn floor_char_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Lines longer than this (bytes) are cut around the labels.
const LONG_LINE: usize = 160;
/// Bytes of context kept on each side of a label point on a long line.
const CONTEXT: usize = 40;

/// A piece of the shown text: kept from the source, or standing in for it.
#[derive(Debug)]
struct Piece {
    /// Start in the shown text.
    shown: usize,
    /// Start in the source.
    orig: usize,
    /// Length in the source.
    orig_len: usize,
    /// Copied from the source (offsets map one to one) or replaced.
    kept: bool,
}

/// The source as the snippets show it, with the mapping back to the file.
struct View<'s> {
    name: &'s str,
    orig: &'s str,
    text: String,
    pieces: Vec<Piece>,
    line_starts: Vec<usize>,
}

fn is_unsafe_char(c: char) -> bool {
    (c.is_control() && c != '\t' && c != '\n') || crate::syntax::is_bidi_control(c)
}

impl<'s> View<'s> {
    fn new(name: &'s str, orig: &'s str, points: &[usize]) -> Self {
        let mut v = View {
            name,
            orig,
            text: String::with_capacity(orig.len().min(1 << 16)),
            pieces: Vec::new(),
            line_starts: vec![0],
        };
        let mut points: Vec<usize> = points
            .iter()
            .map(|&p| floor_char_boundary(orig, p))
            .collect();
        points.sort_unstable();
        points.dedup();
        let mut line_start = 0;
        for line in orig.split_inclusive('\n') {
            let end = line_start + line.len();
            let body_end = end - usize::from(line.ends_with('\n'));
            if body_end - line_start <= LONG_LINE {
                v.copy(line_start, body_end);
            } else {
                // Keep the start of the line and a window around each label
                // point on it; merge windows that touch.
                let mut windows: Vec<(usize, usize)> =
                    vec![(line_start, (line_start + CONTEXT).min(body_end))];
                let lo = points.partition_point(|&p| p < line_start);
                let hi = points.partition_point(|&p| p <= body_end);
                for &p in &points[lo..hi] {
                    let a = p.saturating_sub(CONTEXT).max(line_start);
                    let b = (p + CONTEXT).min(body_end);
                    windows.push((a, b));
                }
                windows.sort_unstable();
                let mut merged: Vec<(usize, usize)> = Vec::new();
                for (a, b) in windows {
                    let a = floor_char_boundary(orig, a);
                    let b = ceil_char_boundary(orig, b);
                    match merged.last_mut() {
                        Some(last) if a <= last.1 + 8 => last.1 = last.1.max(b),
                        _ => merged.push((a, b)),
                    }
                }
                let mut at = line_start;
                for (a, b) in merged {
                    if a > at {
                        v.replace(at, a, " … ");
                    }
                    v.copy(a, b);
                    at = b;
                }
                if body_end > at {
                    v.replace(at, body_end, " …");
                }
            }
            if body_end < end {
                v.copy(body_end, end);
                v.line_starts.push(v.text.len());
            }
            line_start = end;
        }
        // A final piece for the end of the file.
        v.pieces.push(Piece {
            shown: v.text.len(),
            orig: orig.len(),
            orig_len: 0,
            kept: true,
        });
        v
    }

    /// Copy `orig[a..b]`, replacing unsafe characters.
    fn copy(&mut self, a: usize, b: usize) {
        let mut run = a;
        for (i, c) in self.orig[a..b].char_indices() {
            if is_unsafe_char(c) {
                let i = a + i;
                self.keep(run, i);
                // `\r` before a newline is just the line ending.
                let shown = if c == '\r' && self.orig[i + 1..].starts_with('\n') {
                    ""
                } else {
                    "\u{fffd}"
                };
                self.replace(i, i + c.len_utf8(), shown);
                run = i + c.len_utf8();
            }
        }
        self.keep(run, b);
    }

    fn keep(&mut self, a: usize, b: usize) {
        if a < b {
            self.pieces.push(Piece {
                shown: self.text.len(),
                orig: a,
                orig_len: b - a,
                kept: true,
            });
            self.text.push_str(&self.orig[a..b]);
        }
    }

    fn replace(&mut self, a: usize, b: usize, with: &str) {
        self.pieces.push(Piece {
            shown: self.text.len(),
            orig: a,
            orig_len: b - a,
            kept: false,
        });
        self.text.push_str(with);
    }

    /// Shown offset of a source offset.
    fn to_shown(&self, o: usize) -> usize {
        let o = floor_char_boundary(self.orig, o);
        let i = self
            .pieces
            .partition_point(|p| p.orig <= o)
            .saturating_sub(1);
        match self.pieces.get(i) {
            Some(p) if p.kept => p.shown + (o - p.orig).min(p.orig_len),
            Some(p) => p.shown,
            None => 0,
        }
    }

    /// Source offset of a shown offset.
    fn to_orig(&self, s: usize) -> usize {
        let i = self
            .pieces
            .partition_point(|p| p.shown <= s)
            .saturating_sub(1);
        match self.pieces.get(i) {
            Some(p) if p.kept => p.orig + (s - p.shown).min(p.orig_len),
            Some(p) => p.orig,
            None => 0,
        }
    }

    /// The shown range of a source span (never reversed).
    fn range(&self, s: Span) -> std::ops::Range<usize> {
        let a = self.to_shown(s.start);
        let b = self.to_shown(s.end.max(s.start)).max(a);
        a..b
    }
}

fn ceil_char_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i += 1;
    }
    i
}

impl<'a> Files<'a> for View<'_> {
    type FileId = ();
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, (): ()) -> Result<&'a str, files::Error> {
        Ok(self.name)
    }

    fn source(&'a self, (): ()) -> Result<&'a str, files::Error> {
        Ok(&self.text)
    }

    fn line_index(&'a self, (): (), byte_index: usize) -> Result<usize, files::Error> {
        Ok(self
            .line_starts
            .partition_point(|&s| s <= byte_index)
            .saturating_sub(1))
    }

    fn line_range(
        &'a self,
        (): (),
        line_index: usize,
    ) -> Result<std::ops::Range<usize>, files::Error> {
        let start = *self
            .line_starts
            .get(line_index)
            .ok_or(files::Error::LineTooLarge {
                given: line_index,
                max: self.line_starts.len() - 1,
            })?;
        let end = self
            .line_starts
            .get(line_index + 1)
            .copied()
            .unwrap_or(self.text.len());
        Ok(start..end)
    }

    /// The column in the real file, not in the shown text.
    fn column_number(
        &'a self,
        (): (),
        _line_index: usize,
        byte_index: usize,
    ) -> Result<usize, files::Error> {
        let o = self.to_orig(byte_index);
        let before = &self.orig[..floor_char_boundary(self.orig, o)];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Ok(before[line_start..].chars().count() + 1)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for ModelError {}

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
