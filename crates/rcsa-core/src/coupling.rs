//! Multi-point coupling with flexible joints (THEORY §5): for components with block-diagonal
//! receptance Y and signed Boolean gaps g = B u, per frequency
//!
//! ```text
//! A(ω)     = −(B Y Bᵀ + K_j⁻¹)⁻¹ (B Y)_{:,O}
//! Y_c,OO   = Y_OO + (Y Bᵀ)_{O,:} A
//! ```
//!
//! B is stored sparsely (each gap row touches one point on each side), so forming B Y, B Y Bᵀ
//! and (Y Bᵀ)_O costs O(rows · point size · block size) instead of dense products. Pairs with
//! both ends on one component need no special case: the cross terms come from the same block.

use faer::{MatMut, MatRef};

use crate::c64;
use crate::dense_lu::DenseLu;
use crate::dof::{Direction, Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::joint::{Joint, JointDirection};

/// A point of one component: the component's index and the point id of its DOF labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointRef {
    /// Index into the component list.
    pub component: usize,
    /// Point id (virtual point or node).
    pub point: u64,
}

/// One contact pair: gap g = Q (u_b − u_a) in the joint frame, joint force λ = K_j g.
#[derive(Debug, Clone)]
pub struct ContactPair {
    /// Name used in errors.
    pub name: String,
    /// First point.
    pub a: PointRef,
    /// Second point.
    pub b: PointRef,
    /// The joint; its DOF count (3 or 6) selects which DOFs of the points are coupled.
    pub joint: Joint,
}

/// A DOF of one component, requested as output (or kept for a later stage).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputRef {
    /// Index into the component list.
    pub component: usize,
    /// The DOF label within that component.
    pub dof: Dof,
}

/// One non-zero of a gap row of B.
#[derive(Debug, Clone, Copy)]
struct Entry {
    component: usize,
    local: usize,
    global: usize,
    coef: f64,
}

/// Coefficient below which a frame entry is treated as zero (keeps axis-aligned B sparse).
const FRAME_EPS: f64 = 1e-14;

/// Precomputed structure of one coupling problem: which DOFs of each component enter, the
/// sparse gap rows, their joint laws and the output indices.
#[derive(Debug, Clone)]
pub struct CouplingPlan {
    required: Vec<Vec<Dof>>,
    offsets: Vec<usize>,
    /// Sparse gap rows; each entry knows its component, so the per-line kernel does no lookups.
    rows: Vec<Vec<Entry>>,
    laws: Vec<JointDirection>,
    /// Outputs as global indices and as (component, local index).
    outputs: Vec<usize>,
    outputs_local: Vec<(usize, usize)>,
    output_labels: DofSet,
    pair_names: String,
}

