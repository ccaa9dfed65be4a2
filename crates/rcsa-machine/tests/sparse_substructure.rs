//! A substructure meshed finely enough for the sparse eigensolver (≥ `SPARSE_FROM` free DOFs,
//! with a mode selection) inside a whole machine: its modes match a dense solve of the same
//! mesh, and staged FBS with it still equals the modal-coordinate assembly (check (a)). With
//! `residual: true` its residual flexibility, formed by static solves at the DOFs its contacts
//! and points use, equals the dense sum over the modes the selection leaves out, and so do the
//! couplings.

mod common;

use common::{worst_difference_at, worst_entry_difference};
use std::path::Path;

use rcsa_core::FrequencyGrid;
use rcsa_fe::{modal_analysis, EigenSolver, ModalOptions, SPARSE_FROM};
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::pose_at;
use rcsa_machine::stages::StageCache;
use rcsa_machine::verify::{modal_assembly_at_pose, without_residuals};
use rcsa_machine::Model;

/// The three-axis example with its column meshed to 5 × 3 × 25 nodes = 1 125 DOFs: above
/// SPARSE_FROM, still quick to check densely; the rail lines x = ±0.1 stay on nodes.
fn fine_column_example() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(path).unwrap();
    let coarse = "size: [0.4, 0.4, 1.2], divisions: [4, 2, 12]";
    assert!(text.contains(coarse), "the example's column changed; update this test");
    text.replace(coarse, "size: [0.4, 0.4, 1.2], divisions: [4, 2, 24]")
}

#[test]
fn finely_meshed_column_goes_through_the_sparse_solver() {
    let text = fine_column_example();
    let name = "fine_column.yaml";
    let m = load_machine(&text, name).unwrap();
    let subs = build_all(&m).unwrap();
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

    // The modal assembly has the retained modes only: FBS without the example's residuals.
    let subs = without_residuals(&subs).expect("the example asks for residual flexibility");
    let p = plan(&m).unwrap();
    let cache = StageCache::default();
    let grid = FrequencyGrid::from_hz(vec![40.0, 300.0, 900.0]).unwrap();
    let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
    for t in [0.0, 1.0] {
        let pose = pose_at(&m, t);
        let (fbs, named) = model.couple(&pose, &cache).map(|s| (s.receptance, s.named)).unwrap();
        let reference = modal_assembly_at_pose(&m, &subs, &pose, &grid).unwrap();
        let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
        let d = worst_difference_at(&fbs, &reference, &labels);
        assert!(d <= 1e-9, "{pose:?}: FBS differs from the modal assembly by {d:e}");
    }
}

#[test]
fn sparse_column_residual_equals_the_dense_sum() {
    let selection = "divisions: [4, 2, 24] }\n    modes: { up_to_hz: 6000, residual: true }";
    let text = fine_column_example();
    assert!(
        text.contains(selection),
        "the example's column selection changed; update this test"
    );
    let points = "points:\n";
    assert!(text.contains(points));
    // Two points on the column besides its contacts: a corner node by coordinate and a patch of
    // 3 × 3 nodes on its side face.
    let text = text.replace(
            points,
            "points:\n  - { name: column_top, substructure: column, near: { at: [0.2, 0.8, 1.2], tolerance: 0.001 } }\n  \
             - { name: column_side, substructure: column, patch: { region: { min: [-0.2, 0.4, 0.55], max: [-0.2, 0.8, 0.65] } } }\n",
        );
    let name = "fine_column_residual.yaml";
    let m = load_machine(&text, name).unwrap();
    let subs = build_all(&m).unwrap();
    let c = subs.iter().position(|s| s.name == "column").unwrap();
    let column = &subs[c];
    let at: Vec<_> = column.modal.dofs().iter().copied().collect();
    // Only the nodes the contacts and points use, three translations each: the rails' 2 × 25
    // and the bolted base's 5 × 3, two of them on both, the corner and the side patch's 9.
    assert_eq!(
        at.len(),
        (2 * 25 + 5 * 3 - 2 + 1 + 9) * 3,
        "the contacts' and points' DOFs"
    );
    let got = column.modal.residual().expect("a residual");

    let full = modal_analysis(
        column.fe.as_ref().unwrap(),
        &ModalOptions {
            solver: EigenSolver::Dense,
            ..Default::default()
        },
    )
    .unwrap();
    let kept = full.modes_up_to_hz(6000.0).nmodes();
    assert_eq!(kept, column.modal.nmodes());
    let dropped: Vec<usize> = (kept..full.nmodes()).collect();
    let dense = full.restricted(&at).unwrap().static_flexibility(&dropped).unwrap();
    let (err, scale) = worst_entry_difference(got, dense.as_ref());
    // As in rcsa-fe's sparse_eigen test: the kept shapes' error relative to the residual
    // (measured 4e-11).
    assert!(
        err <= 1e-8 * scale,
        "residual flexibility differs by {err:e} of {scale:e}"
    );

    // The couplings: the column as solved here against the dense basis with its residual.
    let mut reference = subs.clone();
    reference[c].modal = full
        .select_modes(&(0..kept).collect::<Vec<_>>())
        .unwrap()
        .restricted(&at)
        .unwrap()
        .with_residual(dense)
        .unwrap();
    let p = plan(&m).unwrap();
    let grid = FrequencyGrid::from_hz(vec![40.0, 300.0, 900.0, 2500.0]).unwrap();
    let sparse_model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    let dense_model = Model::new(m.clone(), reference.clone(), p, grid.clone()).unwrap();
    for t in [0.0, 0.5, 1.0] {
        let pose = pose_at(&m, t);
        let (sparse, named) = sparse_model
            .couple(&pose, &StageCache::default())
            .map(|s| (s.receptance, s.named))
            .unwrap();
        let (dense, _) = dense_model
            .couple(&pose, &StageCache::default())
            .map(|s| (s.receptance, s.named))
            .unwrap();
        let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
        let d = worst_difference_at(&sparse, &dense, &labels);
        // The two column models differ by the sparse and dense shapes (measured 1.7e-10).
        assert!(d <= 1e-8, "{pose:?}: the sparse residual's coupling differs by {d:e}");
    }
}
