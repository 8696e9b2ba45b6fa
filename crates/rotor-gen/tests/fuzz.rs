//! Property-based fuzzing of the model compiler: arbitrary bytes and
//! strings, soups of the language's tokens, random well-formed-ish models,
//! and mutations of the real `models/ggg.rotor`.
//!
//! Property: `compile_str` never panics; on `Err` there is at least one
//! diagnostic, every span lies within the source on character boundaries,
//! and `render()` succeeds with one report per diagnostic.
//!
//! Case counts are modest by default so `cargo test` stays fast; a long
//! campaign is `PROPTEST_CASES=20000 cargo test -p rotor-gen --test fuzz`
//! (mutations of ggg, which may still compile and then cost a derivation,
//! run a quarter of that). Minimal failing inputs are kept as regression
//! tests in `fuzz_regressions.rs`.

use std::panic::{AssertUnwindSafe, catch_unwind};

use proptest::prelude::*;
use proptest::test_runner::Config;
use rotor_gen::syntax::KEYWORDS;

/// `PROPTEST_CASES` if set, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn config(default: u32) -> Config {
    Config {
        cases: cases(default),
        // Failures are kept by hand in fuzz_regressions.rs.
        failure_persistence: None,
        ..Config::default()
    }
}

/// A quarter of the cases of the other properties (64 by default), for
/// the expensive ones.
fn ggg_config() -> Config {
    let mut c = config(256);
    c.cases = (c.cases / 4).max(1);
    c
}

/// Compile `src`, checking the property; returns whether it compiled.
fn check(src: &str) -> Result<bool, TestCaseError> {
    let r = catch_unwind(AssertUnwindSafe(|| {
        rotor_gen::compile_str("fuzz", "fuzz.rotor", src)
    }));
    let r = match r {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            return Err(TestCaseError::fail(format!(
                "compile_str panicked: {msg}\ninput: {src:?}"
            )));
        }
    };
    let e = match r {
        Ok(_) => return Ok(true),
        Err(e) => e,
    };
    prop_assert!(!e.diags.is_empty(), "Err without diagnostics for {src:?}");
    for d in &e.diags {
        for (s, _) in std::iter::once(&d.primary).chain(&d.secondary) {
            prop_assert!(
                s.start <= s.end && s.end <= src.len(),
                "{} span {s:?} outside 0..{} for {src:?}",
                d.code,
                src.len()
            );
            prop_assert!(
                src.is_char_boundary(s.start) && src.is_char_boundary(s.end),
                "{} span {s:?} not on char boundaries for {src:?}",
                d.code
            );
        }
        prop_assert!(d.help.is_some(), "{} has no help for {src:?}", d.code);
    }
    let text = catch_unwind(AssertUnwindSafe(|| e.render()))
        .map_err(|_| TestCaseError::fail(format!("render() panicked for {src:?}")))?;
    let n = e.diags.len();
    let summary = format!("{n} error{} in fuzz.rotor\n", if n == 1 { "" } else { "s" });
    prop_assert!(text.ends_with(&summary), "bad summary for {src:?}:\n{text}");
    prop_assert_eq!(
        text.lines().filter(|l| l.starts_with("error[")).count(),
        n,
        "one report per diagnostic for {:?}:\n{}",
        src,
        text
    );
    prop_assert!(
        !text.chars().any(|c| c.is_control() && c != '\n'),
        "control characters in the rendering of {src:?}"
    );
    Ok(false)
}

