//! Named points given as node patches (`points[].patch`): a one-node translational patch is
//! exactly that node, and a multi-node patch output agrees between staged coupling (machine-frame
//! virtual points), one-shot coupling (body-frame virtual points) and the modal-coordinate
//! assembly.

mod common;

use common::worst_difference_at;
use std::path::Path;

use rcsa_core::{FrequencyGrid, FrfArray};
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::{couple_at_pose, pose_at, NamedPoint};
use rcsa_machine::stages::StageCache;
use rcsa_machine::verify::{modal_assembly_at_pose, without_residuals};
use rcsa_machine::Model;

const TOOL_NEAR: &str = "near: { at: [0.0, 0.275, -0.18], tolerance: 0.001 }";
const WORKPIECE_NEAR: &str = "near: { at: [0.05, 0.05, 0.18], tolerance: 0.001 }";

fn example() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.contains(TOOL_NEAR) && text.contains(WORKPIECE_NEAR),
        "example points changed; update this test"
    );
    text
}

/// Largest |a − b| over the named points' DOF pairs, relative to b's largest entry per line.
fn worst(a: &FrfArray, b: &FrfArray, named: &[NamedPoint]) -> f64 {
    let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
    worst_difference_at(a, b, &labels)
}

#[test]
fn one_node_patch_equals_the_node() {
    let grid = FrequencyGrid::from_hz(vec![40.0, 250.0, 900.0]).unwrap();
    let node_text = example();
    let patch_text = node_text.replace(
        TOOL_NEAR,
        "patch: { region: { min: [-0.001, 0.274, -0.181], max: [0.001, 0.276, -0.179] } }",
    );
    let mut results = Vec::new();
    for text in [&node_text, &patch_text] {
        let m = load_machine(text, "t").unwrap();
        let subs = build_all(&m).unwrap();
        let p = plan(&m).unwrap();
        let pose = pose_at(&m, 0.3);
        let model = Model::new(m, subs, p, grid.clone()).unwrap();
        results.push(
            model
                .couple(&pose, &StageCache::default())
                .map(|s| (s.receptance, s.named))
                .unwrap(),
        );
    }
    let e = worst(&results[1].0, &results[0].0, &results[0].1);
    // The one-node translational virtual point is the identity map, up to its SVD's round-off.
    assert!(e <= 1e-12, "one-node patch vs node: {e:e}");
}

#[test]
fn multi_node_patch_agrees_across_coupling_paths() {
    // The workpiece as a 3-DOF virtual point of the nine table-top nodes in a 0.2 m square, the
    // tool as one of the spindle nose's last two beam nodes. Those two are collinear, so a 6-DOF
    // point of them is rank-deficient and must be rejected with the point's path and name.
    let text = example().replace(
        WORKPIECE_NEAR,
        "patch: { region: { min: [-0.05, -0.05, 0.18], max: [0.15, 0.15, 0.18] } }",
    );
    let bad = text.replace(
        TOOL_NEAR,
        "patch: { region: { min: [-0.001, 0.274, -0.181], max: [0.001, 0.276, -0.1] }, dofs: 6 }",
    );
    let m = load_machine(&bad, "bad.yaml").unwrap();
    let subs = build_all(&m).unwrap();
    let e = couple_at_pose(
        &m,
        &subs,
        &pose_at(&m, 0.5),
        &FrequencyGrid::from_hz(vec![100.0]).unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("bad.yaml") && e.contains("points[0].patch") && e.contains("`tool`"),
        "{e}"
    );

    let text = text.replace(
        TOOL_NEAR,
        "patch: { region: { min: [-0.001, 0.274, -0.181], max: [0.001, 0.276, -0.1] } }",
    );
    let m = load_machine(&text, "t").unwrap();
    let subs = build_all(&m).unwrap();
    let p = plan(&m).unwrap();
    // The example's residual flexibility couples in both FBS paths; the modal assembly has the
    // retained modes only, so it is compared with FBS of those.
    let retained = without_residuals(&subs).expect("the example asks for residual flexibility");
    let (cache, retained_cache) = (StageCache::default(), StageCache::default());
    let grid = FrequencyGrid::from_hz(vec![40.0, 250.0, 900.0]).unwrap();
    let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    let retained_model = Model::new(m.clone(), retained.clone(), p, grid.clone()).unwrap();
    for t in [0.0, 1.0] {
        let pose = pose_at(&m, t);
        let (staged, named) = model.couple(&pose, &cache).map(|s| (s.receptance, s.named)).unwrap();
        assert!(named.iter().all(|n| n.patch.is_some()));
        let one = couple_at_pose(&m, &subs, &pose, &grid).unwrap().coupled.receptance;
        let (staged_retained, _) = retained_model
            .couple(&pose, &retained_cache)
            .map(|s| (s.receptance, s.named))
            .unwrap();
        let modal = modal_assembly_at_pose(&m, &retained, &pose, &grid).unwrap();
        let (e1, e2) = (worst(&staged, &one, &named), worst(&staged_retained, &modal, &named));
        assert!(
            e1 <= 1e-9 && e2 <= 1e-9,
            "{pose:?}: staged vs one-shot {e1:e}, vs modal assembly {e2:e}"
        );
    }
}
