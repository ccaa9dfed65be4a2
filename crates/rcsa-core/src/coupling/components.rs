//! [`CouplingPlan::couple_components`]: the coupling of whole frequency grids from components
//! given as tabulated receptances or as modal data, chunk by chunk of lines, the entry point
//! both the product (rcsa-machine's stages) and the per-position benchmark call.
//!
//! Per chunk of [`CHUNK`] lines, each component's required block is written lane-minor:
//! gathered from its FRF array (only the upper triangle if it is declared symmetric) or
//! synthesised from its mode shapes and cached [`ModalFactors`] (packed upper triangles, never
//! stored for the whole grid). The chunk's batches are then coupled while those blocks are in
//! cache. When every block of a batch is symmetric, the kernel forms half of Z and factors it
//! symmetrically.

use super::*;
use crate::grid::FrequencyGrid;
use crate::modal::ModalModel;
use crate::synthesis::{ModalFactors, SynthesisWorkspace};

/// Lines per chunk: a multiple of [`LANES`], small enough that a chunk's synthesised blocks
/// stay in L2 between synthesis and coupling.
const CHUNK: usize = 64;

/// Where one component's receptances come from, for [`CouplingPlan::couple_components`].
#[derive(Debug, Clone, Copy)]
pub enum Component<'a> {
    /// Tabulated receptances in general (measured ones): every required entry is read.
    Tabulated(&'a FrfArray),
    /// Tabulated receptances that are symmetric, Y = Yᵀ: synthesised or coupled from symmetric
    /// parts through joints (the coupling formula keeps the symmetry). Only the upper triangle
    /// of the required block is read; its mirror image is what gets coupled.
    Symmetric(&'a FrfArray),
    /// Receptances synthesised from modal data at the required DOFs,
    /// Y = Φ diag(h(ω)) Φᵀ (+ R), chunk by chunk: `model`'s DOFs must include the required ones
    /// (typically its mode shapes projected onto virtual points at this position), and
    /// `factors` its modal factors on the coupling's grid ([`ModalFactors::new`] or
    /// [`ModalFactors::compressed`], computed once per sweep since they do not depend on the
    /// shapes).
    Modal {
        /// The modal model, its DOFs including the required ones.
        model: &'a ModalModel,
        /// Its modal factors on the grid.
        factors: &'a ModalFactors,
    },
}

/// One component, ready to fill a chunk's blocks.
enum Source<'a> {
    /// Per required entry (i, j) of the block as the kernel reads it (row-major n², or the
    /// packed upper triangle), its offset within one line of the FRF array.
    Tabulated {
        frf: &'a FrfArray,
        offsets: Vec<usize>,
        symmetric: bool,
    },
    Modal {
        factors: &'a ModalFactors,
        ws: SynthesisWorkspace,
    },
}

impl Source<'_> {
    fn symmetric(&self) -> bool {
        match self {
            Source::Tabulated { symmetric, .. } => *symmetric,
            Source::Modal { .. } => true,
        }
    }
}

