//! Inputs that once panicked, ran away with memory or time, or gave a figure without meaning:
//! each must now end with a clear error (exit 2) naming the culprit, or run with a warning that
//! names it. One test per kind of input; every message checked.

mod common;

use std::path::Path;
use std::process::Command;

use common::{example, rcsa, root, scratch, text};

fn three_axis() -> String {
    std::fs::read_to_string(example("three_axis_column.yaml")).unwrap()
}

/// Writes `text` as `name` in `dir`, runs `rcsa <command> FILE <extra…>` there and checks the
/// exit code and that every message appears, and that nothing panicked.
fn expect(dir: &Path, name: &str, text_of: &str, command: &[&str], code: i32, messages: &[&str]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text_of).unwrap();
    let mut args = vec![command[0], path.to_str().unwrap()];
    args.extend_from_slice(&command[1..]);
    let o = rcsa(&args, dir);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(code), "{name}: {args:?}: {t}");
    for m in messages {
        assert!(t.contains(m), "{name}: expected `{m}` in: {t}");
    }
    assert!(!t.contains("panicked"), "{name}: {t}");
    t
}

/// Each row: a replacement in the three-axis example, and what `validate` must say (exit 2).
#[test]
fn validate_refuses_what_run_would_fail_on_or_misreport() {
    let tmp = scratch("validate");
    let base = three_axis();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "lines: 1000 }",
            "lines: 1000000000 }",
            &["frequency.lines", "1000000000 lines: at most 100000"],
        ),
        (
            "stop_hz: 2000,",
            "stop_hz: 1e300,",
            &["frequency.stop_hz", "above 1e6 Hz"],
        ),
        (
            "relative_to: workpiece }",
            "relative_to: tool }",
            &["outputs[1].relative_to", "relative to its own point `tool`"],
        ),
        (
            "name: tool_point, point: tool, directions: [x, y, z] }",
            "name: tool_point, point: tool, directions: [x, x] }",
            &["outputs[0].directions[1]", "direction `x` is given twice"],
        ),
        (
            "name: tool_point, point: tool, directions: [x, y, z] }",
            "name: tool_point, point: tool, directions: [x, rx] }",
            &["outputs[0].directions[1]", "`rx` is a rotation"],
        ),
        (
            "modes: { up_to_hz: 6000, residual: true }\n  - name: column",
            "modes: { up_to_hz: -1, residual: true }\n  - name: column",
            &["substructures[0].modes.up_to_hz", "-1 Hz keeps no mode"],
        ),
        (
            "modes: { up_to_hz: 6000, residual: true }\n  - name: column",
            "modes: { up_to_hz: .nan, residual: true }\n  - name: column",
            &["substructures[0].modes.up_to_hz", "NaN Hz keeps no mode"],
        ),
        (
            "track: { substructure: saddle, region:",
            "track: { substructure: table, region:",
            &["contacts[6].track.substructure", "has `table` on both sides"],
        ),
    ];
    for (i, (from, to, messages)) in cases.iter().enumerate() {
        assert!(base.contains(from), "case {i}: `{from}` not in the example");
        expect(
            tmp.path(),
            &format!("case_{i}.yaml"),
            &base.replacen(from, to, 1),
            &["validate"],
            2,
            messages,
        );
    }
    // No outputs, and no contacts (a machine of one substructure).
    let outputs = base.find("outputs:").unwrap();
    let positions = base.find("positions:").unwrap();
    let no_outputs = format!("{}outputs: []\n\n{}", &base[..outputs], &base[positions..]);
    expect(
        tmp.path(),
        "no_outputs.yaml",
        &no_outputs,
        &["validate"],
        2,
        &["outputs: no outputs"],
    );
}

/// A single clamped beam has no contacts: refused with a message, not an index panic.
#[test]
fn a_machine_without_contacts_is_refused() {
    let tmp = scratch("contacts");
    let beam = r#"
name: clamped beam
frequency: { start_hz: 5, stop_hz: 2000, lines: 50 }
modal_damping: 0.02
substructures:
  - name: beam
    fe:
      material: steel
      boxes:
        - { origin: [0, 0, 0], size: [1.0, 0.05, 0.05], divisions: [20, 1, 1] }
      fixed:
        - { min: [0, 0, 0], max: [0, 0.05, 0.05] }
    modes: { count: 10 }
axes: []
kinematics:
  - { substructure: beam }
points:
  - { name: tip, substructure: beam, near: { at: [1.0, 0.05, 0.05], tolerance: 0.001 } }
contacts: []
outputs:
  - { name: tip, point: tip, directions: [y] }
positions:
  list: [{}]
"#;
    for command in ["validate", "run", "verify"] {
        expect(
            tmp.path(),
            "beam.yaml",
            beam,
            &[command],
            2,
            &["beam.yaml", "contacts: no contacts"],
        );
    }
}