fn read_model(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

const GGG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/ggg.rotor");
const BASE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/broken/base.rotor.txt");

/// Words and symbols of the language other than the statement keywords
/// (the parser's `KEYWORDS`, which [`language_tokens`] puts first), and near misses
/// of them.
const OTHER_TOKENS: &[&str] = &[
    "rate",
    "start",
    "at",
    "theta",
    "dtheta",
    "phi",
    "dphi",
    "w",
    "m",
    "L",
    "R",
    "V",
    "Z",
    "x",
    "pi",
    "inf",
    "nan",
    "sin",
    "cos",
    "tan",
    "sqrt",
    "exp",
    "ln",
    "recip0",
    "dot",
    "cross",
    "norm2",
    "norm",
    "dt",
    "transpose",
    "skew",
    "vee",
    "outer",
    "diag",
    "identity",
    "0",
    "1",
    "2",
    "0.5",
    ".5",
    "1e3",
    "1e-3",
    "1e999",
    "1e-999",
    "2x",
    "1.2.3",
    "1e",
    "(",
    ")",
    "[",
    "]",
    ",",
    "=",
    "+",
    "-",
    "*",
    "/",
    "^",
    ".",
    ".x",
    ".y",
    ".z",
    ".w",
    "\"title\"",
    "\"",
    "#",
    "# unit",
    "\n",
    "\n    ",
    " ",
    "\t",
    "\r\n",
    "$",
    "\u{0}",
    "\u{fffd}",
    "\u{1b}[31m",
    "\u{202e}",
    "é",
    "θ",
];

/// The statement keywords, then [`OTHER_TOKENS`].
fn language_tokens() -> Vec<&'static str> {
    KEYWORDS.iter().chain(OTHER_TOKENS).copied().collect()
}

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            prop::sample::select(language_tokens()),
            prop::sample::select(&[" ", "", " "][..]),
        ),
        0..80,
    )
    .prop_map(|ts| ts.into_iter().flat_map(|(t, s)| [t, s]).collect())
}

/// Lines that start with a keyword and go on with token soup: reaches the
/// statement parsers and lowering more often than free soup.
fn statement_soup() -> impl Strategy<Value = String> {
    let line = (
        prop::sample::select(KEYWORDS),
        prop::collection::vec(prop::sample::select(language_tokens()), 0..12),
    )
        .prop_map(|(k, rest)| format!("{k} {}", rest.join(" ")));
    prop::collection::vec(line, 0..20).prop_map(|ls| ls.join("\n"))
}