impl CouplingPlan {
    /// Plans the coupling of components whose available DOFs are `components`.
    ///
    /// Fails, naming the culprit, on an unknown component, a pair point missing the DOFs its
    /// joint needs, a pair joining a point to itself, or two outputs with the same label.
    pub fn new(components: &[&DofSet], pairs: &[ContactPair], outputs: &[OutputRef]) -> Result<Self> {
        let bad = |reason: String| CoreError::InvalidCoupling { reason };
        let nc = components.len();
        let mut required: Vec<Vec<Dof>> = vec![Vec::new(); nc];
        let mut local: Vec<std::collections::HashMap<Dof, usize>> = vec![Default::default(); nc];
        let mut need = |c: usize, d: Dof, required: &mut Vec<Vec<Dof>>| -> usize {
            *local[c].entry(d).or_insert_with(|| {
                required[c].push(d);
                required[c].len() - 1
            })
        };
        for o in outputs {
            if o.component >= nc {
                return Err(bad(format!("output {} names component {} of {nc}", o.dof, o.component)));
            }
            components[o.component].require(&o.dof, &format!("outputs of component {}", o.component))?;
        }
        // First pass: local indices per component; outputs first so they keep a stable order.
        let out_local: Vec<(usize, usize)> = outputs
            .iter()
            .map(|o| (o.component, need(o.component, o.dof, &mut required)))
            .collect();
        // (component, local index, coefficient) terms of each gap row, with its joint law.
        type LocalRow = (Vec<(usize, usize, f64)>, JointDirection);
        let mut local_rows: Vec<LocalRow> = Vec::new();
        for p in pairs {
            for side in [p.a, p.b] {
                if side.component >= nc {
                    return Err(bad(format!(
                        "pair `{}` names component {} of {nc}",
                        p.name, side.component
                    )));
                }
            }
            if p.a == p.b {
                return Err(bad(format!(
                    "pair `{}` joins point {} of component {} to itself",
                    p.name, p.a.point, p.a.component
                )));
            }
            let q = p.joint.frame();
            for (d, law) in p.joint.directions().iter().enumerate() {
                if *law == JointDirection::Free {
                    continue;
                }
                let (axis, dirs) = if d < 3 {
                    (q[d], [Direction::Ux, Direction::Uy, Direction::Uz])
                } else {
                    (q[d - 3], [Direction::Rx, Direction::Ry, Direction::Rz])
                };
                let mut row = Vec::new();
                for (side, sign) in [(p.b, 1.0), (p.a, -1.0)] {
                    for (k, &dir) in dirs.iter().enumerate() {
                        if axis[k].abs() <= FRAME_EPS {
                            continue;
                        }
                        let dof = Dof::new(side.point, dir);
                        components[side.component].require(
                            &dof,
                            &format!("component {} (pair `{}`, joint direction {d})", side.component, p.name),
                        )?;
                        row.push((side.component, need(side.component, dof, &mut required), sign * axis[k]));
                    }
                }
                local_rows.push((row, *law));
            }
        }
        let mut offsets = vec![0; nc + 1];
        for c in 0..nc {
            offsets[c + 1] = offsets[c] + required[c].len();
        }
        let rows = local_rows
            .iter()
            .map(|(r, _)| {
                r.iter()
                    .map(|&(c, i, v)| Entry {
                        component: c,
                        local: i,
                        global: offsets[c] + i,
                        coef: v,
                    })
                    .collect()
            })
            .collect();
        let laws = local_rows.iter().map(|(_, l)| *l).collect();
        let labels: Vec<Dof> = outputs.iter().map(|o| o.dof).collect();
        let output_labels = DofSet::new(
            labels,
            "coupled outputs (relabel points so outputs of different components differ)",
        )
        .map_err(|e| bad(e.to_string()))?;
        let outputs = out_local.iter().map(|&(c, i)| offsets[c] + i).collect();
        Ok(Self {
            required,
            offsets,
            rows,
            laws,
            outputs,
            outputs_local: out_local,
            output_labels,
            pair_names: pairs.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", "),
        })
    }

    /// The DOFs of component `c` whose receptances the plan needs, in the order the blocks
    /// passed to [`CouplingPlan::solve_line`] must use.
    pub fn required_dofs(&self, c: usize) -> &[Dof] {
        &self.required[c]
    }

    /// Number of constraint rows (non-free joint directions).
    pub fn nconstraints(&self) -> usize {
        self.rows.len()
    }

    /// Output labels of the coupled receptance.
    pub fn output_labels(&self) -> &DofSet {
        &self.output_labels
    }

    /// Names of the coupled pairs, comma separated.
    pub fn pair_names(&self) -> &str {
        &self.pair_names
    }

    /// Buffers for [`CouplingPlan::solve_line`], allocated once per sweep.
    pub fn workspace(&self) -> CouplingWorkspace {
        let (nr, ng, no) = (self.rows.len(), *self.offsets.last().unwrap_or(&0), self.outputs.len());
        let zero = c64::new(0.0, 0.0);
        CouplingWorkspace {
            by: vec![zero; nr * ng],
            ybt: vec![zero; no * nr],
            a: vec![zero; nr * no],
            noutputs: no,
            lu: DenseLu::new(nr),
        }
    }

    /// Couples one frequency line. `blocks[c]` is component c's receptance over
    /// [`CouplingPlan::required_dofs`]`(c)`. Writes the coupled receptance at the outputs into
    /// `out` (`outputs × outputs`) and returns the reciprocal condition estimate of the
    /// interface system; the A matrix stays in the workspace ([`CouplingWorkspace::a`]).
    pub fn solve_line(
        &self,
        omega: f64,
        blocks: &[MatRef<'_, c64>],
        ws: &mut CouplingWorkspace,
        mut out: MatMut<'_, c64>,
    ) -> f64 {
        let nr = self.rows.len();
        let no = self.outputs.len();
        let ng = *self.offsets.last().unwrap_or(&0);
        let zero = c64::new(0.0, 0.0);
        debug_assert_eq!(blocks.len(), self.required.len());
        // B Y over all required DOFs (only same-component entries are non-zero).
        for (r, row) in self.rows.iter().enumerate() {
            let by = &mut ws.by[r * ng..(r + 1) * ng];
            by.fill(zero);
            for e in row {
                let (off, blk) = (self.offsets[e.component], blocks[e.component]);
                for (h, v) in blk.row(e.local).iter().enumerate() {
                    by[off + h] += v * e.coef;
                }
            }
        }
        // Z = B Y Bᵀ + K⁻¹.
        {
            let z = ws.lu.matrix_slice_mut();
            for r in 0..nr {
                let by = &ws.by[r * ng..(r + 1) * ng];
                for (s, row) in self.rows.iter().enumerate() {
                    z[r * nr + s] = row.iter().map(|e| by[e.global] * e.coef).sum();
                }
                z[r * nr + r] += self.laws[r].compliance(omega).unwrap_or_default();
            }
        }
        let rcond = ws.lu.factor();
        // A = −Z⁻¹ (B Y)_{:,O}.
        for r in 0..nr {
            for (k, &o) in self.outputs.iter().enumerate() {
                ws.a[r * no + k] = -ws.by[r * ng + o];
            }
        }
        if nr > 0 {
            ws.lu.solve_row_major_in_place(&mut ws.a, no);
        }
        // (Y Bᵀ)_{O,:}: only entries of a row on the output's own component contribute.
        for (k, &(oc, ol)) in self.outputs_local.iter().enumerate() {
            let y = blocks[oc].row(ol);
            for (s, row) in self.rows.iter().enumerate() {
                ws.ybt[k * nr + s] = row
                    .iter()
                    .filter(|e| e.component == oc)
                    .map(|e| y[e.local] * e.coef)
                    .sum();
            }
        }
        for (i, &(ci, li)) in self.outputs_local.iter().enumerate() {
            for (j, &(cj, lj)) in self.outputs_local.iter().enumerate() {
                let mut acc = if ci == cj { blocks[ci][(li, lj)] } else { zero };
                for s in 0..nr {
                    acc += ws.ybt[i * nr + s] * ws.a[s * no + j];
                }
                out[(i, j)] = acc;
            }
        }
        rcond
    }

    /// Couples every line of the components' FRF arrays. Each array must hold (at least) the
    /// required DOFs as both outputs and inputs, on the same grid.
    pub fn couple(&self, components: &[&FrfArray], options: &CouplingOptions) -> Result<CoupledFrf> {
        let nc = self.required.len();
        if components.len() != nc {
            return Err(CoreError::DimensionMismatch {
                context: "coupled components".into(),
                expected: nc,
                found: components.len(),
            });
        }
        let grid = components
            .first()
            .map(|c| c.grid().clone())
            .ok_or_else(|| CoreError::InvalidCoupling {
                reason: "no components".into(),
            })?;
        if let Some(c) = components.iter().position(|c| c.grid() != &grid) {
            return Err(CoreError::InvalidCoupling {
                reason: format!("component {c} has a different frequency grid from component 0"),
            });
        }
        let selected: Vec<FrfArray> = components
            .iter()
            .enumerate()
            .map(|(c, frf)| frf.select(&self.required[c], &self.required[c]))
            .collect::<Result<_>>()?;
        let mut ws = self.workspace();
        let no = self.outputs.len();
        let mut out = FrfArray::zeros(grid.clone(), self.output_labels.clone(), self.output_labels.clone());
        let mut rcond = Vec::with_capacity(grid.len());
        let mut a_store = options
            .keep_a
            .then(|| Vec::with_capacity(grid.len() * self.rows.len() * no));
        let threshold = options.singular_rcond;
        let mut blocks: Vec<MatRef<'_, c64>> = Vec::with_capacity(selected.len());
        for f in 0..grid.len() {
            blocks.clear();
            blocks.extend(selected.iter().map(|s| s.at(f)));
            let rc = self.solve_line(grid.omega(f), &blocks, &mut ws, out.at_mut(f));
            if !(rc > threshold) && !self.rows.is_empty() {
                return Err(CoreError::SingularInterface {
                    frequency_hz: grid.hz()[f],
                    index: f,
                    rcond: rc,
                    pairs: self.pair_names.clone(),
                });
            }
            rcond.push(rc);
            if let Some(store) = a_store.as_mut() {
                store.extend_from_slice(&ws.a);
            }
        }
        Ok(CoupledFrf {
            receptance: out,
            rcond,
            a: a_store,
            nconstraints: self.rows.len(),
        })
    }
}

