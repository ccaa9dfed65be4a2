//! Machine descriptions: the bundled examples load, broken descriptions produce the message
//! they must (with file, line and YAML path), and the committed JSON Schema is in sync.

use std::path::Path;

use rcsa_machine::*;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .parent()
        .unwrap()
}

fn example_files() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join("examples/machines"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    v.sort();
    v
}

#[test]
fn bundled_examples_validate() {
    let files = example_files();
    assert!(!files.is_empty());
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let m = load_machine(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(m.graph().node_count(), m.file().substructures.len());
        assert_eq!(m.graph().edge_count(), m.file().contacts.len());
    }
}

fn example() -> String {
    std::fs::read_to_string(root().join("examples/machines/three_axis_column.yaml")).unwrap()
}

/// Applies a text substitution to the example and returns the validation error text.
fn broken(from: &str, to: &str) -> String {
    let text = example();
    assert!(text.contains(from), "fixture text not found: {from}");
    let text = text.replacen(from, to, 1);
    match load_machine(&text, "broken.yaml") {
        Ok(_) => panic!("`{from}` → `{to}` was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn broken_descriptions_name_the_culprit() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "{ substructure: column, parent: bed }",
            "{ substructure: colum, parent: bed }",
            &["kinematics[1].substructure", "did you mean `column`"],
        ),
        (
            "track: { substructure: bed,",
            "track: { substructure: bde,",
            &["contacts[4].track.substructure", "did you mean `bed`"],
        ),
        (
            "name: table\n",
            "name: saddle\n",
            &["duplicate substructure name `saddle`"],
        ),
        (
            "{ stiffness: 187.0e6, damping_ratio: 0.1 }, free] }\n  - name: z_block_2",
            "{ stiffness: -1, damping_ratio: 0.1 }, free] }\n  - name: z_block_2",
            &["contacts[0].joint.directions[1]", "stiffness -1 must be positive"],
        ),
        (
            "modal_damping: 0.02",
            "modal_damping: 1.2",
            &["broken.yaml:8: modal_damping", "must lie in [0, 1)"],
        ),
        (
            "z: { from: 0.1, to: 0.6, count: 3 }",
            "z: { from: 0.1, to: 0.9, count: 3 }",
            &["value 0.9 of axis `z` lies outside its range [0.1, 0.6]"],
        ),
        (
            "frequency: { start_hz: 5,",
            "frequency: { start_hz: 5000,",
            &["frequency", "stop 2000 Hz must exceed start 5000 Hz"],
        ),
        (
            "    dofs: 6\n    joint:\n      directions:\n        - { stiffness: 2.0e9",
            "    dofs: 3\n    joint:\n      directions:\n        - { stiffness: 2.0e9",
            &["6 joint directions for 3-DOF contact points"],
        ),
        (
            "{ name: tool_point, point: tool,",
            "{ name: tool_point, point: tol,",
            &["outputs[0].point", "did you mean `tool`"],
        ),
        (
            "  - { substructure: bed }\n",
            "  - { substructure: bed, parent: table, axis: x }\n",
            &[
                "kinematics: the kinematic tree needs exactly one root (no parent), found none",
                "cycle through `bed`",
            ],
        ),
        (
            "    x: { from: -0.2, to: 0.2, count: 3 }\n",
            "",
            &["broken.yaml:138: positions.grid: no value for axis `x`"],
        ),
        (
            "  grid:\n    x: { from: -0.2, to: 0.2, count: 3 }\n    y: { from: -0.2, to: 0.2, count: 3 }\n    z: { from: 0.1, to: 0.6, count: 3 }",
            "  list:\n    - { x: 0.0, y: 0.0, z: 0.3 }\n    - { y: 0.0 }",
            &["positions.list[1]: no value for axis `x`, `z`"],
        ),
        (
            "directions: [x, y, z] }\n  - { name: tool_workpiece",
            "directions: [x, q, z] }\n  - { name: tool_workpiece",
            &["unknown direction `q`"],
        ),
    ];
    for (from, to, needles) in cases {
        let msg = broken(from, to);
        for n in *needles {
            assert!(msg.contains(n), "`{to}`: expected `{n}` in:\n{msg}");
        }
    }
}