/// Joints that hold nothing: valid, but warned about, naming the body and its free motions.
#[test]
fn floating_bodies_and_joints_that_hold_nothing_are_warned_about() {
    let tmp = scratch("floating");
    let base = three_axis();
    let flexible = "{ stiffness: 187.0e6, damping_ratio: 0.1 }, { stiffness: 187.0e6, damping_ratio: 0.1 }, free";
    let all_free = base.replace(flexible, "free, free, free");
    let t = expect(tmp.path(), "free.yaml", &all_free, &["validate"], 0, &["valid"]);
    assert!(
        t.contains("warning: ")
            && t.contains(
                "substructure `spindle_head` floats in ux, uy, uz, rx, ry, rz: no contact holds these rigid motions"
            ),
        "{t}"
    );
    let feeble = base.replace(
        flexible,
        "{ stiffness: 1e-300, damping_ratio: 0.1 }, { stiffness: 1e-300, damping_ratio: 0.1 }, free",
    );
    let t = expect(tmp.path(), "feeble.yaml", &feeble, &["validate"], 0, &["valid"]);
    assert!(
        t.contains("contacts[0].joint.directions[0]: stiffness 1e-300 is below 1 N/m")
            && t.contains("substructure `spindle_head` floats in ux, uy, uz, rx, ry, rz"),
        "{t}"
    );
    // The bundled machine holds the head in all but its feed direction.
    let o = rcsa(&["validate", &example("three_axis_column.yaml")], &root());
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("substructure `spindle_head` floats in uz:"), "{t}");
}

/// Arguments past what the machine can hold are refused before anything is allocated.
#[test]
fn arguments_beyond_the_limits_are_refused() {
    let ex = example("three_axis_column.yaml");
    for (args, message) in [
        (
            vec!["verify", &ex, "--lines", "100000000"],
            "--lines 100000000: at most 10000",
        ),
        (vec!["run", &ex, "--threads", "100000"], "--threads 100000: at most"),
        (vec!["verify", &ex, "--threads", "100000"], "--threads 100000: at most"),
    ] {
        let o = rcsa(&args, &root());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains(message), "{args:?}: expected `{message}` in {t}");
        assert!(!t.contains("panicked"), "{args:?}: {t}");
    }
}

/// An unknown `RCSA_ISA` is bad input, named with the values it takes.
#[test]
fn an_unknown_instruction_set_is_refused() {
    let o = Command::new(env!("CARGO_BIN_EXE_rcsa"))
        .args(["validate", &example("three_axis_column.yaml")])
        .env("RCSA_ISA", "avx9000")
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("RCSA_ISA=\"avx9000\": expected native, avx512, avx2 or baseline"),
        "{t}"
    );
}

/// YAML mistakes whose serde_yaml message misled: each now names what is wrong where it is.
#[test]
fn yaml_mistakes_are_named_where_they_are() {
    let tmp = scratch("yaml");
    let base = three_axis();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "frequency: { start_hz: 5, stop_hz: 2000, lines: 1000 }",
            "frequency: { start_hz: 5, stop_hz: 2000, lines: 1000",
            &[".yaml:7:", "`{` opened on line 7 is not closed on that line"],
        ),
        (
            "      material: cast_iron\n      boxes:\n        - { origin: [-0.6",
            "\tmaterial: cast_iron\n      boxes:\n        - { origin: [-0.6",
            &[".yaml:13:1:", "a tab in the indentation: YAML indents with spaces only"],
        ),
        (
            "- { stiffness: 4.0e8, damping_ratio: 0.1 }",
            "- { stiffnes: 4.0e8, damping_ratio: 0.1 }",
            &["unknown field `stiffnes`", "did you mean `stiffness`?"],
        ),
        (
            "- { stiffness: 4.0e8, damping_ratio: 0.1 }",
            "- { stiffness: 4.0e8, damping_ration: 0.1 }",
            &["unknown field `damping_ration`", "did you mean `damping_ratio`?"],
        ),
    ];
    for (i, (from, to, messages)) in cases.iter().enumerate() {
        assert!(base.contains(from), "case {i}: `{from}` not in the example");
        expect(
            tmp.path(),
            &format!("yaml_{i}.yaml"),
            &base.replacen(from, to, 1),
            &["validate"],
            2,
            messages,
        );
    }
}

