//! [`CouplingPlan::couple`]: the kernel driven over every line of whole FRF arrays.

use super::*;

impl CouplingPlan {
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
        // Each component's required rows and columns, gathered per batch of lines into small
        // buffers instead of copying whole arrays (the copies and their page faults dominated
        // short per-pose couplings in sweeps).
        let index: Vec<(Vec<usize>, Vec<usize>)> = components
            .iter()
            .enumerate()
            .map(|(c, frf)| {
                Ok((
                    frf.outputs().require_all(&self.required[c], "FRF outputs")?,
                    frf.inputs().require_all(&self.required[c], "FRF inputs")?,
                ))
            })
            .collect::<Result<_>>()?;
        let mut ws = self.workspace().with_condition_estimate(options.condition_estimate);
        let (mut y_re, mut y_im) = (std::mem::take(&mut ws.y_re), std::mem::take(&mut ws.y_im));
        let no = self.outputs.len();
        let mut out = FrfArray::zeros(grid.clone(), self.output_labels.clone(), self.output_labels.clone());
        let mut rcond = Vec::with_capacity(grid.len());
        let mut a_store = options
            .keep_a
            .then(|| Vec::with_capacity(grid.len() * self.rows.len() * no));
        let threshold = options.singular_rcond;
        let mut line_rcond = [0.0; LANES];
        let nr = self.rows.len();
        let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
        let out_data = out.data_mut();
        // Offsets of the required entries within one line's block, row-major like the gather
        // buffers, so each buffer entry is filled with one lane-wide store.
        let offsets: Vec<Vec<usize>> = components
            .iter()
            .zip(&index)
            .map(|(frf, (rows, cols))| {
                let width = frf.inputs().len();
                rows.iter()
                    .flat_map(|&r| cols.iter().map(move |&k| r * width + k))
                    .collect()
            })
            .collect();
        for f0 in (0..grid.len()).step_by(LANES) {
            let nl = LANES.min(grid.len() - f0);
            for (c, frf) in components.iter().enumerate() {
                let data = frf.data();
                let block = frf.outputs().len() * frf.inputs().len();
                // Lanes past a partial batch repeat its last line; their results are not read.
                let starts: [usize; LANES] = std::array::from_fn(|l| (f0 + l.min(nl - 1)) * block);
                let base = self.block_offsets[c];
                for (t, &off) in offsets[c].iter().enumerate() {
                    let v: [c64; LANES] = std::array::from_fn(|l| data[starts[l] + off]);
                    y_re[base + t] = std::array::from_fn(|l| v[l].re);
                    y_im[base + t] = std::array::from_fn(|l| v[l].im);
                }
            }
            self.with_blocks(&y_re, &y_im, |blocks| {
                self.solve_gathered(
                    &omegas[f0..f0 + nl],
                    blocks,
                    &mut ws,
                    &mut out_data[f0 * no * no..(f0 + nl) * no * no],
                    &mut line_rcond[..nl],
                )
            });
            for (lane, &rc) in line_rcond[..nl].iter().enumerate() {
                let f = f0 + lane;
                if !(rc > threshold) && nr > 0 {
                    return Err(CoreError::SingularInterface {
                        frequency_hz: grid.hz()[f],
                        index: f,
                        rcond: rc,
                        pairs: self.pair_names.clone(),
                    });
                }
                rcond.push(rc);
            }
            if let Some(store) = a_store.as_mut() {
                for lane in 0..nl {
                    let a = ws.rhs_re.iter().zip(&ws.rhs_im);
                    store.extend(a.map(|(re, im)| c64::new(re[lane], im[lane])));
                }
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
    /// How each line's reciprocal condition number is estimated.
    pub condition_estimate: ConditionEstimate,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        // 1e-13 leaves ~3 significant digits at double precision: below that the coupled
        // receptance is noise, and a genuinely singular interface lands far lower.
        Self {
            keep_a: false,
            singular_rcond: 1e-13,
            condition_estimate: ConditionEstimate::HagerHigham,
        }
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
