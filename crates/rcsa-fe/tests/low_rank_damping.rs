//! Modal damping as a low-rank term around the sparse LU, against independent computations:
//! the modal sum of the full basis (analytic for a part damped in its lowest modes only) and
//! the dense LU of the same operator.

use rcsa_core::{Direction, Dof, FrequencyGrid, ModalModel};
use rcsa_fe::*;

const ZETA: f64 = 0.02;

/// A clamped cast-iron column, 3 × 3 × 8 hex8 (384 free DOFs), with modal damping.
fn column() -> (FeModel, BoxMesh) {
    let mut fe = FeModel::new("column");
    let mesh = BoxMesh::new([0.0; 3], [0.4, 0.4, 1.2], [3, 3, 8], 1);
    fe.add_box(&mesh, Material::cast_iron()).unwrap();
    let base: Vec<u64> = mesh.face(Face::ZMin).iter().map(|n| n.0).collect();
    fe.fix(&base, &Direction::TRANSLATIONS).unwrap();
    fe.set_damping(Damping::Modal { zeta: ZETA }).unwrap();
    (fe, mesh)
}

fn hz_of(modal: &ModalModel, r: usize) -> f64 {
    modal.omega()[r] / (2.0 * std::f64::consts::PI)
}

/// Damped in its lowest `kept` modes only, the column's receptance is the modal sum of the
/// full basis with ζ = 0 above them (C = MΦ_k diag(2ζω) Φ_kᵀM is diagonal in the full
/// basis). Lines sit near a damped resonance, where the undamped sparse part is nearly
/// singular and the Woodbury terms cancel, and near an undamped one.
#[test]
fn lowest_modes_damping_equals_the_modal_sum_with_the_rest_undamped() {
    let (fe, mesh) = column();
    let full = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let nfree = fe.assemble().unwrap().nfree();
    assert_eq!(full.nmodes(), nfree);
    let kept = 12;
    let partial = full.truncated(kept);
    let zeta: Vec<f64> = (0..full.nmodes()).map(|r| if r < kept { ZETA } else { 0.0 }).collect();
    let reference = ModalModel::new(
        "column, damped below mode 12",
        full.dofs().clone(),
        full.shapes().to_owned(),
        full.omega().to_vec(),
        zeta,
        full.modal_mass().to_vec(),
    )
    .unwrap();
    let hz = vec![
        35.0,
        hz_of(&full, 2) * (1.0 + 1e-6),
        0.5 * (hz_of(&full, 6) + hz_of(&full, 7)),
        hz_of(&full, 15) * (1.0 - 1e-3),
    ];
    let grid = FrequencyGrid::from_hz(hz).unwrap();
    let tip = mesh.nearest([0.4, 0.4, 1.2]).0;
    let mid = mesh.nearest([0.0, 0.2, 0.6]).0;
    let dofs = [
        Dof::new(tip, Direction::Ux),
        Dof::new(tip, Direction::Uy),
        Dof::new(mid, Direction::Uz),
    ];
    let io: Vec<(usize, Dof)> = dofs.iter().map(|&d| (0, d)).collect();
    let options = DirectOptions {
        damped_modes: DampedModes::Given,
        solve: DampingSolve::Auto,
    };
    let sys = CoupledFeSystem::new("column", &[Part::new(&fe).with_modal(&partial)], &[], &[], &options).unwrap();
    assert_eq!((sys.is_dense(), sys.low_rank_modes()), (false, kept));
    let direct = sys.frf(&grid, &io, &io).unwrap();
    let exact = reference.receptance(&grid, &dofs).unwrap();
    for f in 0..grid.len() {
        let scale = exact.at(f).norm_max();
        for i in 0..3 {
            for j in 0..3 {
                let (a, b) = (direct.get(f, i, j), exact.get(f, i, j));
                // Measured: at most 2.9e-11, on the line 1e-6 above mode 3, where the modal sum
                // hangs on one eigenvector's accuracy; elsewhere 1e-14 to 6e-12. 1e-9 leaves
                // room for other eigensolver round-off.
                assert!(
                    (a - b).norm() <= 1e-9 * scale,
                    "{:.3} Hz ({i},{j}): {a} vs {b}, {:e}",
                    grid.hz()[f],
                    (a - b).norm() / scale
                );
            }
        }
    }
}

