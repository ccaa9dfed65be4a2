//! The sparse block-Lanczos eigensolver against the dense QR solver on hex8 meshes of about a
//! thousand DOFs, free-free (six rigid-body modes, repeated eigenvalues from the section's
//! symmetry) and clamped.
//!
//! Mode shapes inside a repeated eigenvalue are not unique, so the comparison is made on what
//! the coupling uses: natural frequencies and receptances synthesised from the modes, which are
//! invariant under rotations within a cluster. The frequency cut is put in the widest gap of the
//! dense spectrum so that both solvers must return the same set of modes. The residual
//! flexibility of the modes above the cut, formed by static solves for the sparse basis
//! ([`missing_mode_flexibility`]), is checked against the dense sum over those modes.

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
    let full = modal_analysis(
        fe,
        &ModalOptions {
            solver: EigenSolver::Dense,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(full.rigid_mode_count(), expected_rigid);
    let cut = cut_in_widest_gap(&full, expected_rigid + 25, expected_rigid + 45);
    let dense = full.modes_up_to_hz(cut);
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

        // Residual flexibility of the modes above the cut at the free end's nodes, where the
        // higher modes matter most: static solves for the sparse basis against the dense sum.
        let face: Vec<Dof> = BoxMesh::new([0.0; 3], [1.0, 0.3, 0.3], [10, 5, 5], 1)
            .face(Face::XMax)
            .iter()
            .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
            .collect();
        let asm = fe.assemble().unwrap();
        let got = missing_mode_flexibility(fe.name(), &asm, &sparse, &face).unwrap();
        let want = residual_flexibility(&full, dense.nmodes(), &face).unwrap();
        let scale = (0..face.len()).fold(0.0f64, |a, i| a.max(want[(i, i)].abs()));
        let err = (0..face.len())
            .flat_map(|i| (0..face.len()).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max((got[(i, j)] - want[(i, j)]).abs()));
        // The static solves are deflated by the computed modes, so their shapes' error (Ritz
        // residual ≤ 1e-11 over the gap, as above) carries over, relative to the residual.
        // Measured: 3e-14 clamped, 6e-11 free.
        assert!(
            err <= 1e-8 * scale,
            "{}: residual flexibility error {err:e} of {scale:e}",
            fe.name()
        );
    }
}

#[test]
fn missing_mode_flexibility_needs_every_rigid_body_mode_and_known_dofs() {
    let fe = bar(false);
    let three = modal_analysis(
        &fe,
        &ModalOptions {
            max_modes: Some(3),
            solver: EigenSolver::Sparse,
            ..Default::default()
        },
    )
    .unwrap();
    let dofs = Dof::of_point(1, &Direction::TRANSLATIONS);
    let e = missing_mode_flexibility(fe.name(), &fe.assemble().unwrap(), &three, &dofs)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rigid-body mode") && e.contains("free bar"), "{e}");
    let missing = Dof::of_point(999_999, &Direction::TRANSLATIONS);
    let e = missing_mode_flexibility(fe.name(), &fe.assemble().unwrap(), &three, &missing)
        .unwrap_err()
        .to_string();
    assert!(e.contains("999999") && e.contains("does not have"), "{e}");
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
