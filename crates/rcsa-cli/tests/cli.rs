//! End-to-end tests of the `rcsa` binary: every command on the bundled machines and the starter,
//! a set of broken inputs each with the message it must produce, exit codes, and the files a run
//! writes (CSV, JSON, valid SVG and PNG, the report).

mod common;

use std::path::Path;
use std::process::Output;

use common::{example, rcsa, root, scratch, text};

#[test]
fn schema_prints_the_committed_schema() {
    let o = rcsa(&["schema"], &root());
    assert_eq!(o.status.code(), Some(0));
    let committed = std::fs::read_to_string(root().join("schemas/machine.schema.json")).unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout), committed);
}

#[test]
fn validate_and_plan_the_examples() {
    for name in ["three_axis_column.yaml", "five_axis_trunnion.yaml", "gantry.yaml"] {
        let o = rcsa(&["validate", &example(name)], &root());
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        let t = text(&o);
        assert!(
            t.contains("valid") && t.contains("substructures") && t.contains("positions"),
            "{t}"
        );
        let o = rcsa(&["plan", &example(name)], &root());
        assert_eq!(o.status.code(), Some(0));
        assert!(text(&o).contains("stage 1:"), "{}", text(&o));
        let o = rcsa(&["plan", "--json", &example(name)], &root());
        assert_eq!(o.status.code(), Some(0));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("plan --json is JSON");
        assert!(v.to_string().contains("contacts"), "{v}");
    }
}

/// Broken variants of the three-axis example: (replace, with, message that must appear).
#[test]
fn broken_inputs_exit_2_with_their_message() {
    let tmp = scratch("broken");
    let dir = tmp.path();
    let base = std::fs::read_to_string(example("three_axis_column.yaml")).unwrap();
    let cases: &[(&str, &str, &str)] = &[
        (
            "modal_damping: 0.02",
            "modal_damping: 0.02\ncolour: red",
            "unknown field `colour`",
        ),
        ("- name: saddle", "- name: bed", "duplicate"),
        (
            "{ substructure: table, parent: saddle, axis: x }",
            "{ substructure: table, parent: sadle, axis: x }",
            "did you mean `saddle`",
        ),
        (
            "stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6",
            "stiffness: -187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6",
            "stiffness",
        ),
        (
            "{ stiffness: 4.0e8, damping_ratio: 0.1 }",
            "{ stiffness: 4.0e8, damping_ratio: 1.5 }",
            "damping",
        ),
        (
            "at: [0.0, 0.275, -0.18], tolerance: 0.001",
            "at: [0.0, 0.275, -0.5], tolerance: 0.001",
            "beyond the tolerance",
        ),
        ("stroke: [0.1, 0.6]", "stroke: [0.1, 1.4]", "z_block"),
        ("frequency: { start_hz: 5,", "frequency: { start_hz: -5,", "frequency"),
        // Accepted by the schema, caught once the free column's modes are known.
        (
            "frequency: { start_hz: 5,",
            "frequency: { start_hz: 0,",
            ".yaml:7: frequency.start_hz: the grid starts at 0 Hz, but substructure `column` (substructures[1]) has 6 rigid-body mode(s)",
        ),
        // Caught while meshing, after validation, and still pointed at its line.
        (
            "max: [0.6, 0.8, -0.3] }",
            "max: [0.6, 0.8, 0.0] }",
            ".yaml:16: substructures[0].fe.fixed: the fixed regions hold every node of `bed`: nothing is left to move",
        ),
        // Would exhaust memory while meshing: rejected before.
        (
            "divisions: [6, 7, 2] }",
            "divisions: [6000, 7000, 2000] }",
            "substructures[0].fe: the boxes and beams would make about 2.52e11 DOFs",
        ),
    ];
    for (i, (from, to, message)) in cases.iter().enumerate() {
        assert!(base.contains(from), "case {i}: `{from}` not in the example");
        let path = dir.join(format!("broken_{i}.yaml"));
        std::fs::write(&path, base.replacen(from, to, 1)).unwrap();
        let o = rcsa(&["validate", path.to_str().unwrap()], dir);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "case {i} ({message}): {t}");
        assert!(
            t.contains(message) && t.contains(&format!("broken_{i}.yaml")),
            "case {i}: expected `{message}` in: {t}"
        );
        assert!(!t.contains("panicked"), "case {i}: {t}");
    }
    // Not YAML at all, and a missing file.
    std::fs::write(dir.join("garbage.yaml"), "name: [unclosed\n  - : :").unwrap();
    let o = rcsa(&["validate", "garbage.yaml"], dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("garbage.yaml:"), "{}", text(&o));
    let o = rcsa(&["run", "missing.yaml"], dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("missing.yaml"), "{}", text(&o));
}