/// The same operator solved three ways: the dense LU of the assembled C, every C as a
/// low-rank term around the sparse LU, and the default (a full basis's C as a dense block of
/// the sparse matrix, a partial basis's as a low-rank term), with the full basis and a partial
/// one.
#[test]
fn dense_low_rank_and_block_paths_agree() {
    let (fe, mesh) = column();
    let full = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let grid = FrequencyGrid::from_hz(vec![20.0, hz_of(&full, 0) * 1.001, 900.0, 2500.0]).unwrap();
    let tip = mesh.nearest([0.4, 0.4, 1.2]).0;
    let io: Vec<(usize, Dof)> = [Direction::Ux, Direction::Uz]
        .iter()
        .map(|&d| (0, Dof::new(tip, d)))
        .collect();
    for basis in [full.clone(), full.truncated(30)] {
        let complete = basis.nmodes() == full.nmodes();
        let solved = |solve: DampingSolve, expected: (bool, usize)| {
            let options = DirectOptions {
                damped_modes: DampedModes::Given,
                solve,
            };
            let sys = CoupledFeSystem::new("column", &[Part::new(&fe).with_modal(&basis)], &[], &[], &options).unwrap();
            assert_eq!((sys.is_dense(), sys.low_rank_modes()), expected, "{solve:?}");
            sys.frf(&grid, &io, &io).unwrap()
        };
        let dense = solved(DampingSolve::Dense, (true, 0));
        let low = solved(DampingSolve::LowRank, (false, basis.nmodes()));
        let auto = solved(DampingSolve::Auto, (false, if complete { 0 } else { basis.nmodes() }));
        for f in 0..grid.len() {
            let scale = dense.at(f).norm_max();
            for i in 0..2 {
                for j in 0..2 {
                    for (path, other) in [("low-rank", &low), ("default", &auto)] {
                        let d = (dense.get(f, i, j) - other.get(f, i, j)).norm() / scale;
                        // Measured: at most 4.7e-12, within the first resonance's half-power
                        // band.
                        assert!(
                            d <= 1e-10,
                            "{path}, {} modes, {} Hz ({i},{j}): {d:e}",
                            basis.nmodes(),
                            grid.hz()[f]
                        );
                    }
                }
            }
        }
    }
}

/// Without `DampedModes::Given`, a partial basis is refused: it would damp another structure.
#[test]
fn a_partial_basis_needs_damped_modes_given() {
    let (fe, _) = column();
    let full = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let partial = full.truncated(10);
    let e = CoupledFeSystem::new(
        "column",
        &[Part::new(&fe).with_modal(&partial)],
        &[],
        &[],
        &DirectOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("full modal basis (384 modes), got 10"), "{e}");
}

