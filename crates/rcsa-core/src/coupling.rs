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

use crate::batch_lu::{BatchLu, ConditionEstimate, LANES};
use crate::c64;
use crate::dof::{Direction, Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;
use crate::joint::{Joint, JointDirection};
use crate::simd::{prefetch_l2, Lanes};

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

/// One term of a direct sum over receptance entries: `coef · Y_component[at]`.
#[derive(Debug, Clone, Copy)]
struct Term {
    component: usize,
    /// Entry i·n + j of the component's required block.
    at: usize,
    /// Entry min(i, j)·n + max(i, j): the same value in a symmetric block, in its upper triangle.
    upper: usize,
    /// The same entry of the upper triangle packed row by row ([`packed_index`]).
    packed: usize,
    coef: f64,
}

/// Index of entry (i, j), i ≤ j, of an `n × n` upper triangle stored row by row: rows
/// 0 .. i hold n + (n − 1) + … + (n − i + 1) = i·n − i(i − 1)/2 entries.
fn packed_index(n: usize, i: usize, j: usize) -> usize {
    debug_assert!(i <= j && j < n);
    i * n - i * i.saturating_sub(1) / 2 + (j - i)
}

/// Index of entry (i, j) in a block of `len` entries: full (n²) or packed (symmetric).
fn block_index(n: usize, len: usize, i: usize, j: usize) -> usize {
    if len == n * n {
        i * n + j
    } else {
        packed_index(n, i.min(j), i.max(j))
    }
}

/// Where a direct sum reads a block's entries ([`Term`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// Entry (i, j) at i·n + j.
    Full,
    /// A symmetric full block, read in its upper triangle only.
    Upper,
    /// The upper triangle, packed.
    Packed,
}

/// Z = B Y Bᵀ and (B Y)_{:,O} as sums over receptance entries, term lists indexed by
/// `start[r·cols + s] .. start[r·cols + s + 1]`.
#[derive(Debug, Clone)]
struct DirectTerms {
    z: Vec<Term>,
    z_start: Vec<usize>,
    rhs: Vec<Term>,
    rhs_start: Vec<usize>,
}

/// Coefficient below which a frame entry is treated as zero (keeps axis-aligned B sparse).
const FRAME_EPS: f64 = 1e-14;

const ZERO: Lanes = [0.0; LANES];

// Lane helpers take and return arrays by value: through `&mut` lanes LLVM kept the loops scalar.
#[inline(always)]
fn axpy(acc: Lanes, x: Lanes, a: f64) -> Lanes {
    std::array::from_fn(|l| acc[l] + a * x[l])
}

/// dst += a · src over whole lane-minor slices.
#[inline(always)]
fn flat_axpy(dst: &mut [Lanes], src: &[Lanes], a: f64) {
    for (d, s) in dst.as_flattened_mut().iter_mut().zip(src.as_flattened()) {
        *d += a * s;
    }
}

#[inline(always)]
fn neg(x: Lanes) -> Lanes {
    std::array::from_fn(|l| -x[l])
}

/// Σ coef · Y over a direct sum's terms, each block read as `layouts` says.
/// A function, not a closure: LLVM compiled the closure outside the dispatched kernel, with
/// 2-wide vectors.
///
/// Each term also prefetches its entry one block further on. [`LaneBlocks`] and the lanes
/// `synthesize_lanes` writes for consecutive batches lie one after another in memory, so that
/// is the entry the next batch reads. A position-invariant side's blocks for every line do not
/// fit in L2 (8.8 MB packed for the 6-DOF benchmark), and without the hint these loads stalled
/// the kernel: 0.3–1.7 ms of 7.7–8.9 ms per position, run alternately. Where the next block is
/// not there (per-batch gathers) the hint costs two instructions per term and changes no
/// result.
#[inline(always)]
fn sum_terms(blocks: &[LaneBlock<'_>], layouts: &[Layout], terms: &[Term]) -> (Lanes, Lanes) {
    let (mut zr, mut zi) = (ZERO, ZERO);
    for t in terms {
        let b = &blocks[t.component];
        let at = match layouts[t.component] {
            Layout::Full => t.at,
            Layout::Upper => t.upper,
            Layout::Packed => t.packed,
        };
        zr = axpy(zr, b.re[at], t.coef);
        zi = axpy(zi, b.im[at], t.coef);
        prefetch_l2(b.re.as_ptr().wrapping_add(b.re.len() + at));
        prefetch_l2(b.im.as_ptr().wrapping_add(b.im.len() + at));
    }
    (zr, zi)
}

/// acc + a · b for complex lanes split into (re, im).
#[inline(always)]
fn cmac(acc: (Lanes, Lanes), a: (Lanes, Lanes), b: (Lanes, Lanes)) -> (Lanes, Lanes) {
    (
        std::array::from_fn(|l| acc.0[l] + a.0[l] * b.0[l] - a.1[l] * b.1[l]),
        std::array::from_fn(|l| acc.1[l] + a.0[l] * b.1[l] + a.1[l] * b.0[l]),
    )
}

/// a · b for complex lanes split into (re, im).
#[inline(always)]
fn cmul(a: (Lanes, Lanes), b: (Lanes, Lanes)) -> (Lanes, Lanes) {
    (
        std::array::from_fn(|l| a.0[l] * b.0[l] - a.1[l] * b.1[l]),
        std::array::from_fn(|l| a.0[l] * b.1[l] + a.1[l] * b.0[l]),
    )
}

/// Adds `law`'s compliance at each of `omegas` (one per lane) to z. Spare lanes of a partial
/// batch get the static compliance; callers replace them by an identity system.
#[inline(always)]
fn add_compliance_lanes(law: JointDirection, omegas: &[f64], zr: &mut Lanes, zi: &mut Lanes) {
    // Rigid rows add nothing and free directions have no row.
    if let JointDirection::Flexible { stiffness, damping } = law {
        let mut omega = ZERO;
        omega[..omegas.len()].copy_from_slice(omegas);
        // c64::inv's arithmetic, by value across lanes so it vectorises.
        let wc: Lanes = std::array::from_fn(|l| omega[l] * damping);
        let d: Lanes = std::array::from_fn(|l| stiffness * stiffness + wc[l] * wc[l]);
        *zr = std::array::from_fn(|l| zr[l] + stiffness / d[l]);
        *zi = std::array::from_fn(|l| zi[l] + (0.0 - wc[l] / d[l]));
    }
}

/// Precomputed structure of one coupling problem: which DOFs of each component enter, the
/// sparse gap rows, their joint laws and the output indices.
#[derive(Debug, Clone)]
pub struct CouplingPlan {
    required: Vec<Vec<Dof>>,
    offsets: Vec<usize>,
    /// Start of component c's `required × required` block in the lane-minor gather buffers.
    block_offsets: Vec<usize>,
    /// Sparse gap rows; each entry knows its component, so the per-line kernel does no lookups.
    rows: Vec<Vec<Entry>>,
    laws: Vec<JointDirection>,
    /// Outputs as global indices and as (component, local index).
    outputs: Vec<usize>,
    outputs_local: Vec<(usize, usize)>,
    output_labels: DofSet,
    pair_names: String,
    /// Set when summing Z and the right-hand sides term by term is cheaper than forming B Y
    /// (axis-aligned joints: about four terms per entry instead of a `rows × DOFs` buffer).
    direct: Option<DirectTerms>,
}

/// One component's required receptance block for one batch of [`LANES`] lines, lane-minor:
/// entry i·n + j (row-major over [`CouplingPlan::required_dofs`]) holds that entry of every
/// line of the batch, split into real and imaginary parts: the layout
/// [`crate::ModalFactors::synthesize_lanes`] writes. A symmetric block may instead hold only
/// its upper triangle row by row, n(n + 1)/2 entries ((i, j), i ≤ j, at
/// i·n − i(i − 1)/2 + j − i), as [`CouplingPlan::gather_lanes`] stores symmetric receptances:
/// that halves the memory a position-invariant side streams at every position. The length
/// tells the layouts apart.
#[derive(Debug, Clone, Copy)]
pub struct LaneBlock<'a> {
    /// Real parts, `n²` entries (n(n + 1)/2 packed).
    pub re: &'a [[f64; LANES]],
    /// Imaginary parts, as many.
    pub im: &'a [[f64; LANES]],
    /// Whether entry (i, j) equals entry (j, i) bit for bit, as in the blocks
    /// [`crate::ModalFactors::synthesize_lanes`] writes. When every block of a batch is, the
    /// kernel reads only their upper triangles, forms half of Z and mirrors it, and takes
    /// (Y Bᵀ)_{O,:} as the transpose of (B Y)_{:,O}: half the memory traffic. Claiming it of a
    /// block that is not symmetric couples the mirror image of its upper triangle.
    pub symmetric: bool,
}

