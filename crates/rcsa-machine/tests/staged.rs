//! The planner on the example machine, and staged coupling (with its cache) against one-shot
//! coupling of all contacts at once: exact algebra, so they agree to round-off.

use std::collections::BTreeMap;
use std::path::Path;

use rcsa_core::{FrequencyGrid, FrfArray};
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::{couple_at_pose, NamedPoint};
use rcsa_machine::stages::StageCache;
use rcsa_machine::Model;

/// `model` coupled at `pose` stage by stage: the named points' receptance and the points.
fn couple(model: &Model, pose: &BTreeMap<String, f64>, cache: &StageCache) -> (FrfArray, Vec<NamedPoint>) {
    let staged = model.couple(pose, cache).unwrap();
    (staged.receptance, staged.named)
}

/// Staged and one-shot results agree at every named-point DOF pair to 1e-9 of the largest entry.
fn assert_same(
    staged: &rcsa_core::FrfArray,
    one: &rcsa_core::FrfArray,
    named: &[rcsa_machine::pose::NamedPoint],
    pose: &BTreeMap<String, f64>,
) {
    for f in 0..staged.grid().len() {
        let scale = staged.at(f).norm_max();
        for a in named.iter().flat_map(|n| n.labels) {
            for b in named.iter().flat_map(|n| n.labels) {
                let (u, v) = (
                    staged.get_by_label(f, &a, &b).unwrap(),
                    one.get_by_label(f, &a, &b).unwrap(),
                );
                assert!(
                    (u - v).norm() <= 1e-9 * scale,
                    "pose {pose:?}, {a}/{b}: staged {u} vs one-shot {v}"
                );
            }
        }
    }
}

#[test]
fn staged_coupling_equals_one_shot_and_caches_invariant_stages() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let m = load_machine(&text, "three_axis_column.yaml").unwrap();
    let p = plan(&m).unwrap();
    let text_plan = p.to_text();
    // Bolts first (invariant), then single-axis branches, the full assembly last.
    assert!(
        text_plan.starts_with("stage 1: couple column_bolts (position-invariant)"),
        "{text_plan}"
    );
    let singles: Vec<Vec<String>> = p.stages[1..3].iter().map(|s| s.depends_on.clone()).collect();
    assert!(
        singles.contains(&vec!["x".to_string()]) && singles.contains(&vec!["z".to_string()]),
        "{text_plan}"
    );
    assert_eq!(p.stages.last().unwrap().depends_on, ["x", "y", "z"], "{text_plan}");
    assert!(p.to_json().contains("\"depends_on\""));

    let subs: Vec<_> = build_all(&m).unwrap();
    let grid = FrequencyGrid::from_hz(vec![60.0, 300.0]).unwrap();
    let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    let cache = StageCache::default();
    for (x, z) in [(0.0, 0.1), (0.0, 0.35), (0.2, 0.6)] {
        let pose: BTreeMap<String, f64> = [("x".to_string(), x), ("y".to_string(), 0.1), ("z".to_string(), z)].into();
        let one = couple_at_pose(&m, &subs, &pose, &grid).unwrap();
        let (staged, named) = couple(&model, &pose, &cache);
        assert_same(&staged, &one.coupled.receptance, &named, &pose);
    }
    // Three poses: the invariant stage once; x takes two values, so x_guides twice.
    assert!(cache.hits() >= 2, "hits {} misses {}", cache.hits(), cache.misses());
}

/// Rotary axes: the five-axis trunnion at tilted and turned poses. The one-shot path builds
/// virtual points in body frames and rotates their rows; the staged path builds them in the
/// machine frame from rotated coordinates. Agreement checks the rotation handling of both.
#[test]
fn trunnion_staged_equals_one_shot_at_rotated_poses() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/five_axis_trunnion.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let m = load_machine(&text, "five_axis_trunnion.yaml").unwrap();
    let subs: Vec<_> = build_all(&m).unwrap();
    rcsa_machine::pose::check_windows(&m, &subs).unwrap();
    let p = plan(&m).unwrap();
    let grid = FrequencyGrid::from_hz(vec![80.0, 400.0]).unwrap();
    let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
    let cache = StageCache::default();
    let poses = rcsa_machine::sweep::poses(&m, Path::new(".")).unwrap();
    for pose in &poses {
        let one = couple_at_pose(&m, &subs, pose, &grid).unwrap();
        let (staged, named) = couple(&model, pose, &cache);
        assert_same(&staged, &one.coupled.receptance, &named, pose);
    }
    // Tilting and turning the workpiece changes the tool–workpiece dynamics.
    let rel = |pose| {
        let (s, named) = couple(&model, pose, &cache);
        rcsa_machine::sweep::outputs(&m, &s, &named).unwrap()[1].1.get(0, 1, 1)
    };
    let (a, b) = (rel(&poses[0]), rel(&poses[1]));
    assert!((a - b).norm() > 1e-3 * a.norm(), "{a} vs {b}");
}

/// A closed loop: the gantry beam on two columns. The loop's two rail contacts move with the same
/// axis and must be coupled in one stage; staged still equals one-shot.
#[test]
fn gantry_loop_is_one_stage_and_staged_equals_one_shot() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/gantry.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let m = load_machine(&text, "gantry.yaml").unwrap();
    let p = plan(&m).unwrap();
    assert!(
        p.stages.iter().any(|s| s.contact_names == ["left_rail", "right_rail"]),
        "{}",
        p.to_text()
    );
    let subs: Vec<_> = build_all(&m).unwrap();
    rcsa_machine::pose::check_windows(&m, &subs).unwrap();
    let grid = FrequencyGrid::from_hz(vec![50.0, 250.0]).unwrap();
    let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
    let cache = StageCache::default();
    for pose in rcsa_machine::sweep::poses(&m, Path::new("."))
        .unwrap()
        .iter()
        .step_by(3)
    {
        let one = couple_at_pose(&m, &subs, pose, &grid).unwrap();
        let (staged, named) = couple(&model, pose, &cache);
        assert_same(&staged, &one.coupled.receptance, &named, pose);
    }
}
