//! A substructure meshed finely enough for the sparse eigensolver (≥ `SPARSE_FROM` free DOFs,
//! with a mode selection) inside a whole machine: its modes match a dense solve of the same
//! mesh, and staged FBS with it still equals the modal-coordinate assembly (check (a)).

mod common;

use common::worst_difference_at;
use std::path::Path;

use rcsa_core::FrequencyGrid;
use rcsa_fe::{modal_analysis, EigenSolver, ModalOptions, SPARSE_FROM};
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::pose_at;
use rcsa_machine::stages::{couple_staged, StageCache};
use rcsa_machine::verify::modal_assembly_at_pose;

#[test]
fn finely_meshed_column_goes_through_the_sparse_solver() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(path).unwrap();
    let coarse = "size: [0.4, 0.4, 1.2], divisions: [4, 2, 12]";
    assert!(text.contains(coarse), "the example's column changed; update this test");
    // 5 × 3 × 25 nodes = 1 125 DOFs: above SPARSE_FROM, still quick to check densely; the rail
    // lines x = ±0.1 stay on nodes.
    let text = text.replace(coarse, "size: [0.4, 0.4, 1.2], divisions: [4, 2, 24]");
    let name = "fine_column.yaml";
    let m = load_machine(&text, name).unwrap();
    let subs = build_all(&m, name).unwrap();
    let column = subs.iter().find(|s| s.name == "column").unwrap();
    assert!(column.fe.as_ref().unwrap().assemble().unwrap().nfree() >= SPARSE_FROM);
    // Sparse-solved: the "full" basis is the selection itself.
    assert_eq!(column.full_modal.nmodes(), column.modal.nmodes());
    let dense = modal_analysis(
        column.fe.as_ref().unwrap(),
        &ModalOptions {
            up_to_hz: Some(6000.0),
            solver: EigenSolver::Dense,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(column.modal.nmodes(), dense.nmodes());
    for (r, (s, d)) in column.modal.omega().iter().zip(dense.omega()).enumerate() {
        assert!(
            (s - d).abs() <= 1e-9 * d.max(1.0),
            "column mode {r}: sparse {s} vs dense {d}"
        );
    }

    let p = plan(&m).unwrap();
    let cache = StageCache::default();
    let grid = FrequencyGrid::from_hz(vec![40.0, 300.0, 900.0]).unwrap();
    for t in [0.0, 1.0] {
        let pose = pose_at(&m, t);
        let (fbs, named) = couple_staged(&m, &subs, &p, &pose, &grid, &cache, name).unwrap();
        let reference = modal_assembly_at_pose(&m, &subs, &pose, &grid, name).unwrap();
        let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
        let d = worst_difference_at(&fbs, &reference, &labels);
        assert!(d <= 1e-9, "{pose:?}: FBS differs from the modal assembly by {d:e}");
    }
}
