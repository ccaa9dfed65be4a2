//! The paper's eqs. 7–11 cross-receptance estimate on a toy model, against exact projection.
//!
//! A cantilevered slender hex8 box (steel, 1.2 × 0.12 × 0.06 m, clamped at x = 0, modal damping
//! ζ = 0.02) carries three 4-node patches on its top face, projected exactly to translational
//! virtual points. The estimate sees only the points' direct receptances and their cross
//! receptances to a reference DOF (a fixed-reference test), plus the in-band natural
//! frequencies and damping; it rebuilds every other cross receptance. The test reports the error
//! against the exact projected cross receptances and checks the sign resolution.

use rcsa::core::*;
use rcsa::fe::*;

struct Case {
    exact: FrfArray,
    exact_shapes: faer::Mat<f64>,
    omega: Vec<f64>,
    zeta: Vec<f64>,
}

fn case() -> Case {
    let mesh = BoxMesh::new([0.0, 0.0, 0.0], [1.2, 0.12, 0.06], [24, 2, 1], 1);
    let mut fe = FeModel::new("cantilever");
    fe.add_box(&mesh, Material::steel()).unwrap();
    let clamp: Vec<u64> = mesh.nodes_where(|x| x[0] == 0.0).iter().map(|n| n.0).collect();
    fe.fix(&clamp, &Direction::TRANSLATIONS).unwrap();
    fe.set_damping(Damping::Modal { zeta: 0.02 }).unwrap();
    let modal = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let vps: Vec<VirtualPoint> = [0.4, 0.8, 1.2]
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let patch = mesh.nodes_in([x - 0.05, 0.0, 0.06], [x, 0.12, 0.06]);
            assert_eq!(patch.len(), 6, "patch at x = {x}");
            let c = [x - 0.025, 0.06, 0.06];
            VirtualPoint::new(
                &format!("p{i}"),
                100 + i as u64,
                c,
                PointKind::Translational,
                &patch,
                None,
            )
            .unwrap()
        })
        .collect();
    let refs: Vec<&VirtualPoint> = vps.iter().collect();
    let projected = modal.project(&refs, &[]).unwrap();
    // The band: up to 1.5 kHz, vertical (z) and lateral (y) bending and the first torsion.
    let grid = FrequencyGrid::linear(5.0, 1500.0, 3000).unwrap();
    let in_band: Vec<usize> = (0..projected.nmodes())
        .filter(|&r| projected.omega()[r] < 2.0 * std::f64::consts::PI * 1450.0)
        .collect();
    assert!(in_band.len() >= 4, "{} modes in band", in_band.len());
    let exact = projected.receptance(&grid, projected.dofs().as_slice()).unwrap();
    let exact_shapes = faer::Mat::from_fn(projected.dofs().len(), in_band.len(), |i, r| {
        projected.shapes()[(i, in_band[r])] / projected.modal_mass()[in_band[r]].sqrt()
    });
    Case {
        exact,
        exact_shapes,
        omega: in_band.iter().map(|&r| projected.omega()[r]).collect(),
        zeta: in_band.iter().map(|&r| projected.zeta()[r]).collect(),
    }
}

/// Relative error of the estimated cross terms: per entry (p, q), the largest difference over
/// the band divided by sqrt(max|R_pp| · max|R_qq|), the scale a cross receptance can reach
/// (an entry's own peak is no scale: by symmetry some exact cross terms are round-off).
fn cross_error(est: &FrfArray, exact: &FrfArray, measured: &[bool], only: &dyn Fn(usize, usize) -> bool) -> f64 {
    let n = exact.outputs().len();
    let peak = |p: usize| {
        (0..exact.grid().len())
            .map(|f| exact.get(f, p, p).norm())
            .fold(0.0, f64::max)
    };
    let mut worst = 0.0f64;
    for p in 0..n {
        for q in 0..n {
            if measured[p * n + q] || !only(p, q) {
                continue;
            }
            let scale = (peak(p) * peak(q)).sqrt();
            let diff = (0..exact.grid().len())
                .map(|f| (est.get(f, p, q) - exact.get(f, p, q)).norm())
                .fold(0.0, f64::max);
            worst = worst.max(diff / scale);
        }
    }
    worst
}