/// Mesh geometry that would build a broken or meaningless FE model is refused at validation,
/// at the value's path: before this, NaN corners and overflowing sizes surfaced from the FE code
/// as "invalid node 1" with no substructure named.
#[test]
fn unusable_mesh_geometry_is_refused_at_its_path() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2]",
            "origin: [-0.2, .nan, 0.0], size: [0.4, 0.4, 1.2]",
            &["broken.yaml:23: substructures[1].fe.boxes[0].origin", "must be finite"],
        ),
        (
            "size: [0.4, 0.4, 1.2]",
            "size: [1e308, 0.4, 1.2]",
            &["substructures[1].fe.boxes[0].size", "the far corner", "beyond ±1e4 m"],
        ),
        (
            "size: [0.4, 0.4, 1.2], divisions: [4, 2, 12]",
            "size: [0.4, 0.4, 1.2e-6], divisions: [4, 2, 12]",
            &["substructures[1].fe.boxes[0]:", "along z are shorter than 1e-6 m"],
        ),
        (
            "elements: 4, diameter: 0.1,",
            "elements: 4, diameter: 1e-300,",
            &[
                "substructures[2].fe.beams[0].diameter",
                "diameter 1e-300 m must lie in [1e-6, 1e4] m",
            ],
        ),
        (
            "to: [0.0, 0.275, -0.18]",
            "to: [0.0, 0.275, 0.0]",
            &[
                "substructures[2].fe.beams[1]:",
                "beam `nose` starts and ends at the same point",
            ],
        ),
        (
            "from: [0.0, 0.275, 0.5]",
            "from: [0.0, -.inf, 0.5]",
            &["substructures[2].fe.beams[0].from", "must be finite"],
        ),
        (
            "stiffness: 5.0e9, rotational_stiffness: 5.0e8 }",
            "stiffness: .inf, rotational_stiffness: 5.0e8 }",
            &["substructures[2].fe.links[0]", "positive and finite"],
        ),
    ];
    for (from, to, needles) in cases {
        let msg = broken(from, to);
        for n in *needles {
            assert!(msg.contains(n), "`{to}`: expected `{n}` in:\n{msg}");
        }
    }
}

/// A description that validates but whose FE model cannot be solved reports the substructure's
/// path (bad input), not a bare FE error.
#[test]
fn fe_failures_while_building_name_the_substructure() {
    // The fixed region swallows the whole bed.
    let text = example().replacen("max: [0.6, 0.8, -0.3]", "max: [0.6, 0.8, 2.0]", 1);
    let m = load_machine(&text, "m.yaml").unwrap();
    let e = rcsa_machine::build::build_all(&m).unwrap_err();
    assert!(matches!(e, MachineError::Invalid(_)), "{e:?}");
    assert!(
        e.to_string()
            .contains("m.yaml: substructures[0].fe.fixed: the fixed regions hold every node of `bed`"),
        "{e}"
    );
    // The building cannot know lines; the text can give them back. Another file's problems
    // keep what they had.
    let line = text.lines().position(|l| l.trim_start().starts_with("fixed:")).unwrap() + 1;
    let e = e.located_in(&text, "m.yaml").to_string();
    assert!(e.contains(&format!("m.yaml:{line}: substructures[0].fe.fixed:")), "{e}");
    let elsewhere = MachineError::Invalid(vec![rcsa_machine::Problem {
        file: "other.yaml".into(),
        path: "substructures[0].fe.fixed".into(),
        line: None,
        message: "x".into(),
    }]);
    assert!(matches!(elsewhere.located_in(&text, "m.yaml"), MachineError::Invalid(p) if p[0].line.is_none()));
    // A link stiffness so large that the assembled matrices overflow.
    let text = example().replacen(
        "stiffness: 5.0e9, rotational_stiffness: 5.0e8 }",
        "stiffness: 1.0e308, rotational_stiffness: 5.0e8 }",
        1,
    );
    let m = load_machine(&text, "m.yaml").unwrap();
    let e = rcsa_machine::build::build_all(&m).unwrap_err();
    assert!(matches!(e, MachineError::Invalid(_)), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("m.yaml: substructures[2].fe: model `spindle_head`"), "{e}");
}

