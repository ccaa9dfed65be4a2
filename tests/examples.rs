//! Every numbered example runs and prints the figure its header states. `cargo test` builds the
//! examples beside the test binaries (`target/<profile>/examples/`); each runs in a fresh
//! directory so that its `out/` files land there.

use std::path::PathBuf;
use std::process::Command;

/// The example's binary, built by the same `cargo test`.
fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // target/<profile>/deps/examples-<hash> → target/<profile>/examples/<name>
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let bin = dir.join("examples").join(name);
    assert!(
        bin.exists(),
        "{} is missing: `cargo test` builds the examples (a `--test` filter does not; run \
         `cargo build --release --examples` first)",
        bin.display()
    );
    bin
}

/// Runs the example in a directory of its own and returns the numbers of its `figure:` line.
fn figure(name: &str) -> Vec<f64> {
    let dir = std::env::temp_dir().join(format!("rcsa-example-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(binary(name)).current_dir(&dir).output().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{name} failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .rfind(|l| l.starts_with("figure: "))
        .unwrap_or_else(|| panic!("{name} printed no `figure:` line:\n{stdout}"));
    eprintln!("{name}: {line}");
    line.split([' ', ',', '(', ')'])
        .filter_map(|w| w.trim_end_matches("Hz").parse::<f64>().ok())
        .collect()
}

#[test]
fn example_01_fbs_equals_the_full_order_solve() {
    // "full basis vs direct A, 6 kHz + residual vs direct B": numbers A, 6, B.
    let v = figure("01_spindle_on_column");
    let (full, residual) = (v[0], v[2]);
    assert!(full < 1e-8, "full basis vs direct {full:.1e}");
    assert!(
        (1e-5..1e-3).contains(&residual),
        "6 kHz + residual vs direct {residual:.1e}"
    );
}

#[test]
fn example_02_the_tool_point_peak_moves_with_the_head() {
    // "yy peak A Hz at pose 0, B Hz at pose 26": numbers A, 0, B, 26.
    let v = figure("02_machine_sweep");
    assert_eq!((v[1], v[3]), (0.0, 26.0), "{v:?}");
    assert!((v[0] - 224.7).abs() <= 3.0 && (v[2] - 272.6).abs() <= 3.0, "{v:?}");
}

#[test]
fn example_03_extending_the_quill_lowers_the_tool_mode() {
    // "x peak A Hz at w = 0.00 m, B Hz at w = 0.30 m": numbers A, 0, B, 0.3; 5 Hz lines.
    let v = figure("03_boring_mill_api");
    assert_eq!((v[1], v[3]), (0.0, 0.3), "{v:?}");
    assert!((v[0] - 215.0).abs() <= 5.0 && (v[2] - 145.0).abs() <= 5.0, "{v:?}");
}

#[test]
fn example_04_an_frf_head_couples_like_the_fe_head() {
    let v = figure("04_frf_substructure");
    assert!(v.len() == 2 && v.iter().all(|&w| w < 1e-9), "{v:?}");
}