impl CouplingPlan {
    /// Couples every line of `grid` with component c's receptances from `components[c]`.
    /// Tabulated components must hold (at least) the required DOFs as outputs and inputs on
    /// `grid`; modal ones the required DOFs, with factors made on `grid` for a model of the
    /// same natural frequencies, damping and modal masses.
    ///
    /// Fails, naming the component, on a wrong count, grid, missing DOF or mismatched factors,
    /// and on the first line whose interface is singular ([`CouplingOptions::singular_rcond`]).
    pub fn couple_components(
        &self,
        grid: &FrequencyGrid,
        components: &[Component<'_>],
        options: &CouplingOptions,
    ) -> Result<CoupledFrf> {
        let nc = self.required.len();
        if components.len() != nc {
            return Err(CoreError::DimensionMismatch {
                context: "coupled components".into(),
                expected: nc,
                found: components.len(),
            });
        }
        let mut sources: Vec<Source<'_>> = components
            .iter()
            .enumerate()
            .map(|(c, comp)| self.source(c, comp, grid))
            .collect::<Result<_>>()?;
        // Without A, lanes factored as Z = L D Lᵀ take their outputs from the forward sweep
        // alone (`CouplingWorkspace::outputs_only`), which saves the backward substitution.
        let mut ws = self.workspace().with_condition_estimate(options.condition_estimate);
        if !options.keep_a {
            ws = ws.outputs_only();
        }
        let (nl, nr, no) = (grid.len(), self.rows.len(), self.outputs.len());
        let mut out = FrfArray::zeros(grid.clone(), self.output_labels.clone(), self.output_labels.clone());
        let mut rcond = Vec::with_capacity(nl);
        let mut a_store = options.keep_a.then(|| Vec::with_capacity(nl * nr * no));
        let omegas: Vec<f64> = (0..nl).map(|f| grid.omega(f)).collect();
        // Per component, the entries of one batch's block and a chunk's blocks.
        let entries: Vec<usize> = sources.iter().map(|s| self.block_len(s)).collect();
        let mut chunk: Vec<(Vec<Lanes>, Vec<Lanes>)> = entries
            .iter()
            .map(|&e| (vec![ZERO; e * CHUNK / LANES], vec![ZERO; e * CHUNK / LANES]))
            .collect();
        let mut line_rcond = [0.0; LANES];
        let out_data = out.data_mut();
        for f0 in (0..nl).step_by(CHUNK) {
            let len = CHUNK.min(nl - f0);
            for (source, (re, im)) in sources.iter_mut().zip(chunk.iter_mut()) {
                fill_chunk(source, f0, len, re, im);
            }
            for b0 in (0..len).step_by(LANES) {
                let (f, lanes) = (f0 + b0, LANES.min(len - b0));
                let blocks: Vec<LaneBlock<'_>> = sources
                    .iter()
                    .zip(&chunk)
                    .zip(&entries)
                    .map(|((s, (re, im)), &e)| {
                        let at = b0 / LANES * e..(b0 / LANES + 1) * e;
                        LaneBlock {
                            re: &re[at.clone()],
                            im: &im[at],
                            symmetric: s.symmetric(),
                        }
                    })
                    .collect();
                self.solve_batch(
                    &omegas[f..f + lanes],
                    &blocks,
                    &mut ws,
                    &mut out_data[f * no * no..(f + lanes) * no * no],
                    &mut line_rcond[..lanes],
                );
                for (lane, &rc) in line_rcond[..lanes].iter().enumerate() {
                    if !(rc > options.singular_rcond) && nr > 0 {
                        return Err(CoreError::SingularInterface {
                            frequency_hz: grid.hz()[f + lane],
                            index: f + lane,
                            rcond: rc,
                            pairs: self.pair_names.clone(),
                        });
                    }
                    rcond.push(rc);
                }
                if let Some(store) = a_store.as_mut() {
                    for lane in 0..lanes {
                        let a = ws.rhs_re.iter().zip(&ws.rhs_im);
                        store.extend(a.map(|(re, im)| c64::new(re[lane], im[lane])));
                    }
                }
            }
        }
        Ok(CoupledFrf {
            receptance: out,
            rcond,
            a: a_store,
            nconstraints: nr,
        })
    }

    /// Component c checked against the plan and the grid, ready to fill blocks.
    fn source<'a>(&self, c: usize, component: &Component<'a>, grid: &FrequencyGrid) -> Result<Source<'a>> {
        let req = &self.required[c];
        let n = req.len();
        match *component {
            Component::Tabulated(frf) | Component::Symmetric(frf) => {
                if frf.grid() != grid {
                    return Err(CoreError::InvalidCoupling {
                        reason: format!("component {c}'s receptances are on another frequency grid"),
                    });
                }
                let rows = frf.outputs().require_all(req, "FRF outputs")?;
                let cols = frf.inputs().require_all(req, "FRF inputs")?;
                let width = frf.inputs().len();
                let symmetric = matches!(component, Component::Symmetric(_));
                // Packed when the plan sums Z term by term; mirrored from the upper triangle
                // into a full block otherwise (B Y reads whole rows).
                let offsets = if symmetric && self.direct.is_some() {
                    (0..n)
                        .flat_map(|i| (i..n).map(move |j| (i, j)))
                        .map(|(i, j)| rows[i] * width + cols[j])
                        .collect()
                } else {
                    (0..n)
                        .flat_map(|i| (0..n).map(move |j| (i, j)))
                        .map(|(i, j)| match symmetric && j < i {
                            true => rows[j] * width + cols[i],
                            false => rows[i] * width + cols[j],
                        })
                        .collect()
                };
                Ok(Source::Tabulated {
                    frf,
                    offsets,
                    symmetric,
                })
            }
            Component::Modal { model, factors } => {
                if !factors.fits(model, grid) {
                    return Err(CoreError::InvalidCoupling {
                        reason: format!(
                            "component {c}'s modal factors were made for other modes or another grid than `{}` \
                             on this one",
                            model.name()
                        ),
                    });
                }
                let at = model.restricted(req)?;
                let mut ws = SynthesisWorkspace::default();
                factors.load_shapes(at.shapes(), at.residual(), &mut ws);
                Ok(Source::Modal { factors, ws })
            }
        }
    }

    /// Entries of one batch's block of `source` as the kernel reads it.
    fn block_len(&self, source: &Source<'_>) -> usize {
        match source {
            Source::Tabulated { offsets, .. } => offsets.len(),
            Source::Modal { ws, .. } => ws.loaded_dofs() * (ws.loaded_dofs() + 1) / 2,
        }
    }
}

/// Writes lines `f0 .. f0 + len` of `source` into lane-minor batches; the last batch's spare
/// lanes repeat its last line, whose results are not read.
fn fill_chunk(source: &mut Source<'_>, f0: usize, len: usize, re: &mut [Lanes], im: &mut [Lanes]) {
    match source {
        Source::Tabulated { frf, offsets, .. } => {
            let data = frf.data();
            let block = frf.outputs().len() * frf.inputs().len();
            let last = f0 + len - 1;
            for (b, l0) in (f0..f0 + len).step_by(LANES).enumerate() {
                let starts: [usize; LANES] = std::array::from_fn(|l| (l0 + l).min(last) * block);
                let (re, im) = (&mut re[b * offsets.len()..], &mut im[b * offsets.len()..]);
                for (t, &off) in offsets.iter().enumerate() {
                    let v: [c64; LANES] = std::array::from_fn(|l| data[starts[l] + off]);
                    re[t] = std::array::from_fn(|l| v[l].re);
                    im[t] = std::array::from_fn(|l| v[l].im);
                }
            }
        }
        Source::Modal { factors, ws } => factors.synthesize_lanes_packed(ws, f0, len, SplitLanesMut::new(re, im)),
    }
}