#[test]
fn residual_flexibility_needs_an_interface_node() {
    // A machine's contacts always reach their substructures (validation joins them all), so
    // this is the library caller who builds a substructure with no interface at all.
    let text = example().replacen(
        "modes: { up_to_hz: 6000 }",
        "modes: { up_to_hz: 6000, residual: true }",
        1,
    );
    let m = load_machine(&text, "m.yaml").unwrap();
    let none = rcsa_machine::build::Interfaces::default();
    let e =
        rcsa_machine::build::build_substructure(&m.file().substructures[0], 0, m.file().modal_damping, &none, "m.yaml")
            .unwrap_err()
            .to_string();
    assert!(
        e.contains("substructures[0].modes.residual: no contact or point of the machine uses a node of `bed`"),
        "{e}"
    );
    // With the machine's own interfaces the same substructure builds, with its residual.
    let own = rcsa_machine::build::Interfaces::of(&m, m.substructure_ids().next().unwrap());
    let bed =
        rcsa_machine::build::build_substructure(&m.file().substructures[0], 0, m.file().modal_damping, &own, "m.yaml")
            .unwrap();
    assert!(bed.modal.residual().is_some());
}

#[test]
fn unknown_fields_and_syntax_errors_carry_line_and_column() {
    let msg = broken("modal_damping: 0.02", "modal_damping: 0.02\nmodal_dampnig: 0.03");
    assert!(msg.starts_with("broken.yaml:9:"), "{msg}");
    assert!(msg.contains("modal_dampnig"), "{msg}");
    let msg = broken("lines: 1000 }", "lines: [1000 }");
    assert!(msg.starts_with("broken.yaml:7:"), "{msg}");
}

#[test]
fn disconnected_substructure_and_stage_override_are_reported() {
    // Remove every contact of the table: it is then not connected to the base.
    let text = example();
    let cut = text.find("  - name: x_guides").unwrap();
    let end = text.find("\noutputs:").unwrap();
    let text2 = format!("{}{}", &text[..cut], &text[end + 1..]);
    let e = load_machine(&text2, "m.yaml").unwrap_err().to_string();
    assert!(e.contains("`table` is not connected to the base `bed`"), "{e}");
    // A stage override must couple every contact exactly once.
    let text3 = format!("{text}\nstages:\n  - contacts: [z_block_1, z_block_2, z_block_3, z_block_4]\n  - contacts: [column_bolts, y_guides, z_block_1]\n");
    let e = load_machine(&text3, "m.yaml").unwrap_err().to_string();
    assert!(e.contains("contact `x_guides` is not coupled by any stage"), "{e}");
    assert!(e.contains("contact `z_block_1` is coupled by 2 stages"), "{e}");
}

#[test]
fn committed_json_schema_is_in_sync() {
    let path = root().join("schemas/machine.schema.json");
    let generated = json_schema();
    if std::env::var_os("RCSA_WRITE_SCHEMA").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "schemas/machine.schema.json is stale; regenerate with `RCSA_WRITE_SCHEMA=1 cargo test -p rcsa-machine --test load_and_validate`"
    );
    // Descriptions with units reach the schema.
    assert!(generated.contains("Young's modulus (Pa)"));
}

#[test]
fn floating_parts_of_a_model_are_reported() {
    // The nose no longer touches the spindle end (0.0 → 0.01 in z): it floats free.
    let text = example().replacen(
        "{ name: nose, from: [0.0, 0.275, 0.0]",
        "{ name: nose, from: [0.0, 0.275, -0.01]",
        1,
    );
    let m = load_machine(&text, "m.yaml").unwrap();
    let head = m
        .substructure_ids()
        .find(|&s| m.substructure(s).name == "spindle_head")
        .unwrap();
    let interfaces = rcsa_machine::build::Interfaces::of(&m, head);
    let e = rcsa_machine::build::build_substructure(m.substructure(head), head.index(), 0.02, &interfaces, "m.yaml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("12 rigid-body modes") && e.contains("substructures[2].fe"),
        "{e}"
    );
}

