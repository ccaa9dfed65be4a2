//! Cross receptances from direct FRFs alone: the source paper's eqs. 7–11 (THEORY §4).
//!
//! At a well-separated natural frequency ω_r a direct receptance is dominated by its own mode,
//! R_qq(ω_r) ≈ φ_qr² / (2i ζ_r ω_r²), so |φ_qr| = sqrt(|R_qq(ω_r)| · 2 ζ_r ω_r²) (eq. 9), and the
//! cross terms follow as R_pq(ω) = Σ_r φ_pr φ_qr / (ω_r² − ω² + 2i ζ_r ω ω_r) (eqs. 10–11).
//! The square root loses the sign of φ_qr. Here it is resolved against a reference DOF whose
//! cross FRF to every other DOF is known (a fixed-reference modal test): at ω_r,
//! R_q,ref · 2i ζ_r ω_r² ≈ φ_qr φ_ref,r, whose sign with φ_ref,r > 0 by convention gives
//! sign(φ_qr) = −sign(Im R_q,ref(ω_r)). One axis-aligned reference rarely moves in every mode
//! of a symmetric part (a vertical sensor misses lateral bending), so several references may be
//! given (a multi-reference test); each mode takes the one whose own direct estimate |φ_ref,r| is
//! largest. A cross FRF whose imaginary part is exactly zero (the DOF does not move in that
//! mode) keeps the positive root.
//!
//! The estimate ignores the other modes' contributions at ω_r and everything outside the listed
//! modes, so it is an approximation; measured entries are kept as measured.

use faer::Mat;

use crate::c64;
use crate::dof::Dof;
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::grid::FrequencyGrid;

/// Result of [`estimate_cross_receptances`].
#[derive(Debug, Clone)]
pub struct CrossEstimate {
    /// The square receptance matrix with every entry that was not measured estimated.
    pub receptance: FrfArray,
    /// Estimated mass-normalised shapes, `DOFs × modes` (eq. 9 with signs resolved).
    pub shapes: Mat<f64>,
    /// The reference each mode's signs were taken from.
    pub references: Vec<Dof>,
}

/// Fills the entries of the square `frf` that `measured` (row-major, outputs × inputs) marks
/// as missing with the eqs. 7–11 estimate from modes `omega` (rad/s) and `zeta`, signs from
/// `references`.
///
/// Needs every direct FRF and, for every DOF, its cross FRF with every reference (either order,
/// by reciprocity). Fails naming the DOF or mode on a missing FRF, a mode outside the grid or
/// bad modal data.
pub fn estimate_cross_receptances(
    frf: &FrfArray,
    measured: &[bool],
    references: &[Dof],
    omega: &[f64],
    zeta: &[f64],
) -> Result<CrossEstimate> {
    let bad = |reason: String| CoreError::CrossEstimate { reason };
    let n = frf.outputs().len();
    if frf.inputs() != frf.outputs() {
        return Err(bad("the FRF matrix must have equal output and input DOFs".into()));
    }
    if measured.len() != n * n {
        return Err(CoreError::DimensionMismatch {
            context: "measured-entry mask".into(),
            expected: n * n,
            found: measured.len(),
        });
    }
    if omega.len() != zeta.len() || omega.is_empty() {
        return Err(bad(format!(
            "{} natural frequencies and {} damping ratios; give one ratio per mode, at least one mode",
            omega.len(),
            zeta.len()
        )));
    }
    if references.is_empty() {
        return Err(bad("no reference DOF to fix the signs of the shapes".into()));
    }
    let refs: Vec<usize> = references
        .iter()
        .map(|d| frf.outputs().require(d, "reference DOFs of the estimate"))
        .collect::<Result<_>>()?;
    let dofs = frf.outputs().as_slice();
    for q in 0..n {
        if !measured[q * n + q] {
            return Err(bad(format!("no direct FRF at {}", dofs[q])));
        }
        for &r0 in &refs {
            if !(measured[q * n + r0] || measured[r0 * n + q]) {
                return Err(bad(format!(
                    "no cross FRF between {} and the reference {} to fix the sign of its shapes",
                    dofs[q], dofs[r0]
                )));
            }
        }
    }
    let mut shapes = Mat::<f64>::zeros(n, omega.len());
    let mut chosen = Vec::with_capacity(omega.len());
    for (r, (&w, &z)) in omega.iter().zip(zeta).enumerate() {
        if !(w.is_finite() && w > 0.0 && z.is_finite() && z > 0.0 && z < 1.0) {
            return Err(bad(format!(
                "mode {r}: natural frequency {w} rad/s and damping ratio {z} must be positive (ζ < 1)"
            )));
        }
        // The matrix at ω_r: one interpolated line.
        let hz = w / (2.0 * std::f64::consts::PI);
        let at_mode = FrequencyGrid::from_hz(vec![hz])
            .and_then(|g| frf.interpolated(&g))
            .map_err(|_| bad(format!("mode {r} at {hz:.6} Hz lies outside the FRF grid")))?;
        let sample = |o: usize, i: usize| at_mode.get(0, o, i);
        let magnitude: Vec<f64> = (0..n).map(|q| (sample(q, q).norm() * 2.0 * z * w * w).sqrt()).collect();
        let r0 = refs
            .iter()
            .copied()
            .max_by(|&a, &b| magnitude[a].total_cmp(&magnitude[b]))
            .expect("at least one reference");
        chosen.push(dofs[r0]);
        for q in 0..n {
            let cross = if measured[q * n + r0] {
                sample(q, r0)
            } else {
                sample(r0, q)
            };
            shapes[(q, r)] = if q == r0 || cross.im <= 0.0 {
                magnitude[q]
            } else {
                -magnitude[q]
            };
        }
    }
    let mut out = frf.clone();
    let grid = frf.grid().clone();
    for f in 0..grid.len() {
        let wf = grid.omega(f);
        let h: Vec<c64> = omega
            .iter()
            .zip(zeta)
            .map(|(&w, &z)| c64::new(1.0, 0.0) / c64::new(w * w - wf * wf, 2.0 * z * wf * w))
            .collect();
        let mut m = out.at_mut(f);
        for p in 0..n {
            for q in 0..n {
                if !measured[p * n + q] {
                    m[(p, q)] = (0..omega.len()).map(|r| h[r] * (shapes[(p, r)] * shapes[(q, r)])).sum();
                }
            }
        }
    }
    Ok(CrossEstimate {
        receptance: out,
        shapes,
        references: chosen,
    })
}