/// Random expressions over the names a small model declares.
fn expr() -> impl Strategy<Value = String> {
    let leaf = prop::sample::select(
        &[
            "theta", "phi", "dtheta", "dphi", "w", "m", "L", "k", "Z", "X", "a", "b", "pi", "0",
            "1", "2", "0.5", "1e-3", "1e300", "0.0",
        ][..],
    )
    .prop_map(str::to_string);
    leaf.prop_recursive(5, 48, 3, |inner| {
        let ops = prop::sample::select(&["+", "-", "*", "/", "^"][..]);
        let f1 = prop::sample::select(
            &[
                "sin",
                "cos",
                "tan",
                "sqrt",
                "exp",
                "ln",
                "recip0",
                "norm2",
                "norm",
                "dt",
                "transpose",
                "skew",
                "vee",
                "diag",
            ][..],
        );
        let f2 = prop::sample::select(&["dot", "cross", "outer"][..]);
        let comp = prop::sample::select(&["x", "y", "z"][..]);
        prop_oneof![
            (inner.clone(), ops.clone(), inner.clone())
                .prop_map(|(a, o, b)| format!("({a}) {o} ({b})")),
            (inner.clone(), ops, inner.clone()).prop_map(|(a, o, b)| format!("{a}{o}{b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            (f1, inner.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            (f2, inner.clone(), inner.clone()).prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
            (inner.clone(), inner.clone(), inner.clone())
                .prop_map(|(a, b, c)| format!("[{a}, {b}, {c}]")),
            (inner.clone(), comp).prop_map(|(a, c)| format!("({a}).{c}")),
            Just("identity()".to_string()),
        ]
    })
}

/// A small model whose definitions are random expressions: valid and
/// invalid ones, which reach lowering, the checks and the derivation.
fn random_model() -> impl Strategy<Value = String> {
    let kinds = prop::sample::select(
        &[
            "let a",
            "let b",
            "kinetic T",
            "kinetic T2",
            "potential U",
            "potential U2",
            "dissipation D",
            "derived k",
            "report r",
            "force F at",
            "param p",
            "coord q rate dq start",
        ][..],
    );
    let stmt = (kinds, expr(), expr()).prop_map(|(k, e, f)| match k {
        "force F at" => format!("force F at {e} = {f}"),
        "coord q rate dq start" => format!("coord q rate dq start {e}"),
        _ => format!("{k} = {e}"),
    });
    prop::collection::vec(stmt, 1..8).prop_map(|stmts| {
        format!(
            "model \"fuzz\"\nparam m = 2\nparam L = 0.5\nspin w\n\
             coord theta rate dtheta start 0.1\ncoord phi rate dphi\n\
             let X = [1, 0, 0]\nlet Z = [0, 0, 1]\n\
             kinetic T0 = 0.5*m*(dtheta^2 + dphi^2)\n{}\n",
            stmts.join("\n")
        )
    })
}

/// Random scalar expressions of the right kinds (mostly valid).
fn scalar_expr() -> BoxedStrategy<String> {
    let leaf = prop::sample::select(
        &[
            "theta", "phi", "dtheta", "dphi", "w", "m", "L", "pi", "0", "1", "2", "0.5", "1e-3",
            "1e3", "1e300", "1e-300",
        ][..],
    )
    .prop_map(str::to_string);
    leaf.prop_recursive(4, 32, 2, |s| {
        let v = vector_of(s.clone());
        let f1 =
            prop::sample::select(&["sin", "cos", "tan", "sqrt", "exp", "ln", "recip0", "dt"][..]);
        let op = prop::sample::select(&["+", "-", "*", "/", "^"][..]);
        prop_oneof![
            (s.clone(), op, s.clone()).prop_map(|(a, o, b)| format!("({a}){o}({b})")),
            s.clone().prop_map(|a| format!("-{a}")),
            (f1, s.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            (v.clone(), v.clone()).prop_map(|(a, b)| format!("dot({a}, {b})")),
            v.clone().prop_map(|a| format!("norm2({a})")),
            v.clone().prop_map(|a| format!("norm({a})")),
            v.prop_map(|a| format!("({a}).z")),
        ]
    })
    .boxed()
}

/// Vector expressions over scalar expressions `s`.
fn vector_of(s: BoxedStrategy<String>) -> BoxedStrategy<String> {
    let leaf = prop_oneof![
        prop::sample::select(&["X", "Z", "P"][..]).prop_map(str::to_string),
        (s.clone(), s.clone(), s.clone()).prop_map(|(a, b, c)| format!("[{a}, {b}, {c}]")),
    ];
    leaf.prop_recursive(2, 8, 2, move |v| {
        let m = prop_oneof![
            v.clone().prop_map(|a| format!("skew({a})")),
            (v.clone(), v.clone()).prop_map(|(a, b)| format!("outer({a}, {b})")),
            v.clone().prop_map(|a| format!("diag({a})")),
            Just("identity()".to_string()),
        ];
        prop_oneof![
            (v.clone(), v.clone()).prop_map(|(a, b)| format!("{a} + {b}")),
            (v.clone(), v.clone()).prop_map(|(a, b)| format!("{a} - {b}")),
            (s.clone(), v.clone()).prop_map(|(a, b)| format!("({a})*{b}")),
            (v.clone(), s.clone()).prop_map(|(a, b)| format!("{a}/({b})")),
            (v.clone(), v.clone()).prop_map(|(a, b)| format!("cross({a}, {b})")),
            v.clone().prop_map(|a| format!("dt({a})")),
            v.clone().prop_map(|a| format!("-{a}")),
            (m.clone(), v.clone()).prop_map(|(a, b)| format!("({a})*{b}")),
            (m, v).prop_map(|(a, b)| format!("transpose({a})*{b}")),
        ]
    })
    .boxed()
}

/// A small model of well-kinded random terms: most compile, so the checks
/// after lowering and the derivation run on them.
fn typed_model() -> impl Strategy<Value = String> {
    let s = scalar_expr();
    let v = vector_of(s.clone());
    let stmt = prop_oneof![
        s.clone().prop_map(|e| format!("kinetic T = {e}")),
        s.clone().prop_map(|e| format!("potential U = {e}")),
        s.clone().prop_map(|e| format!("dissipation D = {e}")),
        s.clone().prop_map(|e| format!("let s = {e}")),
        v.clone().prop_map(|e| format!("let v = {e}")),
        (v.clone(), v.clone()).prop_map(|(p, f)| format!("force F at {p} = {f}")),
        v.clone().prop_map(|e| format!("report r = {e}")),
        s.prop_map(|e| format!("report r = {e}")),
    ];
    prop::collection::vec(stmt, 1..6).prop_map(|stmts| {
        // Unique names: the i-th statement's name gets suffix i.
        let body: Vec<String> = stmts
            .iter()
            .enumerate()
            .map(|(i, st)| {
                let (head, rest) = st.split_once(" = ").unwrap_or((st, ""));
                let head = match head.split_once(" at ") {
                    Some((h, at)) => format!("{h}{i} at {at}"),
                    None => format!("{head}{i}"),
                };
                format!("{head} = {rest}")
            })
            .collect();
        format!(
            "model \"typed fuzz\"\nparam m = 2\nparam L = 0.5\nspin w\n\
             coord theta rate dtheta start 0.1\ncoord phi rate dphi\n\
             let X = [1, 0, 0]\nlet Z = [0, 0, 1]\n\
             let P = L*[sin(theta)*cos(phi), sin(theta)*sin(phi), -cos(theta)]\n\
             kinetic T_base = 0.5*m*norm2(dt(P))\n{}\n",
            body.join("\n")
        )
    })
}

/// Long repetitions of a fragment inside a statement of a small model:
/// long sums and products, deep brackets, chains of signs, powers and
/// components, many statements. These find stack exhaustion, which no
/// small input reaches.
fn repetitions() -> impl Strategy<Value = String> {
    let around = prop::sample::select(
        &[
            ("(", ")"),
            ("[", ", 0, 0]"),
            ("sin(", ")"),
            ("-", ""),
            ("+", ""),
            ("-+", ""),
            ("2^", ""),
            ("theta + ", ""),
            ("theta - ", ""),
            ("theta * ", ""),
            ("theta / ", ""),
            ("dot(Z, Z)*", ""),
            ("", ".x"),
            ("", "^2"),
            ("(theta + ", ")"),
            ("[[", "]]"),
        ][..],
    );
    let stmt = prop::sample::select(&["potential U", "let a", "kinetic T2", "report r"][..]);
    let lines = prop::sample::select(
        &[
            "let b = theta\n",
            "param p = 1\n",
            "let c = c\n",
            "potential W = theta^2\n",
            "(\n",
            "\n",
        ][..],
    );
    (around, stmt, 0usize..6000, lines, 0usize..2000).prop_map(|((pre, post), st, n, line, k)| {
        format!(
            "spin w\ncoord theta rate dtheta\nparam m = 1\nlet Z = [0, 0, 1]\n\
             kinetic T = 0.5*m*dtheta^2\n{st} = {}theta{}\n{}",
            pre.repeat(n),
            post.repeat(n),
            line.repeat(k)
        )
    })
}

/// One edit of a model file.
#[derive(Debug, Clone)]
enum Mutation {
    DeleteChar(usize),
    InsertChar(usize, char),
    ReplaceChar(usize, char),
    DeleteToken(usize),
    InsertToken(usize, &'static str),
    ReplaceToken(usize, &'static str),
    SwapLines(usize, usize),
    DeleteLine(usize),
    DuplicateLine(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let ch = prop_oneof![
        prop::sample::select(
            &[
                '(', ')', '[', ']', ',', '=', '+', '-', '*', '/', '^', '.', '#', '"', '\n', ' ',
                'a', 'x', '0', '1', 'e', '_', '$', '\0', 'é',
            ][..]
        ),
        any::<char>(),
    ];
    let at = any::<usize>();
    prop_oneof![
        at.prop_map(Mutation::DeleteChar),
        (at, ch.clone()).prop_map(|(i, c)| Mutation::InsertChar(i, c)),
        (at, ch).prop_map(|(i, c)| Mutation::ReplaceChar(i, c)),
        at.prop_map(Mutation::DeleteToken),
        (at, prop::sample::select(language_tokens()))
            .prop_map(|(i, t)| Mutation::InsertToken(i, t)),
        (at, prop::sample::select(language_tokens()))
            .prop_map(|(i, t)| Mutation::ReplaceToken(i, t)),
        (at, at).prop_map(|(i, j)| Mutation::SwapLines(i, j)),
        at.prop_map(Mutation::DeleteLine),
        at.prop_map(Mutation::DuplicateLine),
    ]
}

/// The char boundary at or before `i % (len + 1)`.
fn boundary(s: &str, i: usize) -> usize {
    let mut i = i % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Byte ranges of the "tokens" of `s`: runs of word characters, or single
/// other non-blank characters.
fn tokens(s: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut it = s.char_indices().peekable();
    while let Some((i, c)) = it.next() {
        if c.is_whitespace() {
            continue;
        }
        let mut end = i + c.len_utf8();
        if c.is_alphanumeric() || c == '_' || c == '.' {
            while let Some(&(j, d)) = it.peek() {
                if d.is_alphanumeric() || d == '_' || d == '.' {
                    end = j + d.len_utf8();
                    it.next();
                } else {
                    break;
                }
            }
        }
        out.push((i, end));
    }
    out
}

fn apply(src: &str, m: &Mutation) -> String {
    let mut s = src.to_string();
    match *m {
        Mutation::DeleteChar(i) => {
            let i = boundary(&s, i);
            if i < s.len() {
                s.remove(i);
            }
        }
        Mutation::InsertChar(i, c) => s.insert(boundary(&s, i), c),
        Mutation::ReplaceChar(i, c) => {
            let i = boundary(&s, i);
            if i < s.len() {
                s.remove(i);
            }
            s.insert(i, c);
        }
        Mutation::DeleteToken(i) | Mutation::InsertToken(i, _) | Mutation::ReplaceToken(i, _) => {
            let ts = tokens(&s);
            if ts.is_empty() {
                return s;
            }
            let (a, b) = ts[i % ts.len()];
            match *m {
                Mutation::DeleteToken(_) => s.replace_range(a..b, ""),
                Mutation::InsertToken(_, t) => s.insert_str(a, &format!("{t} ")),
                Mutation::ReplaceToken(_, t) => s.replace_range(a..b, t),
                _ => unreachable!(),
            }
        }
        Mutation::SwapLines(i, _) | Mutation::DeleteLine(i) | Mutation::DuplicateLine(i) => {
            let mut lines: Vec<&str> = src.lines().collect();
            if lines.is_empty() {
                return s;
            }
            let n = lines.len();
            match *m {
                Mutation::SwapLines(_, j) => lines.swap(i % n, j % n),
                Mutation::DeleteLine(_) => {
                    lines.remove(i % n);
                }
                Mutation::DuplicateLine(_) => {
                    let l = lines[i % n];
                    lines.insert(i % n, l);
                }
                _ => unreachable!(),
            }
            s = lines.join("\n");
            s.push('\n');
        }
    }
    s
}

fn mutate(src: &str, ms: &[Mutation]) -> String {
    ms.iter().fold(src.to_string(), |s, m| apply(&s, m))
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        // As `compile_file` reads a file.
        let src = String::from_utf8_lossy(&bytes).into_owned();
        check(&src)?;
    }

    #[test]
    fn arbitrary_strings(src in any::<String>()) {
        check(&src)?;
    }

    #[test]
    fn printable_strings(src in "[ -~\n\t]{0,300}") {
        check(&src)?;
    }

    #[test]
    fn soup_of_tokens(src in token_soup()) {
        check(&src)?;
    }

    #[test]
    fn soup_of_statements(src in statement_soup()) {
        check(&src)?;
    }

    #[test]
    fn random_models(src in random_model()) {
        check(&src)?;
    }

    #[test]
    fn typed_random_models(src in typed_model()) {
        check(&src)?;
    }

    #[test]
    fn mutations_of_the_small_model(ms in prop::collection::vec(mutation(), 1..5)) {
        let src = mutate(&read_model(BASE), &ms);
        check(&src)?;
    }
}

proptest! {
    // Inputs of up to ~60 kB: fewer cases.
    #![proptest_config(ggg_config())]

    #[test]
    fn long_repetitions(src in repetitions()) {
        check(&src)?;
    }
}

proptest! {
    // A mutation of ggg that still compiles costs a full derivation.
    #![proptest_config(ggg_config())]

    #[test]
    fn mutations_of_ggg(ms in prop::collection::vec(mutation(), 1..5)) {
        let src = mutate(&read_model(GGG), &ms);
        check(&src)?;
    }
}

/// The unmutated models compile (the mutation tests start from valid input).
#[test]
fn seeds_compile() {
    for p in [GGG, BASE] {
        let src = read_model(p);
        assert!(check(&src).unwrap(), "{p} does not compile");
    }
}