/// A free-free housing on the column's front face at two patches (one flexible in two
/// directions and free along z, one rigid along y), damped joints: partial bases on both
/// parts (25 and 20 modes), so the low-rank terms meet joints, a rigid constraint and six
/// undamped rigid-body modes (left out of U). Also returns the tool point's and the column
/// top's DOFs.
fn column_and_housing(solve: DampingSolve) -> (CoupledFeSystem, Vec<(usize, Dof)>) {
    let (column, cmesh) = column();
    let mut housing = FeModel::new("housing");
    let hmesh = BoxMesh::new([0.05, 0.4, 0.5], [0.3, 0.2, 0.4], [3, 2, 4], 10_000);
    housing.add_box(&hmesh, Material::steel()).unwrap();
    housing.set_damping(Damping::Modal { zeta: 0.03 }).unwrap();
    let (cfull, hfull) = (
        modal_analysis(&column, &ModalOptions::default()).unwrap(),
        modal_analysis(&housing, &ModalOptions::default()).unwrap(),
    );
    assert_eq!(hfull.rigid_mode_count(), 6);
    let (cpart, hpart) = (cfull.truncated(25), hfull.truncated(20));
    let patch = |name: &str, id: u64, nodes: Vec<(u64, [f64; 3])>| {
        let n = nodes.len() as f64;
        let centre = [0, 1, 2].map(|k| nodes.iter().map(|p| p.1[k]).sum::<f64>() / n);
        rcsa_core::VirtualPoint::new(name, id, centre, rcsa_core::PointKind::Translational, &nodes, None).unwrap()
    };
    let on_face = |mesh: &BoxMesh, face: Face, zlo: f64, zhi: f64| -> Vec<(u64, [f64; 3])> {
        mesh.face(face)
            .into_iter()
            .filter(|p| p.1[2] >= zlo - 1e-9 && p.1[2] <= zhi + 1e-9 && p.1[0] >= 0.05 - 1e-9 && p.1[0] <= 0.35 + 1e-9)
            .collect()
    };
    use rcsa_core::{Joint, JointDirection};
    let k = 2e8;
    // A guide block between z = zlo and zhi: the column's front face to the housing's back.
    let guide = |name: &str, id: u64, (zlo, zhi): (f64, f64), directions: Vec<JointDirection>| FeJoint {
        name: name.into(),
        a: (
            0,
            Attachment::Patch(patch(
                &format!("rail {name}"),
                id,
                on_face(&cmesh, Face::YMax, zlo, zhi),
            )),
        ),
        b: (
            1,
            Attachment::Patch(patch(
                &format!("block {name}"),
                id + 1,
                on_face(&hmesh, Face::YMin, zlo, zhi),
            )),
        ),
        joint: Joint::axis_aligned(name, directions).unwrap(),
    };
    let flexible = JointDirection::flexible(k, 300.0);
    let joints = vec![
        guide("upper", 1, (0.75, 0.9), vec![flexible, flexible, JointDirection::Free]),
        guide("lower", 3, (0.5, 0.6), vec![flexible, JointDirection::Rigid, flexible]),
    ];
    let tip = hmesh.nearest([0.2, 0.6, 0.9]).0;
    let io: Vec<(usize, Dof)> = Direction::TRANSLATIONS
        .iter()
        .map(|&d| (1, Dof::new(tip, d)))
        .chain([(0, Dof::new(cmesh.nearest([0.4, 0.4, 1.2]).0, Direction::Ux))])
        .collect();
    let options = DirectOptions {
        damped_modes: DampedModes::Given,
        solve,
    };
    let sys = CoupledFeSystem::new(
        "column and housing",
        &[
            Part::new(&column).with_modal(&cpart),
            Part::new(&housing).with_modal(&hpart),
        ],
        &joints,
        &[],
        &options,
    )
    .unwrap();
    assert_eq!(sys.size().1, 1, "one rigid constraint");
    (sys, io)
}

/// The dense LU of the same operator is the reference. The default path factors the real
/// K − ω²M (every damping, joint dampers included, in the low-rank term).
#[test]
fn coupled_parts_with_partial_bases_agree_with_the_dense_solve() {
    let grid = FrequencyGrid::from_hz(vec![30.0, 410.0, 1234.5, 3000.0]).unwrap();
    let solved = |solve: DampingSolve| {
        let (sys, io) = column_and_housing(solve);
        (
            sys.low_rank_modes(),
            sys.factors_real(),
            sys.frf(&grid, &io, &io).unwrap(),
        )
    };
    let (dense_modes, dense_real, dense) = solved(DampingSolve::Dense);
    let (low_modes, low_real, low) = solved(DampingSolve::Auto);
    // The housing's six rigid-body modes carry no damping and stay out of U.
    assert_eq!((dense_modes, low_modes), (0, 25 + 14));
    assert_eq!((dense_real, low_real), (false, true));
    let n = dense.outputs().len();
    for f in 0..grid.len() {
        let scale = dense.at(f).norm_max();
        for i in 0..n {
            for j in 0..n {
                let d = (dense.get(f, i, j) - low.get(f, i, j)).norm() / scale;
                // Measured: at most 5e-16; both paths refine against the same operator, and
                // no line is near a resonance here.
                assert!(d <= 1e-10, "{} Hz ({i},{j}): {d:e}", grid.hz()[f]);
            }
        }
    }
}