/// A component's required receptances on every line, gathered once into [`LaneBlock`]s (for
/// a position-invariant side coupled at many positions).
#[derive(Debug, Clone)]
pub struct LaneBlocks {
    re: Vec<[f64; LANES]>,
    im: Vec<[f64; LANES]>,
    block: usize,
    nlines: usize,
    symmetric: bool,
}

impl LaneBlocks {
    /// Number of lines.
    pub fn nlines(&self) -> usize {
        self.nlines
    }

    /// Whether the receptances are symmetric bit for bit on every line (see
    /// [`LaneBlock::symmetric`]).
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }

    /// The block of batch `b` (lines `b·LANES ..`), packed when symmetric.
    ///
    /// # Panics
    /// If `b` is not below `⌈nlines / LANES⌉`.
    pub fn batch(&self, b: usize) -> LaneBlock<'_> {
        let r = b * self.block..(b + 1) * self.block;
        LaneBlock {
            re: &self.re[r.clone()],
            im: &self.im[r],
            symmetric: self.symmetric,
        }
    }
}

/// A rigid point whose receptances are described about another reference point: the pairs see
/// the motion `map · [u; θ]` of the component's six DOFs of `point` (e.g.
/// [`crate::rigid_transfer`] from the stored centre to the joint). Lets a cached projection serve
/// every joint location without copying the receptances.
#[derive(Debug, Clone, Copy)]
pub struct PointMap {
    /// The point the map applies to.
    pub point: PointRef,
    /// Motion seen by the pairs from the stored six DOFs (ux … rz).
    pub map: [[f64; 6]; 6],
}

impl CouplingPlan {
    /// Plans the coupling of components whose available DOFs are `components`.
    ///
    /// Fails, naming the culprit, on an unknown component, a pair point missing the DOFs its
    /// joint needs, a pair joining a point to itself, or two outputs with the same label.
    pub fn new(components: &[&DofSet], pairs: &[ContactPair], outputs: &[OutputRef]) -> Result<Self> {
        Self::with_point_maps(components, pairs, outputs, &[])
    }