#[test]
fn poses_in_messages_read_as_written() {
    let pose = rcsa_machine::pose::Pose::from([("z".to_string(), 0.5 * (0.1 + 0.7)), ("x".to_string(), -0.2)]);
    assert_eq!(0.5 * (0.1 + 0.7), 0.39999999999999997);
    assert_eq!(rcsa_machine::pose::pose_text(&pose), "x = -0.2, z = 0.4");
    // Values that need every digit keep them.
    let pose = rcsa_machine::pose::Pose::from([("c".to_string(), 1.0 / 3.0)]);
    assert_eq!(rcsa_machine::pose::pose_text(&pose), "c = 0.3333333333333");
}

#[test]
fn meshes_past_the_dof_limit_are_rejected_before_meshing() {
    // 601 × 701 × 201 nodes: 2.5e8 DOFs, which would exhaust memory while meshing.
    let msg = broken("divisions: [6, 7, 2] }", "divisions: [600, 700, 200] }");
    assert!(
        msg.contains("substructures[0].fe") && msg.contains("2.54e8 DOFs") && msg.contains("at most 1000000"),
        "{msg}"
    );
    // Divisions whose node count overflows are rejected too, not wrapped.
    let msg = broken("divisions: [6, 7, 2] }", "divisions: [18446744073709551615, 7, 2] }");
    assert!(msg.contains("more than 10¹⁹ DOFs"), "{msg}");
    // A mesh just under the limit passes this check (it is not built here): a slender one,
    // 2 × 83 001 × 2 nodes (996 012 DOFs), whose factor stays small (bandwidth 12).
    let text = example().replacen("divisions: [6, 7, 2] }", "divisions: [1, 83000, 1] }", 1);
    load_machine(&text, "m.yaml").unwrap();
    // A compact one of fewer DOFs (101 × 101 × 31 nodes, 948 693) is refused for its factor's
    // memory: DOFs × bandwidth (3 · 101 · 31) × 8 bytes = 71.3 GB.
    let msg = broken("divisions: [6, 7, 2] }", "divisions: [100, 100, 30] }");
    assert!(
        msg.contains("substructures[0].fe: the mesh's sparse factor could take up to 71.3 GB")
            && msg.contains("(an upper bound from its DOFs and bandwidth), over the 16 GB limit"),
        "{msg}"
    );
}

#[test]
fn contact_windows_are_checked_over_the_strokes() {
    let build = |text: &str| {
        let m = load_machine(text, "m.yaml").unwrap();
        let subs = rcsa_machine::build::build_all(&m).unwrap();
        rcsa_machine::pose::check_windows(&m, &subs)
    };
    build(&example()).unwrap();
    // A z stroke that runs the upper blocks off the top of the column (1.2 m).
    let e = build(&example().replacen("stroke: [0.1, 0.6]", "stroke: [0.1, 0.9]", 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("contacts[2].window") && e.contains("z_block_3") && e.contains("z = 0.9"),
        "{e}"
    );
    assert!(e.contains("holds no track node"), "{e}");
}

#[test]
fn zero_hz_with_free_substructures_names_the_model() {
    // The description's own grid: building the substructures finds the free ones.
    let text = example().replacen("frequency: { start_hz: 5,", "frequency: { start_hz: 0,", 1);
    let m = load_machine(&text, "m.yaml").unwrap();
    let e = rcsa_machine::build::build_all(&m).unwrap_err().to_string();
    assert!(
        e.contains("m.yaml: frequency.start_hz") && e.contains("rigid-body mode") && e.contains("substructures["),
        "{e}"
    );
    // A grid given to a pose directly (library use) is checked per model as it is coupled.
    let m = load_machine(&example(), "m.yaml").unwrap();
    let subs = rcsa_machine::build::build_all(&m).unwrap();
    let grid = rcsa_core::FrequencyGrid::linear(0.0, 100.0, 3).unwrap();
    let pose =
        std::collections::BTreeMap::from([("x".to_string(), 0.0), ("y".to_string(), 0.0), ("z".to_string(), 0.3)]);
    let e = rcsa_machine::pose::couple_at_pose(&m, &subs, &pose, &grid)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("0 Hz") && e.contains("rigid-body mode") && e.contains("model `"),
        "{e}"
    );
}