#[test]
fn bad_arguments_exit_2() {
    let ex = example("three_axis_column.yaml");
    for (args, message) in [
        (vec!["run", &ex, "--positions", "q=1"], "no axis `q`"),
        (vec!["run", &ex, "--positions", "z=0.9"], "outside its range"),
        (vec!["run", &ex, "--positions", "z=a:b:c"], "not a number"),
        (
            vec!["run", &ex, "--positions", "z=0.2,z=0.3"],
            "axis `z` is given twice",
        ),
        (
            vec!["run", &ex, "--positions", "x=-0.2:0.2:1000,y=-0.2:0.2:1000,z=0.1:0.6:2"],
            "makes 2000000 poses; a sweep takes at most 1000000",
        ),
        (vec!["run", &ex, "--threads", "0"], "--threads 0"),
        (vec!["run", &ex, "--ks=-1"], "--ks"),
        (vec!["verify", &ex, "--tol", "0"], "--tol"),
        (vec!["verify", &ex, "--threads", "0"], "--threads 0"),
        (vec!["frobnicate"], "unrecognized subcommand"),
    ] {
        let o = rcsa(&args, &root());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains(message),
            "{args:?}: expected `{message}` in {}",
            text(&o)
        );
    }
}

fn is_svg(p: &Path) -> bool {
    let s = std::fs::read_to_string(p).unwrap_or_default();
    s.contains("<svg") && s.trim_end().ends_with("</svg>")
}

fn is_png(p: &Path) -> bool {
    let b = std::fs::read(p).unwrap_or_default();
    // Signature, then an IHDR chunk first and IEND last.
    b.len() > 40
        && b.starts_with(b"\x89PNG\r\n\x1a\n")
        && &b[12..16] == b"IHDR"
        && b.ends_with(&[0xae, 0x42, 0x60, 0x82])
}