/// On lines exactly at the coupled system's undamped natural frequencies the real K − ω²M is
/// singular to round-off. A line must still give the dense LU's answer: refined on the real
/// factorization if that brings its residual to 1e-12 of the load, solved again with the complex
/// one (joint dampers inside it) if not, and reported only if that fails too. The lowest modes
/// ride on the joints, whose dampers keep the complex operator regular, so those lines always
/// succeed.
///
/// The bound: a line kept on the real factor has residual ρ ≤ 1e-12, which moves its outputs by
/// κ·ρ of their scale, κ the line's output condition (measured: the real path's difference from
/// the dense answer was 0.04–0.16 times its residual on every line here, with residuals from
/// 1e-15 to 1e-8 before the 1e-12 acceptance); a line taken by the complex factor agrees with the
/// dense one to the round-off of two backward-stable solves. So 1e-9 holds with κ up to 1000,
/// on any instruction set. Measured after the acceptance: at most 9e-14 over the 40 lines.
#[test]
fn lines_on_undamped_coupled_resonances_agree_with_the_dense_solve() {
    let (dense, io) = column_and_housing(DampingSolve::Dense);
    let (real, _) = column_and_housing(DampingSolve::Auto);
    assert!(real.factors_real());
    let hz: Vec<f64> = dense
        .natural_frequencies_hz()
        .unwrap()
        .into_iter()
        .filter(|&f| f > 0.0)
        .take(40)
        .collect();
    let mut agreed = 0;
    for (r, &line) in hz.iter().enumerate() {
        let grid = FrequencyGrid::from_hz(vec![line]).unwrap();
        let a = dense.frf(&grid, &io, &io).unwrap();
        match real.frf(&grid, &io, &io) {
            Ok(b) => {
                let scale = a.at(0).norm_max();
                let worst = (0..io.len())
                    .flat_map(|i| (0..io.len()).map(move |j| (i, j)))
                    .map(|(i, j)| (a.get(0, i, j) - b.get(0, i, j)).norm() / scale)
                    .fold(0.0, f64::max);
                assert!(worst <= 1e-9, "mode {} at {line:.3} Hz: {worst:e}", r + 1);
                agreed += 1;
            }
            Err(e) => {
                let t = e.to_string();
                assert!(r >= 3, "mode {} rides on the joints: {t}", r + 1);
                assert!(
                    t.contains("did not converge") && t.contains(&format!("{line} Hz")),
                    "{t}"
                );
            }
        }
    }
    assert!(agreed >= 30, "{agreed} of {} lines", hz.len());
}

/// On lines exactly at damped modes' frequencies the undamped sparse part is singular to
/// round-off and the Woodbury terms cancel almost completely. Each line either still refines to
/// the dense LU's answer or is reported, naming its frequency, never returned as noise.
/// Measured: modes 1, 3 and 6 converge (to 2e-15 of the dense answer); on mode 12's line the
/// refinement diverges (residual 2.5e-4 to 5e-4 of the load, depending on rounding) and is
/// reported; without the check its outputs differ from the dense answer by 1.8e-8. Which lines
/// diverge depends on rounding, and so on the instruction set, so the test takes either outcome,
/// but never a wrong value.
#[test]
fn lines_on_resonances_of_the_undamped_part_agree_or_are_reported() {
    let (fe, mesh) = column();
    let full = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let partial = full.truncated(12);
    let tip = mesh.nearest([0.4, 0.4, 1.2]).0;
    let io: Vec<(usize, Dof)> = Direction::TRANSLATIONS.iter().map(|&d| (0, Dof::new(tip, d))).collect();
    let system = |solve: DampingSolve| {
        let options = DirectOptions {
            damped_modes: DampedModes::Given,
            solve,
        };
        CoupledFeSystem::new("column", &[Part::new(&fe).with_modal(&partial)], &[], &[], &options).unwrap()
    };
    let (dense, low) = (system(DampingSolve::Dense), system(DampingSolve::LowRank));
    let mut converged = 0;
    for r in [0, 2, 5, 11] {
        let grid = FrequencyGrid::from_hz(vec![hz_of(&full, r)]).unwrap();
        let reference = dense.frf(&grid, &io, &io).unwrap();
        match low.frf(&grid, &io, &io) {
            Ok(y) => {
                converged += 1;
                let scale = reference.at(0).norm_max();
                for i in 0..3 {
                    for j in 0..3 {
                        let d = (y.get(0, i, j) - reference.get(0, i, j)).norm() / scale;
                        assert!(d <= 1e-9, "mode {} ({i},{j}): {d:e}", r + 1);
                    }
                }
            }
            Err(e) => {
                let t = e.to_string();
                let hz = format!("{} Hz", grid.hz()[0]);
                assert!(t.contains("did not converge") && t.contains(&hz), "{t}");
            }
        }
    }
    assert!(converged >= 1, "no line on a resonance converged");
}
