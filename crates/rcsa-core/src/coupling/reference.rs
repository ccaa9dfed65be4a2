//! The coupling formula and modal synthesis as plain dense code, one line at a time: the
//! oracle the kernels are tested against (docs/theory.md §4–§5). Nothing here is fast.
//!
//! With Y the block-diagonal receptance of all components over all their DOFs, B the signed
//! gap matrix (row: a joint axis q of a non-free direction, q·u_b − q·u_a) and
//! Γ = diag(1/(k + iωc)) the joints' compliance (0 for a rigid direction), per line
//!
//! ```text
//! Y_c = Y − Y Bᵀ (B Y Bᵀ + Γ)⁻¹ B Y
//! ```
//!
//! restricted to the outputs. A mapped point ([`PointMap`]) is seen through its map: its
//! B entries are q · G over the point's six stored DOFs.

use faer::linalg::solvers::Solve;
use faer::Mat;

use super::{ContactPair, OutputRef, PointMap};
use crate::c64;
use crate::dof::{Direction, Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::grid::FrequencyGrid;
use crate::joint::JointDirection;
use crate::modal::ModalModel;

/// Y_c at `outputs` on every line of the components' common grid. Each component's array must
/// be square (the same DOFs as outputs and inputs).
pub fn couple(
    components: &[&FrfArray],
    pairs: &[ContactPair],
    outputs: &[OutputRef],
    maps: &[PointMap],
) -> Result<FrfArray> {
    let bad = |reason: String| CoreError::InvalidCoupling { reason };
    let grid = components.first().ok_or_else(|| bad("no components".into()))?.grid();
    let mut offset = vec![0];
    for (c, frf) in components.iter().enumerate() {
        if frf.grid() != grid || frf.outputs() != frf.inputs() {
            return Err(bad(format!("component {c}: another grid, or not square")));
        }
        offset.push(offset[c] + frf.outputs().len());
    }
    let at = |c: usize, dof: Dof| -> Result<usize> {
        let frf = components.get(c).ok_or_else(|| bad(format!("component {c}")))?;
        Ok(offset[c] + frf.outputs().require_all(&[dof], "reference coupling")?[0])
    };
    // B and Γ's laws, one row per non-free joint direction.
    let n = offset[components.len()];
    let mut rows: Vec<(Vec<f64>, JointDirection)> = Vec::new();
    for p in pairs {
        for (d, &law) in p.joint.directions().iter().enumerate() {
            if law == JointDirection::Free {
                continue;
            }
            let (q, first) = (p.joint.frame()[d % 3], if d < 3 { 0 } else { 3 });
            let mut row = vec![0.0; n];
            for (side, sign) in [(p.b, 1.0), (p.a, -1.0)] {
                let coefs: [f64; 6] = match maps.iter().find(|m| m.point == side) {
                    Some(m) => std::array::from_fn(|j| (0..3).map(|k| q[k] * m.map[first + k][j]).sum()),
                    None => std::array::from_fn(|j| if j / 3 == first / 3 { q[j % 3] } else { 0.0 }),
                };
                for (j, &dir) in Direction::ALL.iter().enumerate().filter(|&(j, _)| coefs[j] != 0.0) {
                    row[at(side.component, Dof::new(side.point, dir))?] += sign * coefs[j];
                }
            }
            rows.push((row, law));
        }
    }
    let b = Mat::from_fn(rows.len(), n, |r, j| c64::new(rows[r].0[j], 0.0));
    let out_at: Vec<usize> = outputs.iter().map(|o| at(o.component, o.dof)).collect::<Result<_>>()?;
    let labels = DofSet::new(outputs.iter().map(|o| o.dof).collect(), "reference outputs")?;
    let mut result = FrfArray::zeros(grid.clone(), labels.clone(), labels);
    for f in 0..grid.len() {
        let mut y = Mat::<c64>::zeros(n, n);
        for (c, frf) in components.iter().enumerate() {
            let m = frf.outputs().len();
            y.as_mut()
                .submatrix_mut(offset[c], offset[c], m, m)
                .copy_from(frf.at(f));
        }
        let by = &b * &y;
        let mut z = &by * b.transpose();
        for (r, (_, law)) in rows.iter().enumerate() {
            z[(r, r)] += law.compliance(grid.omega(f)).unwrap_or_default();
        }
        let yc = &y - &y * b.transpose() * z.partial_piv_lu().solve(&by);
        for (i, &oi) in out_at.iter().enumerate() {
            for (j, &oj) in out_at.iter().enumerate() {
                result.at_mut(f)[(i, j)] = yc[(oi, oj)];
            }
        }
    }
    Ok(result)
}

/// Y_ij(ω) = Σ_r φ_ir φ_jr / (m_r (ω_r² − ω² + 2i ζ_r ω ω_r)) + R_ij over all the model's
/// DOFs on `grid`, summed mode by mode.
pub fn synthesize(model: &ModalModel, grid: &FrequencyGrid) -> FrfArray {
    let (n, phi) = (model.dofs().len(), model.shapes());
    let mut out = FrfArray::zeros(grid.clone(), model.dofs().clone(), model.dofs().clone());
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let mut y = out.at_mut(f);
        for r in 0..model.nmodes() {
            let (wr, zr, mr) = (model.omega()[r], model.zeta()[r], model.modal_mass()[r]);
            let h = c64::new(mr * (wr * wr - w * w), mr * 2.0 * zr * w * wr).inv();
            for i in 0..n {
                for j in 0..n {
                    y[(i, j)] += h * (phi[(i, r)] * phi[(j, r)]);
                }
            }
        }
        if let Some(res) = model.residual() {
            for i in 0..n {
                for j in 0..n {
                    y[(i, j)] += res[(i, j)];
                }
            }
        }
    }
    out
}