#[test]
fn init_then_run_writes_every_file() {
    let tmp = scratch("init");
    let dir = tmp.path();
    let o = rcsa(&["init", "."], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let again = rcsa(&["init", "."], dir);
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again).contains("not overwriting"));
    let o = rcsa(&["validate", "machine.yaml"], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // A file where a directory should go is bad input, named, before anything is built.
    std::fs::write(dir.join("taken"), "a file").unwrap();
    for args in [&["run", "machine.yaml", "--out", "taken"][..], &["init", "taken"]] {
        let o = rcsa(args, dir);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("taken: a file of that name exists"),
            "{args:?}: {}",
            text(&o)
        );
    }
    assert_eq!(std::fs::read_to_string(dir.join("taken")).unwrap(), "a file");
    let o = rcsa(&["run", "machine.yaml", "--out", "result"], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("over z from 0.1 to 0.7") && t.contains("dynamic stiffness"),
        "{t}"
    );
    let out = dir.join("result");
    // CSV: header plus poses × lines × directions² rows.
    let csv = std::fs::read_to_string(out.join("tool_point.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next().unwrap(),
        "z,frequency_hz,response,excitation,re,im,magnitude,phase_deg"
    );
    assert_eq!(rows.count(), 5 * 300 * 4);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(summary["positions"], 5);
    assert!(summary["inputs_hash"].as_str().unwrap().starts_with("fnv1a64:"));
    assert!(summary["plan"].is_object() || summary["plan"].is_array());
    assert!(summary["timings_s"]["sweep"].as_f64().unwrap() >= 0.0);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("b_lim (mm)") && report.contains("## tool_point xx"),
        "{report}"
    );
    for d in ["xx", "yy"] {
        for kind in ["bode", "map_z", "trend_z"] {
            let stem = out.join(format!("tool_point_{d}_{kind}"));
            assert!(is_svg(&stem.with_extension("svg")), "{} is not SVG", stem.display());
            assert!(is_png(&stem.with_extension("png")), "{} is not PNG", stem.display());
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");

    // verify: (a) holds to round-off; (b) passes a loose tolerance and fails a tight one.
    let o = rcsa(
        &[
            "verify",
            "machine.yaml",
            "--positions",
            "z=0.1:0.7:2",
            "--lines",
            "4",
            "--tol",
            "10",
        ],
        dir,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("(a)") && t.contains("(b)") && t.contains("verification passed"),
        "{t}"
    );
    // (a) names each pose's least well conditioned interface: an estimate in (0, 1].
    let rconds: Vec<f64> = t
        .lines()
        .filter_map(|l| l.split("worst interface rcond ").nth(1))
        .map(|rest| rest.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(rconds.len(), 2, "one figure per pose: {t}");
    assert!(rconds.iter().all(|&r| r > 0.0 && r <= 1.0), "{rconds:?}");
    let o = rcsa(
        &[
            "verify",
            "machine.yaml",
            "--positions",
            "z=0.4",
            "--lines",
            "4",
            "--tol",
            "1e-9",
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("FAILED"));
}

/// `rcsa run` of the three-axis example at two poses into `out`, quietly, with `extra` flags.
fn run_two_poses(out: &Path, extra: &[&str]) -> Output {
    let ex = example("three_axis_column.yaml");
    let mut args = vec![
        "run",
        &ex,
        "--out",
        out.to_str().unwrap(),
        "--positions",
        "z=0.1:0.6:2,x=0",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    rcsa(&args, &root())
}

/// The header and the rows, split at commas, of `conditioning.csv` in `dir`.
fn conditioning_rows(dir: &Path) -> (String, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(dir.join("conditioning.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap().to_string();
    (
        header,
        lines.map(|r| r.split(',').map(String::from).collect()).collect(),
    )
}

#[test]
fn run_the_three_axis_example_with_positions_override() {
    let tmp = scratch("three");
    let dir = tmp.path();
    let o = run_two_poses(dir, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(o.stdout.is_empty(), "--quiet printed: {}", text(&o));
    for f in [
        "tool_point.csv",
        "tool_workpiece.csv",
        "run.json",
        "report.md",
        "tool_point_xx_bode.svg",
        "tool_point_zz_map_z.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(summary["positions"], 2);
    // Interface conditioning: a row per pose and stage, the summary's worst per stage the
    // smallest of its rows, and the report's section.
    let stages = summary["plan"]["stages"].as_array().unwrap().len();
    let (header, rows) = conditioning_rows(dir);
    assert_eq!(header, "x,y,z,stage,contacts,min_rcond,at_hz");
    assert_eq!(rows.len(), 2 * stages);
    let worst = summary["interface_conditioning"]["stages"].as_array().unwrap();
    assert_eq!(worst.len(), stages);
    for (s, w) in worst.iter().enumerate() {
        assert_eq!(w["stage"], s + 1);
        let names: Vec<&str> = summary["plan"]["stages"][s]["contact_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        let stage_rows: Vec<&Vec<String>> = rows.iter().filter(|r| r[3] == (s + 1).to_string()).collect();
        assert!(stage_rows.iter().all(|r| r[4] == names.join("; ")), "stage {}", s + 1);
        let smallest = stage_rows
            .iter()
            .map(|r| r[5].parse::<f64>().unwrap())
            .fold(f64::INFINITY, f64::min);
        let reported = w["worst_rcond"].as_f64().unwrap();
        assert!(smallest > 0.0 && smallest <= 1.0, "{smallest}");
        // The CSV prints all of a double's digits (`{:e}`), so the two are the same number.
        assert_eq!(reported, smallest, "stage {}", s + 1);
        assert!(w["pose"]["z"].is_number() && w["at_hz"].as_f64().unwrap() > 0.0, "{w}");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("## Interface conditioning")
            && report.contains("estimate (`hager-higham`)")
            && report.contains("interface of stage 1 (contacts "),
        "{report}"
    );
    assert_eq!(summary["interface_conditioning"]["estimate"], "hager-higham");

    // The first-probe estimate: the same receptances, and no stage's figure below the default's.
    let tmp_fp = scratch("three-first-probe");
    let fp = tmp_fp.path();
    let o = run_two_poses(fp, &["--condition-estimate", "first-probe"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(
        std::fs::read(fp.join("tool_point.csv")).unwrap(),
        std::fs::read(dir.join("tool_point.csv")).unwrap()
    );
    let (_, fp_rows) = conditioning_rows(fp);
    assert_eq!(fp_rows.len(), rows.len());
    for (a, b) in rows.iter().zip(&fp_rows) {
        assert_eq!(a[..5], b[..5], "same pose and stage");
        assert!(
            b[5].parse::<f64>().unwrap() >= a[5].parse::<f64>().unwrap(),
            "{a:?} vs {b:?}"
        );
    }
    let fp_summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fp.join("run.json")).unwrap()).unwrap();
    assert_eq!(fp_summary["interface_conditioning"]["estimate"], "first-probe");
    let o = rcsa(
        &[
            "run",
            &example("three_axis_column.yaml"),
            "--condition-estimate",
            "exact",
        ],
        &root(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("first-probe"), "{}", text(&o));
}

/// `rcsa inspect --json` on every real UFF sample gives what the independent reader found
/// (`../shared/data/uff/expected.json`), and a file that is not UFF exits 2 naming it.
#[test]
fn inspect_matches_the_independent_reader_on_the_samples() {
    let Some(dir) = common::shared_uff() else { return };
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    // Equal as JSON, numbers to the ~6 digits the independent reader printed.
    fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value::*;
        match (a, b) {
            (Number(x), Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                (x - y).abs() <= 1e-5 * y.abs().max(1e-12) || (x - y).abs() <= 1e-12
            }
            (Array(x), Array(y)) => x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q)),
            (Object(x), Object(y)) => y.iter().all(|(k, v)| x.get(k).is_some_and(|u| same(u, v))),
            _ => a == b,
        }
    }
    for (name, want) in expected.as_object().unwrap() {
        let o = rcsa(&["inspect", "--json", dir.join(name).to_str().unwrap()], &root());
        assert_eq!(o.status.code(), Some(0), "{name}: {}", text(&o));
        let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(same(&got, want), "{name}:\n got {got}\nwant {want}");
        let o = rcsa(&["inspect", dir.join(name).to_str().unwrap()], &root());
        assert_eq!(o.status.code(), Some(0));
        assert!(text(&o).contains("datasets"), "{}", text(&o));
        if name == "dataset_milestone_in_header.uff" {
            // The abscissa step as the file gives it, not x₁ − x₀'s 0.000019531199999999997.
            assert!(
                text(&o).contains("from 0.0000111858 step 0.0000195312,"),
                "{}",
                text(&o)
            );
        }
    }
    let tmp_scratch = scratch("inspect");
    let scratch = tmp_scratch.path();
    std::fs::write(scratch.join("notes.uff"), "just some text\n").unwrap();
    let o = rcsa(&["inspect", "notes.uff"], scratch);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("notes.uff") && text(&o).contains("no UFF dataset"),
        "{}",
        text(&o)
    );
}

/// The band errors of `rcsa verify`'s check (b) at the tool point, every figure of its rows.
fn truncation_errors(out: &str) -> Vec<f64> {
    check_b_rows(out)
        .into_iter()
        .filter(|(line, ..)| line.contains("tool_point"))
        .flat_map(|(_, errors, _)| errors)
        .collect()
}

/// The (b) rows of `rcsa verify` output: each row's line, band errors and whether it passed.
fn check_b_rows(out: &str) -> Vec<(&str, Vec<f64>, bool)> {
    out.lines()
        .skip_while(|l| !l.starts_with("(b)"))
        // Rows are indented; the closing "verification FAILED" is not.
        .filter(|l| l.starts_with("  ") && (l.trim_end().ends_with(" ok") || l.trim_end().ends_with("FAILED")))
        .map(|l| {
            let errors = l
                .split_whitespace()
                .filter_map(|w| w.parse::<f64>().ok().filter(|_| w.contains('e')))
                .collect();
            (l, errors, l.trim_end().ends_with(" ok"))
        })
        .collect()
}

/// Every bundled machine passes `rcsa verify` as shipped, at its default poses (every axis at its
/// minimum, middle and maximum) and lines: (a) to round-off and (b), the truncation error per
/// output, direction and band, within the default limit of 0.5, because each substructure adds
/// the residual flexibility of the modes it leaves out. Without that residual the three-axis
/// machine fails (b) at the corner where it is largest.
#[test]
fn bundled_machines_pass_verify_at_their_defaults() {
    let dir = root();
    // Measured worst (b) errors: 1.2e-2, 1.0e-2, 4.7e-2.
    for (file, worst_allowed) in [
        ("three_axis_column.yaml", 0.05),
        ("gantry.yaml", 0.05),
        ("five_axis_trunnion.yaml", 0.1),
    ] {
        let path = example(file);
        let o = rcsa(&["verify", &path], &dir);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{file}: {t}");
        assert!(t.contains("(residual flexibility left out here"), "{file}: {t}");
        let rows = check_b_rows(&t);
        // 3 poses × 2 outputs (the tool point and the tool relative to the workpiece) × 3
        // directions, 3 bands each.
        assert_eq!(rows.len(), 18, "{file}: {t}");
        assert!(rows.iter().all(|(_, e, ok)| e.len() == 3 && *ok), "{file}: {t}");
        let worst = rows.iter().flat_map(|(_, e, _)| e).copied().fold(0.0, f64::max);
        assert!(worst < worst_allowed, "{file}: worst (b) error {worst:e}\n{t}");
    }
    let tmp = scratch("bundled-plain");
    let plain = std::fs::read_to_string(example("three_axis_column.yaml"))
        .unwrap()
        .replace(", residual: true }", " }");
    std::fs::write(tmp.path().join("plain.yaml"), plain).unwrap();
    let o = rcsa(
        &["verify", "plain.yaml", "--positions", "x=-0.2,y=-0.2,z=0.1"],
        tmp.path(),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    // Measured: the tool point's y error in the middle band is 1.32.
    let failed: Vec<_> = check_b_rows(&t).into_iter().filter(|(_, _, ok)| !ok).collect();
    assert!(!failed.is_empty() && failed.iter().all(|(_, e, _)| e[1] > 1.0), "{t}");
}

/// `verify --json` prints one JSON document and nothing else, with the table's figures (the
/// table rounds them to three digits) and the table's verdicts, and exits as the table does:
/// the gantry at four lines passes; the three-axis machine without its residual flexibility
/// fails (b) at the corner.
#[test]
fn verify_json_carries_the_tables_figures_and_verdicts() {
    let tmp = scratch("verify-json");
    let plain = std::fs::read_to_string(example("three_axis_column.yaml"))
        .unwrap()
        .replace(", residual: true }", " }");
    std::fs::write(tmp.path().join("plain.yaml"), plain).unwrap();
    let gantry = example("gantry.yaml");
    for (args, code) in [
        (vec!["verify", gantry.as_str(), "--lines", "4"], 0),
        (vec!["verify", "plain.yaml", "--positions", "x=-0.2,y=-0.2,z=0.1"], 1),
    ] {
        let table = rcsa(&args, tmp.path());
        let o = rcsa(&[&args[..], &["--json"]].concat(), tmp.path());
        let (t, j) = (text(&table), String::from_utf8_lossy(&o.stdout).to_string());
        assert_eq!(
            (table.status.code(), o.status.code()),
            (Some(code), Some(code)),
            "{t}\n{j}"
        );
        // Standard error carries the machine's warnings only (its floating feed directions).
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(stderr.lines().all(|l| l.starts_with("warning: ")), "{}", text(&o));
        let v: serde_json::Value = serde_json::from_str(&j).expect("verify --json is one JSON document");
        assert_eq!(v["format"], "rcsa-verify-1");
        assert_eq!(v["passed"], code == 0);
        // (a): one entry per table row, same figure and verdict.
        let table_a: Vec<&str> = t.lines().filter(|l| l.contains("worst relative difference")).collect();
        let json_a = v["round_off"]["poses"].as_array().unwrap();
        assert_eq!(json_a.len(), table_a.len(), "{j}");
        for (row, entry) in table_a.iter().zip(json_a) {
            let worst = entry["worst"].as_f64().unwrap();
            assert!(row.contains(&format!("difference {worst:.2e}")), "{row} vs {entry}");
            assert!(
                row.trim_end().ends_with(entry["verdict"].as_str().unwrap()),
                "{row} vs {entry}"
            );
            let rcond = entry["worst_interface"]["rcond"].as_f64().unwrap();
            assert!(row.contains(&format!("rcond {rcond:.2e}")), "{row} vs {entry}");
        }
        // (b): the same rows in the same order, each band's error to the table's digits.
        let table_b = check_b_rows(&t);
        let json_b = v["truncation"]["rows"].as_array().unwrap();
        assert_eq!(json_b.len(), table_b.len(), "{j}");
        assert!(!json_b.is_empty());
        for ((row, errors, ok), entry) in table_b.iter().zip(json_b) {
            assert_eq!(entry["ok"].as_bool(), Some(*ok), "{row} vs {entry}");
            let output = entry["output"].as_str().unwrap();
            let direction = entry["direction"].as_str().unwrap();
            assert!(
                row.contains(&format!(" {output} ")) && row.contains(&format!(" {direction} ")),
                "{row}"
            );
            let exact: Vec<f64> = entry["errors"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e.as_f64().unwrap())
                .collect();
            assert_eq!(exact.len(), errors.len());
            for (e, printed) in exact.iter().zip(errors) {
                assert_eq!(format!("{e:.2e}").parse::<f64>().unwrap(), *printed, "{row} vs {entry}");
            }
        }
        assert_eq!(v["truncation"]["bands_hz"].as_array().map(|b| b.len()), Some(3), "{j}");
    }
}

/// The starter keeps its modes up to 5 kHz with `residual: true`: check (a) couples the retained
/// modes alone (the modal-coordinate assembly has no residual) and passes to round-off, and
/// check (b) shows the residual's gain over the same file without it.
#[test]
fn verify_with_residual_flexibility() {
    let tmp = scratch("residual");
    let dir = tmp.path();
    assert_eq!(rcsa(&["init", "."], dir).status.code(), Some(0));
    let starter = std::fs::read_to_string(dir.join("machine.yaml")).unwrap();
    assert_eq!(starter.matches(", residual: true }").count(), 2);
    let v = rcsa(&["validate", "machine.yaml"], dir);
    assert!(
        text(&v).contains("column (396 DOFs, 18 modes + residual at 132 DOFs)"),
        "{}",
        text(&v)
    );
    std::fs::write(dir.join("plain.yaml"), starter.replace(", residual: true", "")).unwrap();
    let args = |f: &'static str| ["verify", f, "--positions", "z=0.1:0.7:2", "--lines", "6"];
    let with = rcsa(&args("machine.yaml"), dir);
    let t = text(&with);
    assert_eq!(with.status.code(), Some(0), "{t}");
    // The reference's lines are solved in parallel; one thread gives the same figures.
    let one_thread = rcsa(&[&args("machine.yaml")[..], &["--threads", "1"]].concat(), dir);
    assert_eq!(text(&one_thread), t);
    assert!(t.contains("(residual flexibility left out here"), "{t}");
    let plain = rcsa(&args("plain.yaml"), dir);
    let p = text(&plain);
    // Without the residual, (b) may fail its limit (0.65 in the top band here): exit 1.
    assert!(matches!(plain.status.code(), Some(0 | 1)), "{p}");
    assert!(!p.contains("residual flexibility left out"), "{p}");
    let (e_with, e_plain) = (truncation_errors(&t), truncation_errors(&p));
    // 2 poses × 2 directions × 3 bands.
    assert_eq!((e_with.len(), e_plain.len()), (12, 12), "{t}\n{p}");
    let worst = |e: &[f64]| e.iter().copied().fold(0.0, f64::max);
    // Measured: 3.9e-2 with the residual, 0.65 without, both in the top band (the dropped
    // modes' dynamic share, which the residual does not hold, grows with frequency).
    assert!(
        worst(&e_with) < 0.1 && worst(&e_plain) > 10.0 * worst(&e_with),
        "{t}\n{p}"
    );
}

/// A column meshed for the sparse eigensolver, with residual flexibility: `validate` reports the
/// residual, check (a) runs, and check (b) runs too, its reference damping the column's
/// computed modes (a low-rank term around the sparse LU) and saying so.
#[test]
fn verify_runs_check_b_on_a_sparse_solved_mesh() {
    let tmp = scratch("sparse");
    let dir = tmp.path();
    let machine = std::fs::read_to_string(example("three_axis_column.yaml")).unwrap();
    let coarse = "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000, residual: true }";
    assert!(
        machine.contains(coarse),
        "the example's column changed; update this test"
    );
    let fine = machine.replace(
        coarse,
        "divisions: [4, 2, 24] }\n    modes: { up_to_hz: 6000, residual: true }",
    );
    std::fs::write(dir.join("fine.yaml"), fine).unwrap();
    let v = rcsa(&["validate", "fine.yaml"], dir);
    assert!(
        text(&v).contains("column (1125 DOFs, 59 modes + residual at 189 DOFs)"),
        "{}",
        text(&v)
    );
    let o = rcsa(
        &[
            "verify",
            "fine.yaml",
            "--positions",
            "x=0,y=0,z=0.1:0.6:2",
            "--lines",
            "6",
        ],
        dir,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("(residual flexibility left out here"), "{t}");
    assert!(
        t.contains(
            "(`column`: the reference damps the 59 computed modes of 1125 DOFs, up to 5943 Hz; the higher \
             modes are undamped)"
        ),
        "{t}"
    );
    // Two poses × two outputs × three directions, each within the default limit (measured: at
    // most 0.38, tool_workpiece z in the top band).
    let rows: Vec<&str> = t
        .lines()
        .filter(|l| l.trim_start().starts_with("x = 0, y = 0"))
        .collect();
    assert_eq!(rows.iter().filter(|l| l.ends_with(" ok")).count(), 2 + 12, "{t}");
    assert!(t.contains("verification passed"), "{t}");
}

#[test]
fn run_writes_uff58_that_reads_back() {
    let tmp = scratch("uffout");
    let dir = tmp.path();
    assert_eq!(rcsa(&["init", "."], dir).status.code(), Some(0));
    let o = rcsa(
        &[
            "run",
            "machine.yaml",
            "--out",
            "r",
            "--positions",
            "z=0.1:0.7:2",
            "--uff",
            "--quiet",
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let first = dir.join("r/uff/tool_point_pose00000.uff");
    let o = rcsa(&["inspect", "--json", first.to_str().unwrap()], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let sets: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // x, y response × x, y reference; 300 lines each, FRF type.
    assert_eq!(sets.as_array().unwrap().len(), 4);
    for s in sets.as_array().unwrap() {
        assert_eq!(s["type"], 58);
        assert_eq!(s["func_type"], 4);
        assert_eq!(s["points"], 300);
    }
    assert!(dir.join("r/uff/tool_point_pose00001.uff").is_file());
}

/// `rcsa run` (small sweep, `--receptances auto`): a NumPy file per output, complex128
/// `(poses, lines, n, n)` in C order, whose values equal the CSV's.
#[test]
fn run_writes_npy_matching_the_csv() {
    let tmp = scratch("npy");
    let dir = tmp.path();
    assert_eq!(rcsa(&["init", "."], dir).status.code(), Some(0));
    let o = rcsa(
        &[
            "run",
            "machine.yaml",
            "--out",
            "r",
            "--positions",
            "z=0.1:0.7:3",
            "--quiet",
        ],
        dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let b = std::fs::read(dir.join("r/tool_point.npy")).unwrap();
    assert!(b.starts_with(b"\x93NUMPY"), "not an npy file");
    let header_len = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = String::from_utf8_lossy(&b[10..10 + header_len]);
    assert!(
        header.contains("'descr': '<c16'") && header.contains("'fortran_order': False"),
        "{header}"
    );
    assert!(header.contains("(3, 300, 2, 2"), "{header}");
    let data = &b[10 + header_len..];
    assert_eq!(data.len(), 3 * 300 * 2 * 2 * 16);
    let value = |k: usize| {
        let f = |o: usize| f64::from_le_bytes(data[16 * k + o..16 * k + o + 8].try_into().unwrap());
        (f(0), f(8))
    };
    // CSV rows are in the same order: pose, line, response, excitation.
    let csv = std::fs::read_to_string(dir.join("r/tool_point.csv")).unwrap();
    for (k, row) in csv.lines().skip(1).enumerate().step_by(97) {
        let cols: Vec<&str> = row.split(',').collect();
        let (re, im): (f64, f64) = (cols[4].parse().unwrap(), cols[5].parse().unwrap());
        let (a, bb) = value(k);
        assert!(a == re && bb == im, "row {k}: npy ({a}, {bb}) vs csv ({re}, {im})");
    }
}

/// A sweep whose receptance CSV would pass `--csv-limit` writes the `.npy` arrays only (and
/// says so), and `summary.csv` always: one row per pose and output direction whose dynamic
/// stiffness is 1/max|G| of that pose's diagonal in the `.npy`. `--receptances none` writes
/// neither array; a negative limit is bad input.
#[test]
fn big_sweeps_write_arrays_and_a_summary_not_csv() {
    let tmp = scratch("compact");
    let dir = tmp.path();
    assert_eq!(rcsa(&["init", "."], dir).status.code(), Some(0));
    let run = |out: &str, extra: &[&str]| {
        let mut a = vec!["run", "machine.yaml", "--out", out, "--positions", "z=0.1:0.7:4"];
        a.extend(extra);
        rcsa(&a, dir)
    };
    // 4 poses × 300 lines × 4 pairs × about 100 bytes: about 0.5 MB of CSV.
    let o = run("r", &["--csv-limit", "0.1"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("(over --csv-limit 0.1 MB): writing the .npy arrays only"),
        "{}",
        text(&o)
    );
    assert!(!dir.join("r/tool_point.csv").exists(), "CSV written over the limit");
    let b = std::fs::read(dir.join("r/tool_point.npy")).unwrap();
    let header_len = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert!(String::from_utf8_lossy(&b[10..10 + header_len]).contains("(4, 300, 2, 2"));
    let data = &b[10 + header_len..];
    let at = |k: usize| {
        let f = |o: usize| f64::from_le_bytes(data[16 * k + o..16 * k + o + 8].try_into().unwrap());
        f(0).hypot(f(8))
    };
    let summary = std::fs::read_to_string(dir.join("r/summary.csv")).unwrap();
    let mut rows = summary.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name} in {header:?}"))
    };
    let rows: Vec<Vec<&str>> = rows.map(|r| r.split(',').collect()).collect();
    let tool: Vec<&Vec<&str>> = rows.iter().filter(|r| r[col("output")] == "tool_point").collect();
    assert_eq!(tool.len(), 4 * 2, "one row per pose and direction");
    for (k, r) in tool.iter().enumerate() {
        let (pose, d) = (k / 2, k % 2);
        // The pose's diagonal entry (d, d) on every line: entries pose·300·4 + line·4 + 3d.
        let max = (0..300).map(|f| at(pose * 1200 + f * 4 + 3 * d)).fold(0.0f64, f64::max);
        let stiffness: f64 = r[col("dynamic_stiffness_n_per_um")].parse().unwrap();
        assert!(
            (stiffness - 1e-6 / max).abs() <= 1e-12 * stiffness,
            "row {k}: {stiffness} N/µm vs 1/max|G| = {}",
            1e-6 / max
        );
    }
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("r/run.json")).unwrap()).unwrap();
    assert_eq!(json["outputs"][0]["receptances"], serde_json::json!(["tool_point.npy"]));
    let o = run("n", &["--receptances", "none", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        dir.join("n/summary.csv").is_file()
            && !dir.join("n/tool_point.npy").exists()
            && !dir.join("n/tool_point.csv").exists()
    );
    let o = run("bad", &["--csv-limit", "-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--csv-limit -1"), "{}", text(&o));
}

/// `inspect` on a CSV of FRFs: DOFs, grid and how many entries were measured; a bad CSV is
/// bad input (exit 2) naming the file and line.
#[test]
fn inspect_summarises_an_frf_csv() {
    let tmp = scratch("inspect-csv");
    let dir = tmp.path();
    let mut csv = String::from("frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im\n");
    for (r, rd, f, fd) in [(1, "ux", 1, "ux"), (2, "uz", 1, "ux"), (2, "uz", 2, "uz")] {
        for hz in [10.0, 20.0, 30.0] {
            csv.push_str(&format!("{hz},{r},{rd},{f},{fd},1e-6,-2e-7\n"));
        }
    }
    std::fs::write(dir.join("frfs.csv"), &csv).unwrap();
    let o = rcsa(&["inspect", "--json", "frfs.csv"], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["dofs"], serde_json::json!(["1:ux", "2:uz"]));
    assert_eq!(
        (v["lines"].as_u64(), v["pairs_measured"].as_u64(), v["direct"].as_u64()),
        (Some(3), Some(4), Some(2))
    );
    let o = rcsa(&["inspect", "frfs.csv"], dir);
    assert!(
        text(&o).contains("2 DOFs (1:ux 2:uz), 3 lines 10.000–30.000 Hz, 4 of 4 entries"),
        "{}",
        text(&o)
    );
    std::fs::write(dir.join("bad.csv"), csv.replace("1e-6", "x")).unwrap();
    let o = rcsa(&["inspect", "bad.csv"], dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("bad.csv") && text(&o).contains("line 2"),
        "{}",
        text(&o)
    );
}
