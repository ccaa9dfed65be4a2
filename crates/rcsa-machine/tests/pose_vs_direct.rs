//! The whole machine at a pose: FBS through the YAML pipeline (kinematics, contact windows,
//! virtual points, one-shot coupling) against direct assembly of the full-order FE models with
//! the same idealisation. With every substructure's full modal basis the two must agree to
//! round-off; that checks window selection, projection, relabelling and joint frames.

use std::collections::BTreeMap;
use std::path::Path;

use rcsa_core::{Direction, Dof, FrequencyGrid};
use rcsa_fe::{Attachment, CoupledFeSystem, DirectOptions, FeJoint, Part};
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::pose::{body_frames, couple_at_pose, joint_in_machine_frame};

#[test]
fn three_axis_column_pose_matches_direct_assembly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(&root).unwrap();
    let m = load_machine(&text, "three_axis_column.yaml").unwrap();
    let mut subs: Vec<_> = build_all(&m).unwrap();
    for s in &mut subs {
        s.modal = s.full_modal.clone();
    }
    let grid = FrequencyGrid::from_hz(vec![40.0, 180.0, 650.0]).unwrap();
    for z in [0.1, 0.6] {
        let pose: BTreeMap<String, f64> =
            [("x".to_string(), 0.2), ("y".to_string(), -0.2), ("z".to_string(), z)].into();
        let fbs = couple_at_pose(&m, &subs, &pose, &grid).unwrap();
        let frames = body_frames(&m, &pose).unwrap();
        let joints: Vec<FeJoint> = m
            .contact_ids()
            .zip(&fbs.contacts)
            .map(|(k, points)| {
                let c = m.contact(k);
                FeJoint {
                    name: m.contact_spec(k).name.clone(),
                    a: (c.track.index(), Attachment::Patch(points.track.clone())),
                    b: (c.carriage.index(), Attachment::Patch(points.carriage.clone())),
                    joint: joint_in_machine_frame(&m, k, &frames[c.carriage.index()]).unwrap(),
                }
            })
            .collect();
        let parts: Vec<_> = subs
            .iter()
            .map(|s| Part::new(s.fe.as_ref().unwrap()).with_modal(&s.full_modal))
            .collect();
        let sys = CoupledFeSystem::new("machine", &parts, &joints, &[], &DirectOptions::default()).unwrap();
        // Node ids repeat across substructures, so the reference is solved point by point
        // (three DOFs of one node have distinct labels).
        for (p, &(sub, node)) in fbs.point_nodes.iter().enumerate() {
            let io: Vec<(usize, Dof)> = Direction::TRANSLATIONS
                .iter()
                .map(|&d| (sub.index(), Dof::new(node, d)))
                .collect();
            let direct = sys.frf(&grid, &io, &io).unwrap();
            for f in 0..grid.len() {
                let scale = (0..3)
                    .flat_map(|i| (0..3).map(move |j| (i, j)))
                    .map(|(i, j)| direct.get(f, i, j).norm())
                    .fold(0.0, f64::max);
                for i in 0..3 {
                    for j in 0..3 {
                        let (li, lj) = (fbs.point_dofs[p][i], fbs.point_dofs[p][j]);
                        let a = fbs.coupled.receptance.get_by_label(f, &li, &lj).unwrap();
                        let b = direct.get(f, i, j);
                        assert!(
                            (a - b).norm() <= 1e-8 * scale,
                            "z = {z}, point {p} ({i},{j}), {} Hz: FBS {a} vs direct {b}",
                            grid.hz()[f]
                        );
                    }
                }
            }
        }
    }
}

