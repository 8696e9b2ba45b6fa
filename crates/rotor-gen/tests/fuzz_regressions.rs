//! Minimal inputs of the crashes and defects the fuzzer (`fuzz.rs`) found,
//! kept so they stay fixed. Each runs on a 2 MiB thread, the stack of a
//! test thread, where the stack overflows were found.

use std::panic::{AssertUnwindSafe, catch_unwind};

/// Compile on a 2 MiB thread; check the fuzz property; return the codes.
fn codes(src: String) -> Vec<&'static str> {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(|| {
                rotor_gen::compile_str("regression", "regression.rotor", &src)
            }))
            .expect("compile_str panicked");
            let Err(e) = r else { return Vec::new() };
            for d in &e.diags {
                for (s, _) in std::iter::once(&d.primary).chain(&d.secondary) {
                    assert!(s.start <= s.end && s.end <= src.len(), "span {s:?}");
                    assert!(src.is_char_boundary(s.start) && src.is_char_boundary(s.end));
                }
            }
            let text = e.render();
            assert!(
                !text.chars().any(|c| c.is_control() && c != '\n'),
                "control character in:\n{text:?}"
            );
            let mut c: Vec<&'static str> = e.diags.iter().map(|d| d.code).collect();
            c.sort_unstable();
            c.dedup();
            c
        })
        .expect("spawn")
        .join()
        .expect("no stack overflow")
}

fn model(potential: &str) -> String {
    format!(
        "spin w\ncoord theta rate dtheta\nparam m = 1\nlet Z = [0, 0, 1]\n\
         kinetic T = 0.5*m*dtheta^2\npotential U = {potential}\n"
    )
}

// Stack overflows (the process aborted): each construct repeated about
// 2960 times was enough on a 2 MiB stack. Found by `long_repetitions`.

#[test]
fn sum_of_3000_terms() {
    let src = model(&format!("{}theta", "theta + ".repeat(3000)));
    assert_eq!(codes(src), Vec::<&str>::new());
}

#[test]
fn product_of_3000_factors() {
    let src = model(&format!("{}theta", "theta * ".repeat(3000)));
    assert_eq!(codes(src), ["E0005"]);
}

#[test]
fn minus_3000_times() {
    let src = model(&format!("{}theta^2", "-".repeat(3000)));
    assert_eq!(codes(src), Vec::<&str>::new());
}

#[test]
fn power_tower_of_3000() {
    let src = model(&format!("{}theta", "2^".repeat(3000)));
    assert_eq!(codes(src), ["E0005"]);
}

#[test]
fn component_3000_times() {
    let src = model(&format!("[theta, 0, 0]{}", ".x".repeat(3000)));
    assert_eq!(codes(src), ["E0005"]);
}

// Raw control characters reached the terminal in rendered snippets (a NUL,
// other C0 controls, an escape sequence). Found by `arbitrary_bytes`,
// `soup_of_tokens` and `soup_of_statements`.

#[test]
fn control_character_alone() {
    // Nothing else in the file: no coordinates either.
    assert_eq!(codes("\u{1}".to_string()), ["E0001", "E0108"]);
}

#[test]
fn nul_byte() {
    assert_eq!(codes("\0 ".to_string()), ["E0007"]);
    assert_eq!(codes("model \0 model".to_string()), ["E0007"]);
}

#[test]
fn control_character_in_the_model_line() {
    let src = "model \"One cylinder\"\u{e}\n".to_string() + &model("theta^2");
    assert_eq!(codes(src), ["E0001"]);
}

#[test]
fn escape_sequence_and_bidi_override() {
    let src = model("theta^2 \u{1b}[31m \u{202e}");
    assert_eq!(codes(src), ["E0001"]);
}
