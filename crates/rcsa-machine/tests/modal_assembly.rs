//! Issue 3 check (a): for every example machine, at three poses (every axis at its minimum,
//! its middle, its maximum), staged FBS with the files' retained modes (their residual
//! flexibility left out) equals the coupled model assembled directly in those modal
//! coordinates, to round-off. The two share the projected mode shapes but nothing of the
//! coupling algebra (receptances and LU per interface vs one assembled modal system), so
//! agreement shows the staged coupling exact whatever the truncation.

mod common;

use common::worst_difference_at;
use std::path::Path;

use rcsa_core::FrequencyGrid;
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::pose_at;
use rcsa_machine::stages::StageCache;
use rcsa_machine::verify::{modal_assembly_at_pose, without_residuals};
use rcsa_machine::Model;

#[test]
fn staged_fbs_equals_modal_coordinate_assembly_on_every_example() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines");
    for name in ["three_axis_column.yaml", "five_axis_trunnion.yaml", "gantry.yaml"] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        let m = load_machine(&text, name).unwrap();
        // The examples ask for residual flexibility, which has no modal coordinate: both sides
        // take the retained modes alone.
        let subs = without_residuals(&build_all(&m).unwrap()).expect("the examples ask for residual flexibility");
        let p = plan(&m).unwrap();
        let cache = StageCache::default();
        let grid = FrequencyGrid::from_hz(vec![30.0, 150.0, 700.0]).unwrap();
        let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
        for t in [0.0, 0.5, 1.0] {
            let pose = pose_at(&m, t);
            let (fbs, named) = model.couple(&pose, &cache).map(|s| (s.receptance, s.named)).unwrap();
            let reference = modal_assembly_at_pose(&m, &subs, &pose, &grid).unwrap();
            let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
            let d = worst_difference_at(&fbs, &reference, &labels);
            assert!(
                d <= 1e-9,
                "{name} at {pose:?}: FBS differs from the modal assembly by {d:e}"
            );
        }
    }
}

/// Stiff joints (issue 32): a clamped bar cut in two and joined by 10⁸ … 10¹⁴ N/m in all six
/// directions. The assembly is solved in mixed form (joint forces as unknowns, −1/k on their
/// diagonal), so a stiff joint costs it no digits; FBS's own round-off is about ε / rcond of
/// its interface, here ε / 8e-6 ≈ 3e-11, so 1e-9 holds with a margin of 30. The penalty form
/// (k ψᵀψ added to the modal stiffness) lost digits in proportion to k: 9e-8 at 10¹² and 1.5e-5
/// at 10¹⁴ on these lines.
#[test]
fn stiff_joints_cost_the_modal_assembly_no_digits() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/machines/clamped_bar_halves.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let grid = FrequencyGrid::logarithmic(5.0, 5000.0, 12).unwrap();
    for k in ["1.0e8", "1.0e11", "1.0e12", "1.0e14"] {
        let name = format!("bar at {k} N/m");
        let m = load_machine(&text.replace("1.0e14", k), &name).unwrap();
        let subs = without_residuals(&build_all(&m).unwrap()).expect("the bar asks for residual flexibility");
        let p = plan(&m).unwrap();
        let pose = pose_at(&m, 0.0);
        let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
        let (fbs, named) = model
            .couple(&pose, &StageCache::default())
            .map(|s| (s.receptance, s.named))
            .unwrap();
        let reference = modal_assembly_at_pose(&m, &subs, &pose, &grid).unwrap();
        let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
        let d = worst_difference_at(&fbs, &reference, &labels);
        assert!(d <= 1e-9, "{name}: FBS differs from the modal assembly by {d:e}");
    }
}
