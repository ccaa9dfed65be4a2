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
use rcsa_machine::stages::{couple_staged, StageCache};
use rcsa_machine::verify::{modal_assembly_at_pose, without_residuals};

#[test]
fn staged_fbs_equals_modal_coordinate_assembly_on_every_example() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines");
    for name in ["three_axis_column.yaml", "five_axis_trunnion.yaml", "gantry.yaml"] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        let m = load_machine(&text, name).unwrap();
        // The examples ask for residual flexibility, which has no modal coordinate: both sides
        // take the retained modes alone.
        let subs = without_residuals(&build_all(&m, name).unwrap()).expect("the examples ask for residual flexibility");
        let p = plan(&m).unwrap();
        let cache = StageCache::default();
        let grid = FrequencyGrid::from_hz(vec![30.0, 150.0, 700.0]).unwrap();
        for t in [0.0, 0.5, 1.0] {
            let pose = pose_at(&m, t);
            let (fbs, named) = couple_staged(&m, &subs, &p, &pose, &grid, &cache, name).unwrap();
            let reference = modal_assembly_at_pose(&m, &subs, &pose, &grid, name).unwrap();
            let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
            let d = worst_difference_at(&fbs, &reference, &labels);
            assert!(
                d <= 1e-9,
                "{name} at {pose:?}: FBS differs from the modal assembly by {d:e}"
            );
        }
    }
}