#[test]
fn estimated_cross_receptances_against_exact_projection() {
    let c = case();
    let dofs = c.exact.outputs().as_slice().to_vec();
    let n = dofs.len();
    // The tip's vertical and lateral DOFs: together they move in every in-band mode (vertical
    // and lateral bending; torsion moves the top face sideways).
    let references = [Dof::new(102, Direction::Uz), Dof::new(102, Direction::Uy)];
    let refs: Vec<usize> = references
        .iter()
        .map(|d| c.exact.outputs().position(d).unwrap())
        .collect();
    // What a two-reference test gives: direct FRFs and the references' rows and columns.
    let measured: Vec<bool> = (0..n * n)
        .map(|k| k / n == k % n || refs.contains(&(k / n)) || refs.contains(&(k % n)))
        .collect();
    let mut given = c.exact.clone();
    for f in 0..given.grid().len() {
        let mut m = given.at_mut(f);
        for p in 0..n {
            for q in 0..n {
                if !measured[p * n + q] {
                    m[(p, q)] = c64::new(0.0, 0.0);
                }
            }
        }
    }
    let est = estimate_cross_receptances(&given, &measured, &references, &c.omega, &c.zeta).unwrap();
    // Signs: the estimate's φ_q φ_ref has the exact sign for every DOF that moves in a mode.
    for r in 0..c.omega.len() {
        let r0 = c.exact.outputs().position(&est.references[r]).unwrap();
        let ref_exact = c.exact_shapes[(r0, r)];
        let big = (0..n).map(|q| c.exact_shapes[(q, r)].abs()).fold(0.0, f64::max);
        for q in 0..n {
            let exact = c.exact_shapes[(q, r)] * ref_exact.signum();
            if exact.abs() > 0.05 * big {
                assert_eq!(
                    est.shapes[(q, r)].signum(),
                    exact.signum(),
                    "mode {r}, {}: estimated {} vs exact {exact}",
                    dofs[q],
                    est.shapes[(q, r)]
                );
            }
        }
    }
    let all = |_: usize, _: usize| true;
    let bending = |p: usize, q: usize| dofs[p].dir == dofs[q].dir && dofs[p].dir != Direction::Ux;
    let with_signs = cross_error(&est.receptance, &c.exact, &measured, &all);
    let bending_error = cross_error(&est.receptance, &c.exact, &measured, &bending);
    // The sign problem the reference solves: the same estimate with every shape taken positive.
    let mut unsigned = est.receptance.clone();
    for f in 0..unsigned.grid().len() {
        let w = unsigned.grid().omega(f);
        let mut m = unsigned.at_mut(f);
        for p in 0..n {
            for q in 0..n {
                if !measured[p * n + q] {
                    m[(p, q)] = (0..c.omega.len())
                        .map(|r| {
                            let h = c64::new(1.0, 0.0)
                                / c64::new(c.omega[r].powi(2) - w * w, 2.0 * c.zeta[r] * w * c.omega[r]);
                            h * (est.shapes[(p, r)].abs() * est.shapes[(q, r)].abs())
                        })
                        .sum();
                }
            }
        }
    }
    let without_signs = cross_error(&unsigned, &c.exact, &measured, &all);
    println!(
        "eqs. 7–11 estimate, {} modes, {n} DOFs: worst cross-receptance error, relative to sqrt(peak R_pp · peak \
         R_qq): {:.1} % over all DOFs, {:.1} % between y and y or z and z DOFs, {:.0} % with every shape taken positive",
        c.omega.len(),
        100.0 * with_signs,
        100.0 * bending_error,
        100.0 * without_signs
    );
    // The estimate ignores the other modes' share of each direct FRF at ω_r, which gives every
    // DOF a spurious share of modes it does not move in (a y DOF in a vertical bending mode):
    // cross terms between DOFs of different directions suffer most. Bounds from the measured
    // values, with margin for platform round-off.
    assert!(with_signs < 0.35, "estimate error {with_signs}");
    assert!(
        bending_error < 0.12,
        "estimate error between y and z DOFs {bending_error}"
    );
    assert!(
        without_signs > 3.0 * with_signs,
        "signs made no difference: {without_signs} vs {with_signs}"
    );
}

#[test]
fn estimate_errors_name_the_missing_data() {
    let c = case();
    let n = c.exact.outputs().len();
    let reference = [Dof::new(102, Direction::Uz)];
    let only_direct: Vec<bool> = (0..n * n).map(|k| k / n == k % n).collect();
    let e = estimate_cross_receptances(&c.exact, &only_direct, &reference, &c.omega, &c.zeta).unwrap_err();
    assert!(
        e.to_string().contains("no cross FRF between") && e.to_string().contains("reference"),
        "{e}"
    );
    let none = vec![false; n * n];
    let e = estimate_cross_receptances(&c.exact, &none, &reference, &c.omega, &c.zeta).unwrap_err();
    assert!(e.to_string().contains("no direct FRF at"), "{e}");
    let all = vec![true; n * n];
    let e = estimate_cross_receptances(&c.exact, &all, &reference, &[1e6], &[0.02]).unwrap_err();
    assert!(e.to_string().contains("outside the FRF grid"), "{e}");
}