/// Every machine under `examples/` validates against
/// the committed JSON Schema, checked by an independent validator (the `jsonschema` crate) on
/// the parsed description serialised back to JSON; and the validator does reject a wrong type.
#[test]
fn examples_validate_against_the_json_schema() {
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("schemas/machine.schema.json")).unwrap()).unwrap();
    let validator = jsonschema::validator_for(&schema).expect("the committed schema is a valid JSON Schema");
    let dir = root().join("examples/machines");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("yaml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let file = rcsa_machine::parse_machine(&text, &path.display().to_string()).unwrap();
        let json = serde_json::to_value(&file).unwrap();
        let errors: Vec<String> = validator
            .iter_errors(&json)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{}: {errors:?}", path.display());
        checked += 1;
        // A wrong type somewhere must be caught.
        let mut broken = json.clone();
        broken["frequency"]["lines"] = serde_json::json!("many");
        assert!(
            !validator.is_valid(&broken),
            "{}: schema accepted lines = \"many\"",
            path.display()
        );
    }
    assert!(checked >= 3, "found only {checked} example machines");
}

#[test]
fn toolpath_csv_poses_are_read_in_order_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let m = load_machine(&example(), "m.yaml")
        .unwrap()
        .with_positions(rcsa_machine::schema::PositionsSpec {
            grid: None,
            list: None,
            csv: Some("path.csv".into()),
        })
        .unwrap();
    let poses_of = |m: &Machine, text: &str| {
        std::fs::write(dir.path().join("path.csv"), text).unwrap();
        rcsa_machine::sweep::poses(m, dir.path()).map_err(|e| e.to_string())
    };
    // Columns in any order, spaces around values, a range limit exactly.
    let poses = poses_of(&m, "z,x,y\n0.1, 0.0,-0.2\n0.6,0.2,0.1\n").unwrap();
    assert_eq!(poses.len(), 2);
    assert_eq!(poses[0]["z"], 0.1);
    assert_eq!(poses[0]["y"], -0.2);
    assert_eq!(poses[1]["x"], 0.2);
    for (text, needle) in [
        (
            "x,y,z\n0.5,0,0.3\n",
            "path.csv, row 2: x = 0.5 lies outside the axis's range [-0.2, 0.2]",
        ),
        ("x,y,z\n0,0,0.3\n0,0,nan\n", "path.csv, row 3: z = nan lies outside"),
        (
            "x,y,z\n0,0,0.3\n0,zero,0.3\n",
            "row 3: `zero` in column `y` is not a number",
        ),
        ("x,y\n0,0\n", "path.csv: no column for axis `z`"),
        ("x,y,z,x\n0,0,0.3,0.1\n", "path.csv: axis `x` has two columns"),
        ("x,y,w\n0,0,0.3\n", "path.csv: column `w` is not an axis"),
        ("x,y,z\n0,0\n", "found record with 2 fields"),
    ] {
        let e = poses_of(&m, text).unwrap_err();
        assert!(
            e.contains("m.yaml: positions.csv") && e.contains(needle),
            "{text:?}: {e}"
        );
    }
    // One row past the limit.
    let rows = "0,0,0.3\n".repeat(rcsa_machine::sweep::MAX_POSES + 1);
    let e = poses_of(&m, &format!("x,y,z\n{rows}")).unwrap_err();
    assert!(e.contains("has more than 1000000 rows"), "{e}");
}