/// Options of [`CouplingPlan::couple`].
#[derive(Debug, Clone)]
pub struct CouplingOptions {
    /// Keep the A matrix of every line.
    pub keep_a: bool,
    /// Reciprocal condition at or below which the interface counts as singular.
    pub singular_rcond: f64,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        // 1e-13 leaves ~3 significant digits at double precision: below that the coupled
        // receptance is noise, and a genuinely singular interface lands far lower.
        Self {
            keep_a: false,
            singular_rcond: 1e-13,
        }
    }
}

/// Per-line work buffers of a [`CouplingPlan`].
#[derive(Debug)]
pub struct CouplingWorkspace {
    /// B Y, row-major `constraints × required DOFs`.
    by: Vec<c64>,
    /// (Y Bᵀ)_{O,:}, row-major `outputs × constraints`.
    ybt: Vec<c64>,
    /// A, row-major `constraints × outputs`.
    a: Vec<c64>,
    noutputs: usize,
    lu: DenseLu,
}

impl CouplingWorkspace {
    /// The A matrix of the last solved line, `constraints × outputs`.
    pub fn a(&self) -> MatRef<'_, c64> {
        MatRef::from_row_major_slice(&self.a, self.lu.size(), self.noutputs)
    }
}

/// Result of [`CouplingPlan::couple`].
#[derive(Debug, Clone)]
pub struct CoupledFrf {
    /// Coupled receptance at the outputs.
    pub receptance: FrfArray,
    /// Reciprocal condition estimate of the interface system per line.
    pub rcond: Vec<f64>,
    /// A matrices, `[line][constraint][output]`, if requested.
    pub a: Option<Vec<c64>>,
    /// Number of constraint rows.
    pub nconstraints: usize,
}