    /// As [`CouplingPlan::new`], with the pairs seeing mapped motions at the points of `maps`
    /// (the DOFs the mapped gap rows touch must be present; a map no pair uses changes nothing).
    /// Outputs at a mapped point stay unmapped.
    pub fn with_point_maps(
        components: &[&DofSet],
        pairs: &[ContactPair],
        outputs: &[OutputRef],
        maps: &[PointMap],
    ) -> Result<Self> {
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
                    if let Some(m) = maps.iter().find(|m| m.point == side) {
                        // axis · (G u0)_{dirs} = Σ_m (Σ_k axis_k G[dir_k][m]) u0_m over all six.
                        let first = if d < 3 { 0 } else { 3 };
                        let coefs: [f64; 6] =
                            std::array::from_fn(|j| (0..3).map(|k| axis[k] * m.map[first + k][j]).sum());
                        let scale = coefs.iter().fold(0.0f64, |a, c| a.max(c.abs()));
                        for (j, &dir) in Direction::ALL.iter().enumerate() {
                            if coefs[j].abs() <= FRAME_EPS * scale {
                                continue;
                            }
                            let dof = Dof::new(side.point, dir);
                            components[side.component].require(
                                &dof,
                                &format!(
                                    "component {} (pair `{}`, mapped point {})",
                                    side.component, p.name, side.point
                                ),
                            )?;
                            row.push((
                                side.component,
                                need(side.component, dof, &mut required),
                                sign * coefs[j],
                            ));
                        }
                        continue;
                    }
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
        let mut block_offsets = vec![0; nc + 1];
        for c in 0..nc {
            offsets[c + 1] = offsets[c] + required[c].len();
            block_offsets[c + 1] = block_offsets[c] + required[c].len() * required[c].len();
        }
        let rows: Vec<Vec<Entry>> = local_rows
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
        let direct = direct_terms(&rows, &required, &out_local);
        Ok(Self {
            direct,
            required,
            offsets,
            block_offsets,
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

    /// Buffers for [`CouplingPlan::solve_lines`], allocated once per sweep.
    pub fn workspace(&self) -> CouplingWorkspace {
        let (nr, ng, no) = (self.rows.len(), *self.offsets.last().unwrap_or(&0), self.outputs.len());
        let zero = c64::new(0.0, 0.0);
        let nblock = *self.block_offsets.last().unwrap_or(&0);
        CouplingWorkspace {
            layouts: vec![Layout::Full; self.required.len()],
            y_re: vec![ZERO; nblock],
            y_im: vec![ZERO; nblock],
            // Only the B Y path uses these.
            by_re: vec![ZERO; if self.direct.is_some() { 0 } else { nr * ng }],
            by_im: vec![ZERO; if self.direct.is_some() { 0 } else { nr * ng }],
            ybt_re: vec![ZERO; no * nr],
            ybt_im: vec![ZERO; no * nr],
            out_re: vec![ZERO; no * no],
            out_im: vec![ZERO; no * no],
            a: vec![zero; nr * no],
            outputs_only: false,
            rhs_re: vec![ZERO; nr * no],
            rhs_im: vec![ZERO; nr * no],
            line_out: vec![zero; no * no],
            noutputs: no,
            lu: BatchLu::new(nr),
        }
    }

    /// Couples one frequency line. `blocks[c]` is component c's receptance over
    /// [`CouplingPlan::required_dofs`]`(c)`. Writes the coupled receptance at the outputs into
    /// `out` (`outputs × outputs`) and returns the reciprocal condition estimate of the
    /// interface system; the A matrix stays in the workspace ([`CouplingWorkspace::a`])
    /// unless it was made [`CouplingWorkspace::outputs_only`].
    /// Sweeps should prefer [`CouplingPlan::solve_lines`], which is several times faster.
    pub fn solve_line(
        &self,
        omega: f64,
        blocks: &[MatRef<'_, c64>],
        ws: &mut CouplingWorkspace,
        mut out: MatMut<'_, c64>,
    ) -> f64 {
        let mut rcond = [0.0];
        let mut line_out = std::mem::take(&mut ws.line_out);
        self.solve_lines(&[omega], blocks, ws, &mut line_out, &mut rcond);
        let no = self.outputs.len();
        for i in 0..no {
            for j in 0..no {
                out[(i, j)] = line_out[i * no + j];
            }
        }
        ws.line_out = line_out;
        rcond[0]
    }

    /// Couples up to [`LANES`] frequency lines at once, vectorised across lines.
    ///
    /// `blocks` holds, line by line, each component's receptance over
    /// [`CouplingPlan::required_dofs`] (`omegas.len() × components` views); `out` receives the
    /// lines' coupled receptances at the outputs, each row-major `outputs × outputs`, one after
    /// the other (the [`FrfArray`] layout); `rcond` receives each line's reciprocal condition
    /// estimate of the interface system. The lines' A matrices stay in the workspace
    /// unless it was made [`CouplingWorkspace::outputs_only`].
    ///
    /// # Panics
    /// If more than [`LANES`] lines are passed or the slice lengths do not match the plan
    /// (a programming error, not an input error).
    pub fn solve_lines(
        &self,
        omegas: &[f64],
        blocks: &[MatRef<'_, c64>],
        ws: &mut CouplingWorkspace,
        out: &mut [c64],
        rcond: &mut [f64],
    ) {
        let (nl, nc) = (omegas.len(), self.required.len());
        assert!(nl <= LANES, "at most {LANES} lines per batch, got {nl}");
        assert_eq!(blocks.len(), nl * nc, "one block per line and component");
        for (lane, line) in blocks.chunks_exact(nc).enumerate() {
            for (c, blk) in line.iter().enumerate() {
                let n = self.required[c].len();
                assert_eq!((blk.nrows(), blk.ncols()), (n, n), "block of component {c}");
                let base = self.block_offsets[c];
                // Row-major blocks (the FrfArray layout) take the contiguous path.
                let row_major = blk.try_as_row_major();
                for r in 0..n {
                    let (dst_re, dst_im) = (
                        &mut ws.y_re[base + r * n..base + (r + 1) * n],
                        &mut ws.y_im[base + r * n..base + (r + 1) * n],
                    );
                    match row_major {
                        Some(rm) => {
                            for ((re, im), v) in dst_re.iter_mut().zip(dst_im.iter_mut()).zip(rm.row(r).as_slice()) {
                                re[lane] = v.re;
                                im[lane] = v.im;
                            }
                        }
                        None => {
                            for (k, (re, im)) in dst_re.iter_mut().zip(dst_im.iter_mut()).enumerate() {
                                let v = blk[(r, k)];
                                re[lane] = v.re;
                                im[lane] = v.im;
                            }
                        }
                    }
                }
            }
        }
        let (y_re, y_im) = (std::mem::take(&mut ws.y_re), std::mem::take(&mut ws.y_im));
        self.with_blocks(&y_re, &y_im, |blocks| {
            self.solve_gathered(omegas, blocks, ws, out, rcond)
        });
        (ws.y_re, ws.y_im) = (y_re, y_im);
    }

    /// Calls `f` with each component's block within the gather buffers, built on the stack for
    /// up to four components (one small allocation per batch beyond that).
    fn with_blocks<R>(&self, re: &[Lanes], im: &[Lanes], f: impl FnOnce(&[LaneBlock<'_>]) -> R) -> R {
        const ON_STACK: usize = 4;
        let nc = self.required.len();
        let block = |c: usize| {
            let r = self.block_offsets[c]..self.block_offsets[c + 1];
            // Per-batch gathers are not checked for symmetry: that would read every entry twice.
            LaneBlock {
                re: &re[r.clone()],
                im: &im[r],
                symmetric: false,
            }
        };
        if nc <= ON_STACK {
            let empty = LaneBlock {
                re: &[],
                im: &[],
                symmetric: false,
            };
            let blocks: [LaneBlock<'_>; ON_STACK] = std::array::from_fn(|c| if c < nc { block(c) } else { empty });
            f(&blocks[..nc])
        } else {
            f(&(0..nc).map(block).collect::<Vec<_>>())
        }
    }

    /// Couples one batch of up to [`LANES`] lines whose receptances are already lane-minor
    /// ([`LaneBlock`], one per component): the fastest entry point, with no gather at all.
    /// `out` and `rcond` as in [`CouplingPlan::solve_lines`]; lanes past `omegas.len()` are
    /// ignored.
    ///
    /// # Panics
    /// If a block's length differs from its component's `required²` or more than [`LANES`]
    /// lines are passed (programming errors).
    pub fn solve_batch(
        &self,
        omegas: &[f64],
        blocks: &[LaneBlock<'_>],
        ws: &mut CouplingWorkspace,
        out: &mut [c64],
        rcond: &mut [f64],
    ) {
        assert!(
            omegas.len() <= LANES,
            "at most {LANES} lines per batch, got {}",
            omegas.len()
        );
        assert_eq!(blocks.len(), self.required.len(), "one block per component");
        let mut packed = false;
        for (c, b) in blocks.iter().enumerate() {
            let n = self.required[c].len();
            let (full, upper) = (n * n, n * (n + 1) / 2);
            let len = b.re.len();
            assert!(
                b.im.len() == len && (len == full || (b.symmetric && len == upper)),
                "block of component {c}: {full} entries, or {upper} if symmetric"
            );
            packed |= len != full;
        }
        if packed && self.direct.is_none() {
            // B Y reads whole rows of each block: unpack into the gather buffers.
            let (mut y_re, mut y_im) = (std::mem::take(&mut ws.y_re), std::mem::take(&mut ws.y_im));
            for (c, b) in blocks.iter().enumerate() {
                let n = self.required[c].len();
                let base = self.block_offsets[c];
                for i in 0..n {
                    for j in 0..n {
                        let at = block_index(n, b.re.len(), i, j);
                        y_re[base + i * n + j] = b.re[at];
                        y_im[base + i * n + j] = b.im[at];
                    }
                }
            }
            self.with_blocks(&y_re, &y_im, |full| self.solve_gathered(omegas, full, ws, out, rcond));
            (ws.y_re, ws.y_im) = (y_re, y_im);
            return;
        }
        self.solve_gathered(omegas, blocks, ws, out, rcond);
    }

    /// Gathers component `c`'s required receptances on every line of `frf` into lane-minor
    /// batches for [`CouplingPlan::solve_batch`]; the last batch's spare lanes repeat its last
    /// line. When the receptances are symmetric bit for bit on every line (synthesised ones
    /// are), the blocks are flagged [`LaneBlock::symmetric`], and hold only their upper
    /// triangles if the plan sums Z term by term.
    pub fn gather_lanes(&self, c: usize, frf: &FrfArray) -> Result<LaneBlocks> {
        let req = self.required.get(c).ok_or_else(|| CoreError::InvalidCoupling {
            reason: format!("component {c} of {}", self.required.len()),
        })?;
        let rows = frf.outputs().require_all(req, "FRF outputs")?;
        let cols = frf.inputs().require_all(req, "FRF inputs")?;
        let (n, nl) = (req.len(), frf.grid().len());
        let block = n * n;
        let batches = nl.div_ceil(LANES);
        let mut re = vec![ZERO; batches * block];
        let mut im = vec![ZERO; batches * block];
        for b in 0..batches {
            for lane in 0..LANES {
                // There are batches only if nl > 0.
                let y = frf.at((b * LANES + lane).min(nl - 1));
                for (i, &r) in rows.iter().enumerate() {
                    for (j, &k) in cols.iter().enumerate() {
                        let v = y[(r, k)];
                        re[b * block + i * n + j][lane] = v.re;
                        im[b * block + i * n + j][lane] = v.im;
                    }
                }
            }
        }
        let bits_equal = |a: usize, b: usize| {
            (0..LANES).all(|l| re[a][l].to_bits() == re[b][l].to_bits() && im[a][l].to_bits() == im[b][l].to_bits())
        };
        let symmetric = (0..batches)
            .all(|b| (0..n).all(|i| (0..i).all(|j| bits_equal(b * block + i * n + j, b * block + j * n + i))));
        let packed = symmetric && self.direct.is_some();
        if packed {
            // Each row of each batch from its diagonal on.
            let upper_rows = |v: &[Lanes]| -> Vec<Lanes> {
                (0..batches * n)
                    .flat_map(|r| &v[r * n + r % n..(r + 1) * n])
                    .copied()
                    .collect()
            };
            (re, im) = (upper_rows(&re), upper_rows(&im));
        }
        Ok(LaneBlocks {
            re,
            im,
            block: if packed { n * (n + 1) / 2 } else { block },
            nlines: nl,
            symmetric,
        })
    }

    /// The batch kernel on receptances gathered lane-minor (component c's required block
    /// row-major in `blocks[c]`). Every step is a vector operation across the batch's lines, as
    /// in [`BatchLu`]: scalar complex arithmetic per line was most of a short coupling's time.
    fn solve_gathered(
        &self,
        omegas: &[f64],
        blocks: &[LaneBlock<'_>],
        ws: &mut CouplingWorkspace,
        out: &mut [c64],
        rcond: &mut [f64],
    ) {
        crate::simd::dispatch_fused(
            (ws, out, rcond),
            #[inline(always)]
            |(ws, out, rcond)| self.solve_gathered_inline::<true>(omegas, blocks, ws, out, rcond),
            #[inline(always)]
            |(ws, out, rcond)| self.solve_gathered_inline::<false>(omegas, blocks, ws, out, rcond),
        )
    }

    /// [`CouplingPlan::solve_gathered`]'s body, compiled inside its vector dispatch.
    #[inline(always)]
    fn solve_gathered_inline<const FUSED: bool>(
        &self,
        omegas: &[f64],
        blocks: &[LaneBlock<'_>],
        ws: &mut CouplingWorkspace,
        out: &mut [c64],
        rcond: &mut [f64],
    ) {
        let nl = omegas.len();
        let nr = self.rows.len();
        let no = self.outputs.len();
        assert_eq!(out.len(), nl * no * no, "outputs² values per line");
        assert_eq!(rcond.len(), nl, "one condition estimate per line");
        let symmetric = blocks.iter().all(|b| b.symmetric);
        // Lanes past the batch hold stale values; they are overwritten with an identity
        // system below and their results are never read.
        match &self.direct {
            Some(d) => self.form_direct(d, symmetric, omegas, blocks, ws),
            None => self.form_through_by(omegas, blocks, ws),
        }
        for lane in nl..LANES {
            ws.lu.set_identity(lane);
            for (re, im) in ws.rhs_re.iter_mut().zip(ws.rhs_im.iter_mut()) {
                re[lane] = 0.0;
                im[lane] = 0.0;
            }
        }
        // A = −Z⁻¹ (B Y)_{:,O} on all lanes at once.
        // Direct sums with symmetric blocks formed Z by mirroring, so it is symmetric bit for bit.
        let rc = ws.lu.factor_inline::<FUSED>(symmetric && self.direct.is_some());
        // Without A, a lane factored as Z = L D Lᵀ gets its outputs from the forward sweep
        // alone; the others (and every lane with A) from A. Both are computed where a batch
        // has both kinds, and each lane takes its own: its bits do not depend on the others.
        let ldlt = if ws.outputs_only && nr > 0 {
            ws.lu.ldlt_lanes()
        } else {
            [false; LANES]
        };
        let through_a = ldlt.iter().any(|&l| !l);
        if through_a {
            self.form_output_rows(symmetric, blocks, ws);
        }
        if nr > 0 {
            ws.lu
                .forward_in_place_inline::<FUSED>(&mut ws.rhs_re, &mut ws.rhs_im, no);
        }
        if ldlt.iter().any(|&l| l) {
            self.outputs_from_ldlt(ldlt, blocks, ws);
        }
        if through_a {
            if nr > 0 {
                ws.lu
                    .backward_in_place_inline::<FUSED>(&mut ws.rhs_re, &mut ws.rhs_im, no);
            }
            self.outputs_from_a(ldlt, blocks, ws);
        }
        // Only the last line's A is kept apart, for `CouplingWorkspace::a`: the others stay in
        // the lanes of `rhs`, where `couple` reads them when asked to keep them.
        if nl > 0 && !ws.outputs_only {
            for (i, v) in ws.a.iter_mut().enumerate() {
                *v = c64::new(ws.rhs_re[i][nl - 1], ws.rhs_im[i][nl - 1]);
            }
        }
        for lane in 0..nl {
            let out = &mut out[lane * no * no..(lane + 1) * no * no];
            for (i, v) in out.iter_mut().enumerate() {
                *v = c64::new(ws.out_re[i][lane], ws.out_im[i][lane]);
            }
            rcond[lane] = rc[lane];
        }
    }

    /// (Y Bᵀ)_{O,:} into the workspace, the left factor of the outputs' correction
    /// [`CouplingPlan::outputs_from_a`] applies; read before the right-hand sides are solved.
    #[inline(always)]
    fn form_output_rows(&self, symmetric: bool, blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        // Only entries of a row on the output's own component contribute. With symmetric
        // blocks it is the transpose of −(B Y)_{:,O}, already formed.
        if symmetric {
            for k in 0..no {
                for s in 0..nr {
                    ws.ybt_re[k * nr + s] = neg(ws.rhs_re[s * no + k]);
                    ws.ybt_im[k * nr + s] = neg(ws.rhs_im[s * no + k]);
                }
            }
        } else {
            for (k, &(oc, ol)) in self.outputs_local.iter().enumerate() {
                let n = self.required[oc].len();
                let blk = &blocks[oc];
                for (s, row) in self.rows.iter().enumerate() {
                    let (mut tr, mut ti) = (ZERO, ZERO);
                    for e in row.iter().filter(|e| e.component == oc) {
                        // Packed when this block is symmetric but another is not.
                        let at = block_index(n, blk.re.len(), ol, e.local);
                        tr = axpy(tr, blk.re[at], e.coef);
                        ti = axpy(ti, blk.im[at], e.coef);
                    }
                    ws.ybt_re[k * nr + s] = tr;
                    ws.ybt_im[k * nr + s] = ti;
                }
            }
        }
    }

    /// Y_OO's entry between outputs `i` and `j` (component, local index): zero across
    /// components.
    #[inline(always)]
    fn uncoupled_output(&self, blocks: &[LaneBlock<'_>], i: (usize, usize), j: (usize, usize)) -> (Lanes, Lanes) {
        let ((ci, li), (cj, lj)) = (i, j);
        if ci != cj {
            return (ZERO, ZERO);
        }
        let at = block_index(self.required[ci].len(), blocks[ci].re.len(), li, lj);
        (blocks[ci].re[at], blocks[ci].im[at])
    }

    /// Y_c,OO = Y_OO + (Y Bᵀ)_{O,:} A for the lanes not in `ldlt`, with A in the right-hand
    /// sides' place.
    #[inline(always)]
    fn outputs_from_a(&self, ldlt: [bool; LANES], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        for (i, &(ci, li)) in self.outputs_local.iter().enumerate() {
            for (j, &(cj, lj)) in self.outputs_local.iter().enumerate() {
                let (mut accr, mut acci) = self.uncoupled_output(blocks, (ci, li), (cj, lj));
                for s in 0..nr {
                    (accr, acci) = cmac(
                        (accr, acci),
                        (ws.ybt_re[i * nr + s], ws.ybt_im[i * nr + s]),
                        (ws.rhs_re[s * no + j], ws.rhs_im[s * no + j]),
                    );
                }
                let at = i * no + j;
                for l in (0..LANES).filter(|&l| !ldlt[l]) {
                    ws.out_re[at][l] = accr[l];
                    ws.out_im[at][l] = acci[l];
                }
            }
        }
    }

    /// Y_c,OO = Y_OO − Rᵀ Z⁻¹ R = Y_OO − Wᵀ D⁻¹ W for the lanes in `ldlt` (Z = L D Lᵀ), with
    /// W = L⁻¹ R in the right-hand sides' place (R = −(B Y)_{:,O}, so (Y Bᵀ)_{O,:} = −Rᵀ).
    /// Only called with symmetric blocks; each entry (i, j), i ≤ j, is summed once and
    /// mirrored, so these outputs are symmetric bit for bit.
    #[inline(always)]
    fn outputs_from_ldlt(&self, ldlt: [bool; LANES], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        for (i, &(ci, li)) in self.outputs_local.iter().enumerate() {
            for (j, &(cj, lj)) in self.outputs_local.iter().enumerate().skip(i) {
                let (mut accr, mut acci) = self.uncoupled_output(blocks, (ci, li), (cj, lj));
                for s in 0..nr {
                    let w_j = (ws.rhs_re[s * no + j], ws.rhs_im[s * no + j]);
                    let w_i = (neg(ws.rhs_re[s * no + i]), neg(ws.rhs_im[s * no + i]));
                    (accr, acci) = cmac((accr, acci), w_i, cmul(ws.lu.inverse_pivot(s), w_j));
                }
                for at in [i * no + j, j * no + i] {
                    for l in (0..LANES).filter(|&l| ldlt[l]) {
                        ws.out_re[at][l] = accr[l];
                        ws.out_im[at][l] = acci[l];
                    }
                }
            }
        }
    }

    /// Z and the right-hand sides as direct sums over receptance entries.
    #[inline(always)]
    fn form_direct(
        &self,
        d: &DirectTerms,
        symmetric: bool,
        omegas: &[f64],
        blocks: &[LaneBlock<'_>],
        ws: &mut CouplingWorkspace,
    ) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        let mut layouts = std::mem::take(&mut ws.layouts);
        for (c, (layout, b)) in layouts.iter_mut().zip(blocks).enumerate() {
            *layout = if b.re.len() != self.required[c].len().pow(2) {
                Layout::Packed
            } else if symmetric {
                Layout::Upper
            } else {
                Layout::Full
            };
        }
        for r in 0..nr {
            for s in if symmetric { r..nr } else { 0..nr } {
                let (mut zr, mut zi) =
                    sum_terms(blocks, &layouts, &d.z[d.z_start[r * nr + s]..d.z_start[r * nr + s + 1]]);
                if r == s {
                    add_compliance_lanes(self.laws[r], omegas, &mut zr, &mut zi);
                }
                // `factor_symmetric` reads the upper triangle only.
                ws.lu.set_lanes(r, s, zr, zi);
            }
            for k in 0..no {
                let (br, bi) = sum_terms(
                    blocks,
                    &layouts,
                    &d.rhs[d.rhs_start[r * no + k]..d.rhs_start[r * no + k + 1]],
                );
                ws.rhs_re[r * no + k] = neg(br);
                ws.rhs_im[r * no + k] = neg(bi);
            }
        }
        ws.layouts = layouts;
    }

    /// Z and the right-hand sides through B Y over all required DOFs (only same-component
    /// entries are non-zero): cheaper than direct sums when gap rows have many entries (mapped
    /// points, rotated frames).
    #[inline(always)]
    fn form_through_by(&self, omegas: &[f64], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        let ng = *self.offsets.last().unwrap_or(&0);
        for (r, row) in self.rows.iter().enumerate() {
            let (by_re, by_im) = (&mut ws.by_re[r * ng..(r + 1) * ng], &mut ws.by_im[r * ng..(r + 1) * ng]);
            by_re.fill(ZERO);
            by_im.fill(ZERO);
            for e in row {
                let n = self.required[e.component].len();
                let blk = &blocks[e.component];
                let (src_re, src_im) = (
                    &blk.re[e.local * n..(e.local + 1) * n],
                    &blk.im[e.local * n..(e.local + 1) * n],
                );
                let off = self.offsets[e.component];
                // Flat loops over lane-minor rows: written per entry, LLVM vectorised across
                // entries with per-lane shuffles (a third of the kernel's time).
                flat_axpy(&mut by_re[off..off + n], src_re, e.coef);
                flat_axpy(&mut by_im[off..off + n], src_im, e.coef);
            }
        }
        // Z = B Y Bᵀ + K⁻¹, and the right-hand side −(B Y)_{:,O}.
        for r in 0..nr {
            let (by_re, by_im) = (&ws.by_re[r * ng..(r + 1) * ng], &ws.by_im[r * ng..(r + 1) * ng]);
            for (s, row) in self.rows.iter().enumerate() {
                let (mut zr, mut zi) = (ZERO, ZERO);
                for e in row {
                    zr = axpy(zr, by_re[e.global], e.coef);
                    zi = axpy(zi, by_im[e.global], e.coef);
                }
                if r == s {
                    add_compliance_lanes(self.laws[r], omegas, &mut zr, &mut zi);
                }
                ws.lu.set_lanes(r, s, zr, zi);
            }
            for (k, &o) in self.outputs.iter().enumerate() {
                ws.rhs_re[r * no + k] = neg(by_re[o]);
                ws.rhs_im[r * no + k] = neg(by_im[o]);
            }
        }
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

/// The direct term lists of a plan, or `None` when forming B Y costs fewer operations
/// (counted as lane operations per batch: the B Y rows, their clearing and the sums over them).
fn direct_terms(rows: &[Vec<Entry>], required: &[Vec<Dof>], outputs: &[(usize, usize)]) -> Option<DirectTerms> {
    let nr = rows.len();
    // Count before building: Z has Σ_c (entries on c over all rows)² terms, the right-hand
    // sides Σ_outputs (entries on the output's component), so a plan that will use B Y never
    // allocates the lists.
    let mut on = vec![0usize; required.len()];
    for e in rows.iter().flatten() {
        on[e.component] += 1;
    }
    let direct: usize = on.iter().map(|k| k * k).sum::<usize>() + outputs.iter().map(|&(c, _)| on[c]).sum::<usize>();
    let ng: usize = required.iter().map(Vec::len).sum();
    let through_by: usize = rows
        .iter()
        .map(|r| ng + r.iter().map(|e| required[e.component].len()).sum::<usize>() + nr * r.len())
        .sum();
    if direct > through_by {
        return None;
    }
    let mut d = DirectTerms {
        z: Vec::new(),
        z_start: vec![0],
        rhs: Vec::new(),
        rhs_start: vec![0],
    };
    for r in rows {
        for s in rows {
            for e in r {
                let n = required[e.component].len();
                for f in s.iter().filter(|f| f.component == e.component) {
                    d.z.push(Term {
                        component: e.component,
                        at: e.local * n + f.local,
                        upper: e.local.min(f.local) * n + e.local.max(f.local),
                        packed: packed_index(n, e.local.min(f.local), e.local.max(f.local)),
                        coef: e.coef * f.coef,
                    });
                }
            }
            d.z_start.push(d.z.len());
        }
        for &(oc, ol) in outputs {
            let n = required[oc].len();
            for e in r.iter().filter(|e| e.component == oc) {
                d.rhs.push(Term {
                    component: oc,
                    at: e.local * n + ol,
                    upper: e.local.min(ol) * n + e.local.max(ol),
                    packed: packed_index(n, e.local.min(ol), e.local.max(ol)),
                    coef: e.coef,
                });
            }
            d.rhs_start.push(d.rhs.len());
        }
    }
    debug_assert_eq!(d.z.len() + d.rhs.len(), direct);
    Some(d)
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

/// Work buffers of a [`CouplingPlan`] for one batch of up to [`LANES`] lines, lane-minor
/// (one `[f64; LANES]` per entry) so the kernel vectorises across lines.
#[derive(Debug)]
pub struct CouplingWorkspace {
    /// How the direct sums read each component's block in the current batch.
    layouts: Vec<Layout>,
    /// The components' required receptance blocks, row-major one after the other.
    y_re: Vec<Lanes>,
    y_im: Vec<Lanes>,
    /// B Y, row-major `constraints × required DOFs`.
    by_re: Vec<Lanes>,
    by_im: Vec<Lanes>,
    /// (Y Bᵀ)_{O,:}, row-major `outputs × constraints`.
    ybt_re: Vec<Lanes>,
    ybt_im: Vec<Lanes>,
    /// Coupled receptance at the outputs, row-major `outputs × outputs`.
    out_re: Vec<Lanes>,
    out_im: Vec<Lanes>,
    /// A of the last solved line, row-major `constraints × outputs`.
    a: Vec<c64>,
    /// Whether A is left out ([`CouplingWorkspace::outputs_only`]).
    outputs_only: bool,
    /// Right-hand sides −(B Y)_{:,O}, then A, split by lane: `constraints × outputs`.
    rhs_re: Vec<[f64; LANES]>,
    rhs_im: Vec<[f64; LANES]>,
    /// One line's outputs for [`CouplingPlan::solve_line`].
    line_out: Vec<c64>,
    noutputs: usize,
    lu: BatchLu,
}

impl CouplingWorkspace {
    /// This workspace for callers that read only the coupled receptances, not A: batches
    /// whose blocks are all flagged symmetric ([`LaneBlock::symmetric`]) and whose interface
    /// matrix keeps its rows in factoring (most lines: see
    /// [`crate::batch_lu::PIVOT_THRESHOLD`]) then get Y_OO − Rᵀ Z⁻¹ R from Z = L D Lᵀ and the
    /// forward sweep L⁻¹ R alone, without the backward substitution that A needs. The results
    /// agree with the A path's to rounding (1e-13 in the tests), are symmetric bit for bit on
    /// those lanes, and still do not depend on a lane's batch-mates.
    pub fn outputs_only(mut self) -> Self {
        self.outputs_only = true;
        self
    }

    /// This workspace with the interface's condition estimated as `estimate` says
    /// ([`ConditionEstimate::HagerHigham`] unless set). [`ConditionEstimate::FirstProbe`]
    /// takes one solve per batch instead of 2.8 on the 6-DOF benchmark, whose pipeline it
    /// made 7–25 % faster (docs/performance.md).
    pub fn with_condition_estimate(mut self, estimate: ConditionEstimate) -> Self {
        self.lu.set_condition_estimate(estimate);
        self
    }

    /// The A matrix of the last solved line, `constraints × outputs`.
    ///
    /// # Panics
    /// If the workspace leaves A out ([`CouplingWorkspace::outputs_only`]): a programming error.
    pub fn a(&self) -> MatRef<'_, c64> {
        assert!(
            !self.outputs_only,
            "this coupling workspace leaves A out (outputs_only)"
        );
        let size = self.lu.size() * self.noutputs;
        MatRef::from_row_major_slice(&self.a[..size], self.lu.size(), self.noutputs)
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

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    /// Deterministic values in [-1, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Both ways of forming Z and the right-hand sides, on one plan: the direct term sums and
    /// B Y, for non-symmetric blocks (so no symmetry is silently assumed).
    fn both_paths_agree(plan: &CouplingPlan) {
        let mut through_by = plan.clone();
        through_by.direct = None;
        let mut direct = plan.clone();
        direct.direct = direct_terms(&plan.rows, &plan.required, &plan.outputs_local);
        assert!(direct.direct.is_some());
        let mut seed = 3;
        let omegas: Vec<f64> = (0..5).map(|l| 100.0 + 40.0 * l as f64).collect();
        let blocks: Vec<Mat<c64>> = (0..omegas.len() * plan.required.len())
            .map(|k| {
                let n = plan.required[k % plan.required.len()].len();
                Mat::from_fn(n, n, |i, j| {
                    let d = if i == j { 2e-6 } else { 0.0 };
                    c64::new(d + 1e-7 * lcg(&mut seed), 1e-7 * lcg(&mut seed))
                })
            })
            .collect();
        let views: Vec<MatRef<'_, c64>> = blocks.iter().map(|b| b.as_ref()).collect();
        let no = plan.outputs.len();
        let mut results = Vec::new();
        for p in [&direct, &through_by] {
            let mut ws = p.workspace();
            let mut out = vec![c64::new(0.0, 0.0); omegas.len() * no * no];
            let mut rc = vec![0.0; omegas.len()];
            p.solve_lines(&omegas, &views, &mut ws, &mut out, &mut rc);
            results.push((out, rc));
        }
        let scale = results[1].0.iter().fold(0.0f64, |a, v| a.max(v.norm()));
        for (x, y) in results[0].0.iter().zip(&results[1].0) {
            assert!((x - y).norm() <= 1e-13 * scale, "{x} vs {y}");
        }
        for (x, y) in results[0].1.iter().zip(&results[1].1) {
            assert!((x - y).abs() <= 1e-10 * y, "rcond {x} vs {y}");
        }
    }

    fn pair(name: &str, a: u64, b: u64, joint: Joint) -> ContactPair {
        ContactPair {
            name: name.into(),
            a: PointRef { component: 0, point: a },
            b: PointRef { component: 1, point: b },
            joint,
        }
    }

    #[test]
    fn direct_sums_equal_forming_b_y() {
        let k = JointDirection::flexible(1e7, 30.0);
        let dofs0 = DofSet::of_points(&[1, 10, 11], &Direction::ALL, "a").unwrap();
        let dofs1 = DofSet::of_points(&[20, 21], &Direction::ALL, "b").unwrap();
        let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
            .into_iter()
            .map(|dof| OutputRef { component: 0, dof })
            .collect();
        let (c, s) = (0.6, 0.8);
        let pairs = vec![
            pair(
                "straight",
                10,
                20,
                Joint::axis_aligned("j", vec![k, k, JointDirection::Free, k, k, k]).unwrap(),
            ),
            pair(
                "rotated",
                11,
                21,
                Joint::new("r", [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]], vec![k; 6]).unwrap(),
            ),
        ];
        let plan = CouplingPlan::new(&[&dofs0, &dofs1], &pairs, &outputs).unwrap();
        assert!(
            plan.direct.is_some(),
            "axis-aligned and 2-entry rows take the direct sums"
        );
        both_paths_agree(&plan);
        // A point seen through a full 6 × 6 map: every gap row touches six DOFs of it.
        let map = crate::rigid_transfer([0.0; 3], [0.1, -0.2, 0.3]);
        let mapped = CouplingPlan::with_point_maps(
            &[&dofs0, &dofs1],
            &pairs,
            &outputs,
            &[PointMap {
                point: PointRef {
                    component: 1,
                    point: 20,
                },
                map,
            }],
        )
        .unwrap();
        both_paths_agree(&mapped);
    }

    /// Five components (past the on-stack block list): `couple`, which gathers per batch,
    /// equals `solve_batch` on blocks gathered once.
    #[test]
    fn many_components_couple_like_pre_gathered_batches() {
        let grid = crate::FrequencyGrid::linear(10.0, 500.0, 13).unwrap();
        let k = JointDirection::flexible(2e6, 15.0);
        let joint = Joint::axis_aligned("j", vec![k, k, k]).unwrap();
        let mut seed = 9;
        let frfs: Vec<FrfArray> = (0..5u64)
            .map(|c| {
                let dofs = DofSet::of_points(&[10 * c + 1, 10 * c + 2], &Direction::TRANSLATIONS, "c").unwrap();
                let mut y = FrfArray::zeros(grid.clone(), dofs.clone(), dofs);
                let base = Mat::from_fn(6, 6, |_, _| 1e-7 * lcg(&mut seed));
                for f in 0..grid.len() {
                    for i in 0..6 {
                        for j in 0..6 {
                            let d = if i == j { 1e-6 } else { 0.0 };
                            y.at_mut(f)[(i, j)] = c64::new(d + base[(i, j)] + base[(j, i)], 1e-8 * (f as f64 + 1.0));
                        }
                    }
                }
                y
            })
            .collect();
        let pairs: Vec<ContactPair> = (0..4u64)
            .map(|c| ContactPair {
                name: format!("p{c}"),
                a: PointRef {
                    component: c as usize,
                    point: 10 * c + 2,
                },
                b: PointRef {
                    component: c as usize + 1,
                    point: 10 * (c + 1) + 1,
                },
                joint: joint.clone(),
            })
            .collect();
        let outputs = vec![
            OutputRef {
                component: 0,
                dof: Dof::new(1, Direction::Ux),
            },
            OutputRef {
                component: 4,
                dof: Dof::new(42, Direction::Uz),
            },
            // A coupled DOF as well: its block index is not on the first row.
            OutputRef {
                component: 4,
                dof: Dof::new(41, Direction::Uy),
            },
        ];
        let sets: Vec<&DofSet> = frfs.iter().map(|f| f.outputs()).collect();
        let plan = CouplingPlan::new(&sets, &pairs, &outputs).unwrap();
        let refs: Vec<&FrfArray> = frfs.iter().collect();
        let coupled = plan.couple(&refs, &CouplingOptions::default()).unwrap();
        let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
        let run = |plan: &CouplingPlan, lanes: &[LaneBlocks]| {
            let mut ws = plan.workspace();
            let mut out = vec![c64::new(0.0, 0.0); grid.len() * 9];
            let mut rc = vec![0.0; grid.len()];
            for f0 in (0..grid.len()).step_by(LANES) {
                let nl = LANES.min(grid.len() - f0);
                let blocks: Vec<LaneBlock<'_>> = lanes.iter().map(|l| l.batch(f0 / LANES)).collect();
                plan.solve_batch(
                    &omegas[f0..f0 + nl],
                    &blocks,
                    &mut ws,
                    &mut out[f0 * 9..(f0 + nl) * 9],
                    &mut rc[f0..f0 + nl],
                );
            }
            (out, rc)
        };
        let close = |(out, rc): (Vec<c64>, Vec<f64>), coupled: &CoupledFrf| {
            // Half of Z is formed and mirrored, so the other half's terms are summed in another
            // order: equal to rounding (Z's entries are sums of two to four terms).
            let scale = coupled.receptance.data().iter().map(|v| v.norm()).fold(0.0, f64::max);
            for (a, b) in out.iter().zip(coupled.receptance.data()) {
                assert!((a - b).norm() <= 1e-13 * scale, "{a} vs {b}");
            }
            for (a, b) in rc.iter().zip(&coupled.rcond) {
                assert!((a - b).abs() <= 1e-10 * b, "rcond {a} vs {b}");
            }
        };
        // Symmetric FRFs: packed blocks, half of Z.
        let lanes: Vec<LaneBlocks> = (0..5).map(|c| plan.gather_lanes(c, &frfs[c]).unwrap()).collect();
        assert!(
            lanes.iter().all(LaneBlocks::is_symmetric),
            "symmetric FRFs give symmetric blocks"
        );
        assert_eq!(lanes[1].batch(0).re.len(), 21, "6 DOFs packed");
        close(run(&plan, &lanes), &coupled);
        // The same packed blocks on a plan that forms B Y: unpacked per batch.
        let mut through_by = plan.clone();
        through_by.direct = None;
        close(run(&through_by, &lanes), &coupled);
        // One entry off its mirror on one line: that component's blocks are full and not
        // symmetric, so Z is formed whole, with the per-line path's operations exactly.
        let mut skewed = frfs.clone();
        skewed[2].at_mut(5)[(0, 3)] += c64::new(1e-15, 0.0);
        let lanes: Vec<LaneBlocks> = (0..5).map(|c| plan.gather_lanes(c, &skewed[c]).unwrap()).collect();
        assert!(!lanes[2].is_symmetric() && lanes[1].is_symmetric());
        let refs: Vec<&FrfArray> = skewed.iter().collect();
        let coupled = plan.couple(&refs, &CouplingOptions::default()).unwrap();
        let (out, rc) = run(&plan, &lanes);
        assert_eq!(coupled.receptance.data(), &out[..]);
        assert_eq!(coupled.rcond, rc);
    }

    #[test]
    fn packed_index_counts_the_upper_triangle_row_by_row() {
        for n in 0..7 {
            let mut next = 0;
            for i in 0..n {
                for j in i..n {
                    assert_eq!(packed_index(n, i, j), next, "({i}, {j}) of {n}");
                    next += 1;
                }
            }
            assert_eq!(next, n * (n + 1) / 2);
        }
    }

    #[test]
    fn lane_compliance_is_the_scalar_compliance() {
        let omegas = [0.0, 3.0, 125.6, 1.2e4, 9.9e4];
        for law in [
            JointDirection::with_damping_ratio(187e6, 0.1, 1.0),
            JointDirection::Flexible {
                stiffness: 2.5e3,
                damping: 0.0,
            },
            JointDirection::Rigid,
        ] {
            let (mut zr, mut zi) = ([1.5; LANES], [-0.25; LANES]);
            add_compliance_lanes(law, &omegas, &mut zr, &mut zi);
            for (l, &omega) in omegas.iter().enumerate() {
                let k = law.compliance(omega).unwrap();
                assert_eq!((zr[l], zi[l]), (1.5 + k.re, -0.25 + k.im), "{law:?} at {omega}");
            }
        }
    }

    /// Lane-minor symmetric blocks of one pair's components, line by line: random,
    /// diagonally dominant, with Z's first diagonal entry cancelled to 1e-12 of its scale in
    /// the lanes of `cancel` (which then exchange rows in factoring).
    fn near_singular_lanes(
        plan: &CouplingPlan,
        law: JointDirection,
        omegas: &[f64],
        cancel: &[usize],
    ) -> Vec<(Vec<Lanes>, Vec<Lanes>)> {
        let mut seed = 17;
        let mut blocks: Vec<(Vec<Lanes>, Vec<Lanes>)> = plan
            .required
            .iter()
            .map(|req| {
                let n = req.len();
                let (mut re, mut im) = (vec![ZERO; n * n], vec![ZERO; n * n]);
                for i in 0..n {
                    for j in i..n {
                        for l in 0..LANES {
                            let d = if i == j { 2e-6 } else { 0.0 };
                            let (r, m) = (d + 3e-7 * lcg(&mut seed), 1e-7 * lcg(&mut seed));
                            (re[i * n + j][l], im[i * n + j][l]) = (r, m);
                            (re[j * n + i][l], im[j * n + i][l]) = (r, m);
                        }
                    }
                }
                (re, im)
            })
            .collect();
        // Z_00 = Y0(a, a) + Y1(b, b) + compliance for the first gap row's ends a and b.
        let (a, b) = (&plan.rows[0][0], &plan.rows[0][1]);
        let (na, nb) = (plan.required[a.component].len(), plan.required[b.component].len());
        for &l in cancel {
            let k = law.compliance(omegas[l]).unwrap();
            let ya = &blocks[a.component];
            let (yr, yi) = (ya.0[a.local * na + a.local][l], ya.1[a.local * na + a.local][l]);
            let yb = &mut blocks[b.component];
            yb.0[b.local * nb + b.local][l] = -(yr + k.re) + 2e-18;
            yb.1[b.local * nb + b.local][l] = -(yi + k.im) + 1e-18;
        }
        blocks
    }

    #[test]
    fn outputs_without_a_agree_with_a_and_select_per_lane() {
        let law = JointDirection::flexible(1e7, 30.0);
        let dofs0 = DofSet::of_points(&[1, 10], &Direction::ALL, "a").unwrap();
        let dofs1 = DofSet::of_points(&[20], &Direction::ALL, "b").unwrap();
        let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
            .into_iter()
            .map(|dof| OutputRef { component: 0, dof })
            .collect();
        let pairs = vec![pair("p", 10, 20, Joint::axis_aligned("j", vec![law; 6]).unwrap())];
        let plan = CouplingPlan::new(&[&dofs0, &dofs1], &pairs, &outputs).unwrap();
        assert!(
            plan.direct.is_some(),
            "the symmetric factorisation needs the direct sums"
        );
        let omegas: Vec<f64> = (0..LANES).map(|l| 200.0 + 35.0 * l as f64).collect();
        let cancel = [2, 5];
        let blocks = near_singular_lanes(&plan, law, &omegas, &cancel);
        let no = outputs.len();
        let solve = |ws: &mut CouplingWorkspace, omegas: &[f64], lanes: &[(Vec<Lanes>, Vec<Lanes>)]| {
            let views: Vec<LaneBlock<'_>> = lanes
                .iter()
                .map(|(re, im)| LaneBlock {
                    re,
                    im,
                    symmetric: true,
                })
                .collect();
            let (mut out, mut rc) = (vec![c64::new(0.0, 0.0); LANES * no * no], [0.0; LANES]);
            plan.solve_batch(omegas, &views, ws, &mut out, &mut rc);
            out
        };
        let with_a = solve(&mut plan.workspace(), &omegas, &blocks);
        let mut ws = plan.workspace().outputs_only();
        let without_a = solve(&mut ws, &omegas, &blocks);
        let ldlt = ws.lu.ldlt_lanes();
        for l in 0..LANES {
            assert_eq!(
                ldlt[l],
                !cancel.contains(&l),
                "lane {l}: rows exchanged only where Z_00 cancels"
            );
        }
        for l in 0..LANES {
            let (x, y) = (
                &without_a[l * no * no..(l + 1) * no * no],
                &with_a[l * no * no..(l + 1) * no * no],
            );
            let scale = y.iter().fold(0.0f64, |m, v| m.max(v.norm()));
            for (p, q) in x.iter().zip(y) {
                // Both are backward stable solves of one well-conditioned system.
                assert!((p - q).norm() <= 1e-13 * scale, "lane {l}: {p} without A, {q} with A");
            }
            if ldlt[l] {
                for i in 0..no {
                    for j in 0..i {
                        assert_eq!(
                            x[i * no + j],
                            x[j * no + i],
                            "lane {l} ({i}, {j}) reciprocal bit for bit"
                        );
                    }
                }
            }
        }
        // Each lane alone in a batch (every lane holding its line) gets the mixed batch's bits.
        for l in 0..LANES {
            let alone: Vec<(Vec<Lanes>, Vec<Lanes>)> = blocks
                .iter()
                .map(|(re, im)| {
                    (
                        re.iter().map(|v| [v[l]; LANES]).collect(),
                        im.iter().map(|v| [v[l]; LANES]).collect(),
                    )
                })
                .collect();
            let out = solve(&mut ws, &[omegas[l]; LANES], &alone);
            assert_eq!(
                &out[..no * no],
                &without_a[l * no * no..(l + 1) * no * no],
                "lane {l} alone"
            );
        }
    }
}
