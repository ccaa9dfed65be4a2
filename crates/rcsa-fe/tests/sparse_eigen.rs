//! The sparse block-Lanczos eigensolver against the dense QR solver on hex8 meshes of about a
//! thousand DOFs, free-free (six rigid-body modes, repeated eigenvalues from the section's
//! symmetry) and clamped.
//!
//! Mode shapes inside a repeated eigenvalue are not unique, so the comparison is made on what
//! the coupling uses: natural frequencies and receptances synthesised from the modes, which are
//! invariant under rotations within a cluster. The frequency cut is put in the widest gap of the
//! dense spectrum so that both solvers must return the same set of modes.

use rcsa_core::{Direction, Dof, FrequencyGrid, ModalModel};
use rcsa_fe::*;

fn bar(fixed: bool) -> FeModel {
    let mut fe = FeModel::new(if fixed { "clamped bar" } else { "free bar" });
    // 11 × 6 × 6 nodes = 1 188 DOFs; square section, so bending modes come in pairs.
    let mesh = BoxMesh::new([0.0; 3], [1.0, 0.3, 0.3], [10, 5, 5], 1);
    fe.add_box(&mesh, Material::steel()).unwrap();
    if fixed {
        let base: Vec<u64> = mesh.face(Face::XMin).iter().map(|n| n.0).collect();
        fe.fix(&base, &Direction::TRANSLATIONS).unwrap();
    }
    fe.set_damping(Damping::Modal { zeta: 0.02 }).unwrap();
    fe
}

/// A frequency cut (Hz) in the widest relative gap between modes `lo..hi` of a dense model.
fn cut_in_widest_gap(dense: &ModalModel, lo: usize, hi: usize) -> f64 {
    let w = dense.omega();
    let k = (lo..hi)
        .max_by(|&a, &b| (w[a + 1] / w[a]).total_cmp(&(w[b + 1] / w[b])))
        .unwrap();
    (w[k] * w[k + 1]).sqrt() / (2.0 * std::f64::consts::PI)
}

fn compare(fe: &FeModel, expected_rigid: usize) {
    let dense = modal_analysis(
        fe,
        &ModalOptions {
            solver: EigenSolver::Dense,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(dense.rigid_mode_count(), expected_rigid);
    let cut = cut_in_widest_gap(&dense, expected_rigid + 25, expected_rigid + 45);
    let dense = dense.modes_up_to_hz(cut);
    for selection in [
        (None, Some(cut)),
        (Some(dense.nmodes()), None), // the same modes asked for by count
    ] {
        let sparse = modal_analysis(
            fe,
            &ModalOptions {
                max_modes: selection.0,
                up_to_hz: selection.1,
                solver: EigenSolver::Sparse,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(sparse.nmodes(), dense.nmodes(), "{}: {selection:?}", fe.name());
        assert_eq!(sparse.rigid_mode_count(), expected_rigid);
        for (r, (ws, wd)) in sparse.omega().iter().zip(dense.omega()).enumerate() {
            // Both are accurate to ~1e-12 relative here (eigenvalue round-off ε·λ_max/λ); 1e-9
            // leaves room while catching any missed or spurious mode, which shifts the list.
            assert!((ws - wd).abs() <= 1e-9 * wd.max(1.0), "mode {r}: {ws} vs {wd}");
        }
        // Receptances at corner and mid-span nodes, all directions, across the band.
        let nodes = [1u64, 36, 200, 396];
        let dofs: Vec<Dof> = nodes
            .iter()
            .flat_map(|&p| Dof::of_point(p, &Direction::TRANSLATIONS))
            .filter(|d| sparse.dofs().position(d).is_some())
            .collect();
        let grid = FrequencyGrid::linear(5.0, 1.2 * cut, 300).unwrap();
        let ys = sparse.receptance(&grid, &dofs).unwrap();
        let yd = dense.receptance(&grid, &dofs).unwrap();
        let scale = yd.data().iter().fold(0.0f64, |a, z| a.max(z.norm()));
        let err = ys
            .data()
            .iter()
            .zip(yd.data())
            .fold(0.0f64, |a, (s, d)| a.max((s - d).norm()));
        // Eigenvector errors go as the Ritz residual (≤ 1e-11 ν) over the relative gap.
        assert!(
            err <= 1e-8 * scale,
            "{}: receptance error {err:e} of {scale:e}",
            fe.name()
        );
    }
}

#[test]
fn sparse_matches_dense_on_a_free_free_bar() {
    compare(&bar(false), 6);
}

#[test]
fn sparse_matches_dense_on_a_clamped_bar() {
    compare(&bar(true), 0);
}

#[test]
fn sparse_without_a_selection_is_an_error() {
    let e = modal_analysis(
        &bar(true),
        &ModalOptions {
            solver: EigenSolver::Sparse,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("lowest modes only") && e.contains("clamped bar"), "{e}");
}