#[test]
fn residual_flexibility_needs_modes_left_out() {
    let build = |text: &str| {
        let m = load_machine(text, "m.yaml").unwrap();
        rcsa_machine::build::build_all(&m)
    };
    // The example asks for every substructure's residual; this test turns on the column's alone.
    let plain = example().replace(", residual: true }", " }");
    let column_modes = "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000 }";
    assert!(
        plain.contains(column_modes),
        "the example's column changed; update this test"
    );
    // A dense-solved column keeps 56 of its modes and gets the residual of the others, at the
    // DOFs its contacts use (rails and bolted base), the model restricted to them.
    let subs = build(&plain.replacen(
        column_modes,
        "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000, residual: true }",
        1,
    ))
    .unwrap();
    let column = &subs[1];
    assert!(column.modal.nmodes() < column.full_modal.nmodes());
    let residual = column.modal.residual().expect("the column has a residual");
    assert_eq!(residual.nrows(), column.modal.dofs().len());
    assert_eq!(column.modal.dofs().len(), (2 * 13 + 5 * 3 - 2) * 3);
    assert!(subs
        .iter()
        .enumerate()
        .all(|(i, s)| (i == 1) == s.modal.residual().is_some()));
    // A column of 1 000 free DOFs or more is solved for the selected modes only; its residual
    // comes from static solves at the DOFs its rails use, and the model keeps only those.
    let subs = build(&plain.replacen(
        column_modes,
        "divisions: [8, 4, 12] }\n    modes: { up_to_hz: 6000, residual: true }",
        1,
    ))
    .unwrap();
    let column = &subs[1];
    assert_eq!(column.modal.nmodes(), column.full_modal.nmodes());
    assert!(column.modal.dofs().len() < column.full_modal.dofs().len());
    assert_eq!(column.modal.residual().unwrap().nrows(), column.modal.dofs().len());
    // A free body's basis without its six rigid-body modes has no static flexibility to deflate.
    let e = build(&plain.replacen(
        column_modes,
        "divisions: [8, 4, 12] }\n    modes: { count: 3, residual: true }",
        1,
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("m.yaml: substructures[1].modes.residual")
            && e.contains("does not converge")
            && e.contains("rigid-body mode"),
        "{e}"
    );
    // A selection that keeps every mode of a complete basis leaves nothing to add.
    let e = build(&plain.replacen(
        column_modes,
        "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 1.0e9, residual: true }",
        1,
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("m.yaml: substructures[1].modes.residual")
            && e.contains("`column` keeps all")
            && e.contains("no residual to add"),
        "{e}"
    );
}

/// A `Machine` is valid by construction: positions given afterwards are checked as a file's are,
/// an edited description goes through `validate` again, and an output is asked for by a checked
/// index.
#[test]
fn machines_stay_valid_after_validation() {
    use rcsa_machine::schema::{AxisRange, DirectionLaw, PositionsSpec};
    let m = load_machine(&example(), "m.yaml").unwrap();
    let grid = |axes: &[(&str, f64)]| PositionsSpec {
        grid: Some(
            axes.iter()
                .map(|&(a, v)| {
                    let r = AxisRange {
                        from: v,
                        to: v,
                        count: 1,
                    };
                    (a.to_string(), r)
                })
                .collect(),
        ),
        list: None,
        csv: None,
    };
    let moved = m
        .clone()
        .with_positions(grid(&[("x", 0.1), ("y", 0.0), ("z", 0.6)]))
        .unwrap();
    let poses = rcsa_machine::sweep::poses(&moved, root()).unwrap();
    assert_eq!(poses.len(), 1);
    assert_eq!(poses[0]["z"], 0.6);
    // z's stroke is [0.1, 0.6]; a grid must give every axis.
    let e = m
        .clone()
        .with_positions(grid(&[("x", 0.1), ("y", 0.0), ("z", 0.9)]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.yaml: positions.grid") && e.contains("value 0.9 of axis `z` lies outside its range [0.1, 0.6]"),
        "{e}"
    );
    let e = m
        .clone()
        .with_positions(grid(&[("x", 0.1), ("z", 0.3)]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("positions.grid") && e.contains("no value for axis `y`"),
        "{e}"
    );

    // An edit made on the description is checked when it becomes a machine again.
    let mut file = m.clone().into_file();
    file.contacts[0].joint.directions[0] = DirectionLaw::Flexible {
        stiffness: -1.0,
        damping: None,
        damping_ratio: Some(0.1),
        reference_mass: None,
    };
    let e = validate(file, "", "edited").unwrap_err().to_string();
    assert!(
        e.contains("edited: contacts[0].joint.directions[0]") && e.contains("stiffness -1 must be positive"),
        "{e}"
    );

    // Outputs by index, the index checked.
    let subs = rcsa_machine::build::build_all(&m).unwrap();
    let pose = rcsa_machine::pose::pose_at(&m, 0.5);
    let grid = rcsa_core::FrequencyGrid::from_hz(vec![100.0]).unwrap();
    let one = rcsa_machine::pose::couple_at_pose(&m, &subs, &pose, &grid).unwrap();
    let named = rcsa_machine::pose::named_points(&m, &subs).unwrap();
    let labels: Vec<_> = one.point_dofs.iter().flatten().copied().collect();
    let coupled = one.coupled.receptance.select(&labels, &labels).unwrap();
    let all = rcsa_machine::sweep::outputs(&m, &coupled, &named).unwrap();
    assert_eq!(all.len(), m.file().outputs.len());
    let last = rcsa_machine::sweep::output(&m, all.len() - 1, &coupled, &named).unwrap();
    assert_eq!(last.at(0), all[all.len() - 1].1.at(0));
    let e = rcsa_machine::sweep::output(&m, all.len(), &coupled, &named)
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.yaml: outputs: no output 2: the machine has 2"), "{e}");
    let e = rcsa_machine::sweep::output(&m, 0, &coupled, &named[..1])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.yaml: points: 1 named points given for the machine's 2"),
        "{e}"
    );

    // Built substructures, plans and point indices that are not this machine's are refused.
    let err = |r: Result<()>| r.unwrap_err().to_string();
    let couple = |subs: &[rcsa_machine::build::Substructure], p: &rcsa_machine::plan::Plan| {
        rcsa_machine::Model::new(m.clone(), subs.to_vec(), p.clone(), grid.clone()).map(|_| ())
    };
    let own_plan = rcsa_machine::plan::plan(&m).unwrap();
    let e = err(couple(&subs[..4], &own_plan));
    assert!(
        e.contains("m.yaml: substructures: 4 built substructures given for the machine's 5"),
        "{e}"
    );
    let mut swapped = subs.clone();
    swapped.swap(1, 2);
    let e = err(couple(&swapped, &own_plan));
    assert!(
        e.contains("substructures[1]: built substructure 1 is `spindle_head` where the machine has `column`"),
        "{e}"
    );
    let gantry = std::fs::read_to_string(root().join("examples/machines/gantry.yaml")).unwrap();
    let other_plan = rcsa_machine::plan::plan(&load_machine(&gantry, "g.yaml").unwrap()).unwrap();
    let e = err(couple(&subs, &other_plan));
    assert!(
        e.contains("m.yaml: stages: the plan given is not this machine's"),
        "{e}"
    );
    let e = err(rcsa_machine::pose::check_windows(&m, &subs[1..]));
    assert!(e.contains("4 built substructures"), "{e}");
    let frames = rcsa_machine::pose::body_frames(&m, &pose).unwrap();
    let e = err(rcsa_machine::pose::contact_points(&m, &subs, &frames[1..], &pose).map(|_| ()));
    assert!(
        e.contains("4 body frames given for the machine's 5 substructures"),
        "{e}"
    );
    // A named point of another machine with more of them.
    let three = example().replacen(
        "points:\n",
        "points:\n  - { name: extra, substructure: table, near: { at: [0.0, 0.0, 0.0], tolerance: 1.0 } }\n",
        1,
    );
    let third = load_machine(&three, "three.yaml").unwrap().named_ids().last().unwrap();
    let first = m.named_ids().next().unwrap();
    let e = err(rcsa_machine::verify::direct_at_points(&m, &subs, &pose, &grid, &[first, third]).map(|_| ()));
    assert!(e.contains("m.yaml: points: no named point 2: the machine has 2"), "{e}");
}

/// Validation resolves every name of the description into the id of what it names and every
/// choice into its enum, once: the ids index the lists the YAML names, the laws are the YAML's
/// (c = 2 ζ √(k · 1 kg) for a damping ratio), directions are unit vectors.
#[test]
fn validation_resolves_names_into_ids_and_choices_into_enums() {
    use rcsa_core::JointDirection;
    use rcsa_machine::resolved::{Motion, PointSource};
    use rcsa_machine::schema::DirectionLaw;
    for path in example_files() {
        let text = std::fs::read_to_string(&path).unwrap();
        let m = load_machine(&text, "m.yaml").unwrap();
        let f = m.file();
        assert_eq!(m.source(), "m.yaml");
        for k in m.contact_ids() {
            let (c, spec) = (m.contact(k), m.contact_spec(k));
            assert_eq!(m.substructure(c.carriage).name, spec.carriage.substructure);
            assert_eq!(m.substructure(c.track).name, spec.track.substructure);
            assert_eq!(c.dofs.count(), usize::from(spec.dofs));
            assert_eq!(c.laws.len(), spec.joint.directions.len());
            for (law, yaml) in c.laws.iter().zip(&spec.joint.directions) {
                let expected = match yaml {
                    DirectionLaw::Keyword(w) if w == "free" => JointDirection::Free,
                    DirectionLaw::Keyword(_) => JointDirection::Rigid,
                    DirectionLaw::Flexible {
                        stiffness,
                        damping: Some(d),
                        ..
                    } => JointDirection::flexible(*stiffness, *d),
                    DirectionLaw::Flexible {
                        stiffness,
                        damping_ratio,
                        ..
                    } => JointDirection::flexible(*stiffness, 2.0 * damping_ratio.unwrap_or(0.0) * stiffness.sqrt()),
                };
                assert_eq!(*law, expected, "{}: contact `{}`", path.display(), spec.name);
            }
        }
        assert_eq!(m.placement(m.root()).parent, None);
        for s in m.substructure_ids() {
            let yaml = f
                .kinematics
                .iter()
                .find(|p| p.substructure == m.substructure(s).name)
                .unwrap();
            let p = m.placement(s);
            assert_eq!(p.parent.map(|q| m.substructure(q).name.clone()), yaml.parent);
            assert_eq!(p.axis.map(|a| m.axis_name(a).to_string()), yaml.axis);
        }
        for a in m.axis_ids() {
            let d = match m.axis(a).motion {
                Motion::Linear { direction } | Motion::Rotary { direction, .. } => direction,
            };
            assert!((d.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-15);
            assert_eq!(m.axis_named(m.axis_name(a)), Some(a));
        }
        for i in m.named_ids() {
            let yaml = &f.points[i.index()];
            assert_eq!(m.substructure(m.named(i).sub).name, yaml.substructure);
            match &m.named(i).source {
                PointSource::Node(n) => assert_eq!(Some(*n), yaml.node),
                PointSource::Near { at, .. } => assert_eq!(Some(*at), yaml.near.as_ref().map(|n| n.at)),
                PointSource::Patch { region, .. } => {
                    assert_eq!(Some(region), yaml.patch.as_ref().map(|p| &p.region))
                }
            }
        }
        for (o, yaml) in m.outputs().iter().zip(&f.outputs) {
            assert_eq!(m.named_name(o.point), yaml.point);
            assert_eq!(
                m.named_name(o.excitation),
                yaml.excitation.as_ref().unwrap_or(&yaml.point)
            );
            assert_eq!(o.relative_to.map(|w| m.named_name(w).to_string()), yaml.relative_to);
            let dirs: Vec<String> = o.directions.iter().map(|d| d.to_string()).collect();
            assert_eq!(dirs.len(), yaml.directions.len());
        }
    }
}

/// The model's grid is the description's, logarithmic spacing included.
#[test]
fn a_logarithmic_frequency_grid_reaches_the_model() {
    let text = example().replacen(
        "frequency: { start_hz: 5, stop_hz: 2000, lines: 1000 }",
        "frequency: { start_hz: 5, stop_hz: 2000, lines: 9, spacing: logarithmic }",
        1,
    );
    let m = load_machine(&text, "m.yaml").unwrap();
    let hz = m.grid().hz().to_vec();
    assert_eq!(hz.len(), 9);
    let ratio = (2000.0f64 / 5.0).powf(1.0 / 8.0);
    for w in hz.windows(2) {
        assert!((w[1] / w[0] - ratio).abs() < 1e-12 * ratio, "{hz:?}");
    }
    let model = rcsa_machine::Model::build(m).unwrap();
    assert_eq!(model.grid().hz(), hz);
}
