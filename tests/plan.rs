//! `quintet plan` as users run it: the embedded recipe's cost from the model, and a measured
//! frame replacing the model.

use std::process::Command;

fn plan(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_quintet")).arg("plan").args(args).output().unwrap();
    assert!(output.status.success(), "plan failed:\n{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout).unwrap()
}

/// The number after `prefix` in `text`.
fn number_after(text: &str, prefix: &str) -> f64 {
    let rest = &text[text.find(prefix).unwrap_or_else(|| panic!("no {prefix:?} in\n{text}")) + prefix.len()..];
    rest.split_whitespace().next().unwrap().parse().unwrap_or_else(|e| panic!("{prefix:?}: {e} in\n{text}"))
}

#[test]
fn the_quick_recipe_costs_what_it_was_measured_to() {
    let text = plan(&[]);
    assert!(text.contains("9 variants, 45 frames at 320×195, 16 spp"), "{text}");
    // docs/benchmarks.md, G1: 367.9 core-s for the 45 frames, 8.2 a frame.
    let per_frame = number_after(&text, "per frame   ");
    assert!((per_frame - 8.2).abs() < 0.5, "{per_frame} core-s a frame:\n{text}");
    let (colour, rest) = (number_after(&text, "colour "), number_after(&text, "rest "));
    assert!((colour + rest - per_frame).abs() < 0.11, "{text}");
    assert!(text.contains("ZIP 49 % of raw"), "{text}");
}

#[test]
fn a_measured_frame_replaces_the_model() {
    let text = plan(&["--frame-core-seconds", "36", "--tasks", "3", "--cpus-per-task", "2"]);
    assert!(text.contains("36.0 core-s (measured, --frame-core-seconds)"), "{text}");
    // 45 frames × 36 core-s = 0.45 core-hours.
    assert!(text.contains("0.450 core-hours"), "{text}");
    assert!(text.contains("3 tasks × 2 cores"), "{text}");
}