/// The same check through `verify::direct_at_pose` on the five-axis trunnion at tilted and turned
/// poses: rotated bodies keep body-frame DOFs in the reference while its joints act in the
/// machine frame; FBS rotates mode-shape rows instead. Full modal bases, so they must agree.
#[test]
fn rotated_trunnion_pose_matches_direct_assembly() {
    use rcsa_machine::verify::direct_at_points;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/five_axis_trunnion.yaml");
    let name = "five_axis_trunnion.yaml";
    let text = std::fs::read_to_string(&root).unwrap();
    let m = load_machine(&text, name).unwrap();
    let mut subs: Vec<_> = build_all(&m).unwrap();
    for s in &mut subs {
        s.modal = s.full_modal.clone();
    }
    let grid = FrequencyGrid::from_hz(vec![60.0, 420.0]).unwrap();
    for (a, c) in [(25.0, 60.0), (-20.0, -135.0)] {
        let pose: BTreeMap<String, f64> = [
            ("x".to_string(), 0.1),
            ("y".to_string(), -0.1),
            ("z".to_string(), 0.3),
            ("a".to_string(), a),
            ("c".to_string(), c),
        ]
        .into();
        let fbs = couple_at_pose(&m, &subs, &pose, &grid).unwrap();
        // Both points at once: their blocks and the cross terms between them (tool on the
        // head, workpiece on the turned and tilted table).
        let points: Vec<_> = m.named_ids().collect();
        let direct = direct_at_points(&m, &subs, &pose, &grid, &points).unwrap();
        let labels: Vec<_> = points.iter().flat_map(|&p| fbs.point_dofs[p.index()]).collect();
        for f in 0..grid.len() {
            let scale = direct.at(f).norm_max();
            for (i, li) in labels.iter().enumerate() {
                for (j, lj) in labels.iter().enumerate() {
                    let u = fbs.coupled.receptance.get_by_label(f, li, lj).unwrap();
                    let v = direct.get(f, i, j);
                    assert!(
                        (u - v).norm() <= 1e-8 * scale,
                        "A = {a}°, C = {c}°, {li}/{lj}, {} Hz: FBS {u} vs direct {v}",
                        grid.hz()[f]
                    );
                }
            }
        }
    }
}

/// A column meshed finely enough for the sparse eigensolver (1125 DOFs, its 59 modes to 6 kHz):
/// its direct reference damps those modes only, through the low-rank path around the sparse LU.
/// The same mesh solved densely damps all 1125 modes; below 2 kHz the two differ only by the
/// damping of modes above 6 kHz, which act almost statically there (a share of at most
/// 2ζ ω/ω_r ≈ 1.3 % of their own small contribution).
#[test]
fn sparse_solved_column_reference_matches_the_densely_solved_one() {
    use rcsa_machine::verify::direct_at_points;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(&root).unwrap();
    let coarse = "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000, residual: true }";
    assert!(text.contains(coarse), "the example's column changed; update this test");
    let reference = |column: &str| {
        let name = "fine.yaml";
        let m = load_machine(&text.replace(coarse, column), name).unwrap();
        let subs = build_all(&m).unwrap();
        let pose: BTreeMap<String, f64> =
            [("x".to_string(), 0.1), ("y".to_string(), -0.1), ("z".to_string(), 0.4)].into();
        let grid = FrequencyGrid::from_hz(vec![30.0, 240.0, 900.0, 1900.0]).unwrap();
        let points: Vec<_> = m.named_ids().collect();
        let col = subs.iter().find(|s| s.name == "column").unwrap();
        let modes = (
            col.full_modal.nmodes(),
            col.fe.as_ref().unwrap().assemble().unwrap().nfree(),
        );
        (modes, direct_at_points(&m, &subs, &pose, &grid, &points).unwrap())
    };
    let (sparse_modes, sparse) = reference("divisions: [4, 2, 24] }\n    modes: { up_to_hz: 6000 }");
    let (dense_modes, dense) = reference("divisions: [4, 2, 24] }");
    assert_eq!((sparse_modes, dense_modes), ((59, 1125), (1125, 1125)));
    for f in 0..dense.grid().len() {
        let scale = dense.at(f).norm_max();
        let worst = (0..dense.at(f).nrows())
            .flat_map(|i| (0..dense.at(f).ncols()).map(move |j| (i, j)))
            .map(|(i, j)| (sparse.get(f, i, j) - dense.get(f, i, j)).norm() / scale)
            .fold(0.0, f64::max);
        // Measured: at most 6.2e-5 (240 Hz); with the column's damping left out of the
        // low-rank path, 5.6e-3 there. 5e-4 separates the two.
        assert!(worst <= 5e-4, "{} Hz: {worst:e}", dense.grid().hz()[f]);
    }
}