/// A negative number after an option is its value (refused as a coefficient), not a flag.
#[test]
fn negative_values_are_values() {
    let ex = example("three_axis_column.yaml");
    for (args, message) in [
        (
            vec!["run", &ex, "--ks", "-2e9"],
            "--ks -2000000000: a cutting coefficient must be positive",
        ),
        (vec!["verify", &ex, "--tol", "-1"], "--tol"),
    ] {
        let o = rcsa(&args, &root());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains(message) && !t.contains("use '--"), "{args:?}: {t}");
    }
}

/// A window that holds track nodes at both ends and the middle of a rotary stroke but none part
/// of the way round: `validate` samples the whole stroke, so it is found there, not by `run`.
#[test]
fn windows_are_checked_over_the_whole_rotary_stroke() {
    let tmp = scratch("rotary");
    let base = std::fs::read_to_string(example("five_axis_trunnion.yaml")).unwrap();
    let bearing = base.find("  - name: c_bearing").unwrap();
    let end = base[bearing..].find("\noutputs:").unwrap() + bearing;
    // One cradle node, (0.1, 0) at C = 0, sits in a thin window off the axis; C = ±90° brings
    // (0, ∓0.1) there, C = 45° none.
    let strip = r#"  - name: c_bearing
    carriage: { substructure: rotary_table, region: { min: [-0.1, -0.1, 0.38], max: [0.1, 0.1, 0.38] } }
    track: { substructure: cradle, region: { min: [-0.1, -0.1, 0.38], max: [0.1, 0.1, 0.38] } }
    window: { min: [0.09, -0.01, 0.38], max: [0.11, 0.01, 0.38] }
    joint: { directions: [{ stiffness: 1.5e9 }, { stiffness: 1.5e9 }, { stiffness: 3.0e9 }] }
"#;
    let text = format!("{}{strip}{}", &base[..bearing], &base[end..])
        .replace("range_deg: [-180, 180]", "range_deg: [-90, 90]");
    let t = expect(
        tmp.path(),
        "strip.yaml",
        &text,
        &["validate"],
        2,
        &[
            "window: contact `c_bearing`: the window holds no track node at pose",
            "c = -45,",
            "c = 45,",
        ],
    );
    assert!(
        !t.contains("c = 0,") && !t.contains("c = 90,") && !t.contains("c = -90,"),
        "{t}"
    );
}

/// Built-in substructures each number their nodes from 1: named points on two of them with the
/// same node id are two points, also for the direct reference of `verify`.
#[test]
fn points_with_the_same_node_id_on_two_substructures_verify() {
    let tmp = scratch("same-node");
    let base = three_axis();
    let extra = "points:\n  - { name: saddle_corner, substructure: saddle, node: 1 }\n  - { name: table_corner, substructure: table, node: 1 }\n";
    let text = base.replacen("points:\n", extra, 1);
    let t = expect(
        tmp.path(),
        "same_node.yaml",
        &text,
        &["verify", "--lines", "3", "--positions", "x=0,y=0,z=0.35"],
        0,
        &["(b) FBS vs direct assembly"],
    );
    assert!(!t.contains("duplicate DOF"), "{t}");
}

/// A mesh under the DOF limit whose sparse factor would still not fit is refused before any
/// allocation, naming the bound, the limit and how to raise it; `--skip-build` checks the file
/// alone; a large mesh that fits is announced before its modal analysis.
#[test]
fn meshes_are_bounded_by_their_factors_memory() {
    let tmp = scratch("memory");
    let base = three_axis();
    let column = "{ origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [4, 2, 12] }";
    assert!(base.contains(column));
    // 61 × 41 × 131 nodes: 982 k DOFs (under the 10⁶ limit), 59 GB by the bandwidth bound.
    let huge = base.replace(
        column,
        "{ origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [60, 40, 130] }",
    );
    expect(
        tmp.path(),
        "huge.yaml",
        &huge,
        &["validate"],
        2,
        &[
            "substructures[1].fe: the mesh's sparse factor could take up to 59.0 GB",
            "over the 16 GB limit",
            "RCSA_MEMORY_GB",
        ],
    );
    // The file alone: valid, nothing built.
    let fine = base.replace(
        column,
        "{ origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [12, 12, 40] }",
    );
    expect(
        tmp.path(),
        "fine.yaml",
        &fine,
        &["validate", "--skip-build"],
        0,
        &["valid as a file (not built"],
    );
    // 13 × 13 × 41 nodes, 20 787 DOFs: announced, then built and validated.
    let t = expect(tmp.path(), "fine.yaml", &fine, &["validate"], 0, &["valid."]);
    assert!(
        t.contains("building `column`: modal analysis of about 20787 DOFs"),
        "{t}"
    );
}
