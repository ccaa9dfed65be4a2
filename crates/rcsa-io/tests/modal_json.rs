//! The JSON modal format: a write–read round trip keeps the model, and each kind of broken file
//! gets an error that names the file and the culprit.

use faer::Mat;
use rcsa_core::{Direction, DofSet, FrequencyGrid, ModalModel};
use rcsa_io::*;

fn model() -> (ModalModel, Vec<(u64, [f64; 3])>) {
    let nodes = vec![(7, [0.0, 0.0, 0.0]), (3, [0.1, 0.0, 0.2]), (11, [0.0, 0.3, 0.0])];
    let ids: Vec<u64> = nodes.iter().map(|n| n.0).collect();
    let dofs = DofSet::of_points(&ids, &Direction::TRANSLATIONS, "m").unwrap();
    // Irrational-looking values so a lossy float format would show.
    let shapes = Mat::from_fn(9, 4, |i, r| ((i * 7 + r * 3) as f64 * 0.731).sin() / 3.0);
    let m = ModalModel::from_hz(
        "m",
        dofs,
        shapes,
        &[0.0, 123.456789, 456.7, 1e3 / 3.0 + 800.0],
        vec![0.0, 0.02, 0.031, 0.05],
        vec![1.0, 2.5, 1.0, 0.7],
    )
    .unwrap();
    (m, nodes)
}

#[test]
fn round_trip_keeps_the_model() {
    // Removed when the test ends, passed or failed.
    let dir = tempfile::Builder::new().prefix("rcsa-io-").tempdir().unwrap();
    let path = dir.path().join("round.json");
    let (m, nodes) = model();
    write_modal_json(&path, &m, &nodes).unwrap();
    assert!(!path.with_extension("json.tmp").exists(), "temporary file left behind");
    let back = read_modal_json(&path, "m", 0.5).unwrap();
    assert_eq!(back.nodes, nodes);
    assert_eq!(back.model.dofs(), m.dofs());
    assert_eq!(back.model.zeta(), m.zeta());
    assert_eq!(back.model.modal_mass(), m.modal_mass());
    for (a, b) in back.model.omega().iter().zip(m.omega()) {
        // ω → Hz → ω costs at most a few ulps.
        assert!((a - b).abs() <= 4.0 * f64::EPSILON * b);
    }
    assert_eq!(back.model.shapes(), m.shapes());
    let grid = FrequencyGrid::linear(10.0, 900.0, 50).unwrap();
    let (y0, y1) = (
        m.receptance(&grid, m.dofs().as_slice()).unwrap(),
        back.model.receptance(&grid, m.dofs().as_slice()).unwrap(),
    );
    for (a, b) in y0.data().iter().zip(y1.data()) {
        assert!((a - b).norm() <= 1e-13 * a.norm().max(1e-30));
    }
}

#[test]
fn defaults_for_missing_damping_and_mass() {
    let text = r#"{"format": "rcsa-modal-1", "dofs_per_node": 3,
        "nodes": [{"id": 1, "position": [0, 0, 0]}],
        "modes": [{"frequency_hz": 0, "shape": [1, 0, 0]}, {"frequency_hz": 50, "shape": [0, 1, 0]}]}"#;
    let d = parse_modal_json(text, "a.json", "a", 0.03).unwrap();
    assert_eq!(d.model.zeta(), &[0.0, 0.03]);
    assert_eq!(d.model.modal_mass(), &[1.0, 1.0]);
}

#[test]
fn broken_files_name_the_file_and_the_culprit() {
    let node = r#""nodes": [{"id": 1, "position": [0, 0, 0]}, {"id": 2, "position": [1, 0, 0]}]"#;
    let good_mode = r#"{"frequency_hz": 10, "shape": [1, 0, 0, 0, 1, 0]}"#;
    let doc = |dpn: &str, nodes: &str, modes: &str| {
        format!(r#"{{"format": "rcsa-modal-1", "dofs_per_node": {dpn}, {nodes}, "modes": [{modes}]}}"#)
    };
    let cases = [
        (
            doc("3", node, r#"{"frequency_hz": 10, "shape": [1, 0, 0]}"#),
            "modes[0].shape: 3 values for 2 nodes × 3 DOFs = 6",
        ),
        (doc("4", node, good_mode), "dofs_per_node: must be 3 or 6, not 4"),
        (
            doc(
                "3",
                r#""nodes": [{"id": 1, "position": [0, 0, 0]}, {"id": 1, "position": [1, 0, 0]}]"#,
                good_mode,
            ),
            "nodes[1].id: node 1 appears twice",
        ),
        (
            doc(
                "3",
                node,
                &format!(r#"{good_mode}, {{"frequency_hz": 5, "shape": [1, 0, 0, 0, 1, 0]}}"#),
            ),
            "modes[1].frequency_hz: 5 Hz is below",
        ),
        (
            doc("3", node, r#"{"frequency_hz": -1, "shape": [1, 0, 0, 0, 1, 0]}"#),
            "modes[0].frequency_hz: -1 is not a frequency",
        ),
        (
            doc(
                "3",
                node,
                r#"{"frequency_hz": 10, "damping_ratio": 1.5, "shape": [1, 0, 0, 0, 1, 0]}"#,
            ),
            "modes[0].damping_ratio: 1.5 is outside [0, 1)",
        ),
        (
            doc(
                "3",
                node,
                r#"{"frequency_hz": 10, "modal_mass": 0, "shape": [1, 0, 0, 0, 1, 0]}"#,
            ),
            "modes[0].modal_mass: 0 is not a positive mass",
        ),
        (doc("3", node, ""), "modes: no modes"),
        (doc("3", r#""nodes": []"#, good_mode), "nodes: no nodes"),
        (
            doc(
                "3",
                node,
                r#"{"frequency_hz": 10, "shape": [1, 0, 0, 0, 1, 0], "colour": 3}"#,
            ),
            "unknown field `colour`",
        ),
        (
            r#"{"format": "uff", "dofs_per_node": 3, "nodes": [], "modes": []}"#.to_string(),
            "format: `uff` is not a known format",
        ),
        (
            "{\"format\": \"rcsa-modal-1\",\n  \"dofs_per_node\": 3,\n  \"nodes\": [}".to_string(),
            "bad.json:3:",
        ),
    ];
    for (text, expected) in cases {
        let e = parse_modal_json(&text, "bad.json", "b", 0.02).unwrap_err().to_string();
        assert!(
            e.starts_with("bad.json") && e.contains(expected),
            "expected `{expected}` in: {e}"
        );
    }
    let missing = read_modal_json(std::path::Path::new("/nonexistent/dir/m.json"), "m", 0.02).unwrap_err();
    assert!(
        missing.to_string().starts_with("/nonexistent/dir/m.json: "),
        "{missing}"
    );
}
