//! Batched receptance synthesis: Y(ω) = Φ_S diag(h(ω)) Φ_Sᵀ at the (i, j) pairs of the upper
//! triangle, written lane-minor for the coupling kernel: per batch of [`LANES`] lines and pair
//! p, Σ_r φ_ir φ_jr · h_r(ω) with the real product broadcast across the lines.
//!
//! Splitting the complex modal factors into real and imaginary parts halves the flops of a
//! complex product (the shapes are real). The kernel sums four pairs at once over the terms,
//! its results straight in the coupling kernel's layout, so no second pass regroups them by
//! batch.
//!
//! [`ModalFactors::compressed`] also factors the modal factors into low-rank products
//! H ≈ W_s G_s, one per segment s of consecutive lines. Modes far from a segment contribute
//! smooth, nearly static terms whose factors span only a few functions of ω there, so a
//! 150-mode model on a 2 kHz band needs 30 basis functions on the whole band at 1e-12, and
//! 14–20 on each of eight 256-line segments (the benchmark's column): the per-position sums
//! shrink by that ratio, for one small product Σ_r φ_ir φ_jr W_s per segment and position,
//! while the W_s and G_s are computed once per sweep.

use faer::{Mat, MatRef};

use crate::batch_lu::LANES;
use crate::c64;
use crate::complex_lanes::SplitLanesMut;
use crate::error::{CoreError, Result};
use crate::grid::FrequencyGrid;
use crate::modal::ModalModel;
use crate::simd::{dispatch_fused, lanewise, mul_add, Lanes};

/// Frequency lines per chunk of [`ModalFactors::synthesize_symmetric`], and the most one
/// [`ModalFactors::synthesize_lanes`] call takes: bounds the workspace at
/// `pairs × 2·CHUNK_LINES` doubles.
pub const CHUNK_LINES: usize = 512;

/// Modal factors h_r(ω) / m_r of one modal model on one grid, batch by batch of [`LANES`]
/// lines (a partial last batch repeats the last line). Depends only on natural frequencies,
/// damping and modal masses, so it is reused whenever only mode shapes change (re-projected
/// track patches at a new position).
#[derive(Debug, Clone)]
pub struct ModalFactors {
    /// Per segment, its factors (exact) or the basis G_s of its low-rank form H ≈ W_s G_s,
    /// batch-major: term k of the segment's batch b is `lanes[offset + 2(b·rank + k)]` (real
    /// parts) and `lanes[offset + 2(b·rank + k) + 1]` (imaginary parts).
    lanes: Vec<Lanes>,
    /// The runs of batches sharing terms, in order, covering every batch.
    segments: Vec<Segment>,
    nmodes: usize,
    nlines: usize,
    /// What the factors were computed from: per mode (ω_r, ζ_r, m_r), and the grid.
    spectrum: Vec<[f64; 3]>,
    grid: FrequencyGrid,
}

/// Consecutive batches of [`ModalFactors`] that share their terms.
#[derive(Debug, Clone)]
struct Segment {
    /// Its first batch.
    first: usize,
    /// Its number of batches.
    batches: usize,
    /// Terms per entry: the modes, or the rank of its low-rank form.
    rank: usize,
    /// Start of its terms in [`ModalFactors::lanes`].
    offset: usize,
    /// W_s (`nmodes × rank`) of its low-rank form; `None` for exact factors.
    weights: Option<Mat<f64>>,
}

/// A segment as [`ModalFactors::compressed`] plans it: first batch, batches, and its low-rank
/// form (W, G) if it has one.
type PlannedSegment = (usize, usize, Option<(Mat<f64>, Mat<f64>)>);

/// Segment lengths [`ModalFactors::compressed`] tries, in batches (the whole grid is always
/// tried too): 1024 down to 128 lines.
const SEGMENT_BATCHES: [usize; 4] = [128, 64, 32, 16];

/// Reusable buffers for [`ModalFactors::synthesize_symmetric`]; allocate once per sweep.
#[derive(Debug, Clone, Default)]
pub struct SynthesisWorkspace {
    /// DOFs of the loaded shapes.
    n: usize,
    /// Residual flexibility per (i, j) pair (zeros without one).
    residual: Vec<f64>,
    /// φ_ir φ_jr per pair p = (i, j) and mode r, column-major (pairs × modes).
    products: Vec<f64>,
    /// `products · W_s` of a compressed segment, column-major (pairs × rank).
    reduced: Vec<f64>,
    /// One mode's shape at the loaded DOFs, contiguous.
    shape: Vec<f64>,
    /// Per segment, the synthesis terms (`products` or `reduced`) of each tile of pairs the
    /// kernel sums together, term-major within the tile: term k of pair p0 + t at
    /// `term_offsets[s] + p0 · rank + k · T + t`.
    terms: Vec<f64>,
    term_offsets: Vec<usize>,
    /// One chunk's packed lanes, for [`ModalFactors::synthesize_symmetric`].
    chunk_re: Vec<Lanes>,
    chunk_im: Vec<Lanes>,
    pairs: Vec<(usize, usize)>,
}

/// `reduced` = `products` · `w` (column-major, `np × m` times `m × rank`), each entry summed
/// over the modes in order: its bits depend on its own pair's products alone, not on which
/// other pairs are synthesised with it (a blocked matrix product would round an entry
/// differently depending on where its row falls in the blocking), so a receptance does not
/// change with the set of DOFs requested beside it.
fn reduce(products: &[f64], w: MatRef<'_, f64>, np: usize, reduced: &mut Vec<f64>) {
    reduced.clear();
    reduced.resize(np * w.ncols(), 0.0);
    for (k, column) in reduced.chunks_exact_mut(np.max(1)).enumerate() {
        for (r, mode) in products.chunks_exact(np.max(1)).enumerate() {
            let weight = w[(r, k)];
            for (v, &p) in column.iter_mut().zip(mode) {
                *v += p * weight;
            }
        }
    }
}

/// Per mode of `model`, (ω_r, ζ_r, m_r).
fn spectrum(model: &ModalModel) -> Vec<[f64; 3]> {
    (0..model.nmodes())
        .map(|r| [model.omega()[r], model.zeta()[r], model.modal_mass()[r]])
        .collect()
}

impl SynthesisWorkspace {
    /// Number of DOFs of the shapes last loaded ([`ModalFactors::load_shapes`]).
    pub fn loaded_dofs(&self) -> usize {
        self.n
    }
}

impl ModalFactors {
    /// Computes the factors; fails if the grid holds 0 Hz and the model has rigid-body modes.
    pub fn new(model: &ModalModel, grid: &FrequencyGrid) -> Result<Self> {
        Ok(Self::exact(&Self::factor_matrix(model, grid)?, model, grid))
    }

    /// Whether these factors are those of `model`'s modes (natural frequencies, damping and
    /// modal masses, bit for bit) on `grid`: then they synthesise its receptances at any mode
    /// shapes, e.g. its shapes projected onto virtual points.
    pub fn fits(&self, model: &ModalModel, grid: &FrequencyGrid) -> bool {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        &self.grid == grid
            && self.spectrum.len() == model.nmodes()
            && self.spectrum.iter().enumerate().all(|(r, s)| {
                same(s[0], model.omega()[r]) && same(s[1], model.zeta()[r]) && same(s[2], model.modal_mass()[r])
            })
    }

    /// The exact factors `h` (the [`ModalFactors::factor_matrix`] of `model` on `grid`), one
    /// segment.
    fn exact(h: &Mat<f64>, model: &ModalModel, grid: &FrequencyGrid) -> Self {
        Self {
            spectrum: spectrum(model),
            grid: grid.clone(),
            lanes: batch_major(h),
            segments: vec![Segment {
                first: 0,
                batches: h.ncols() / (2 * LANES),
                rank: h.nrows(),
                offset: 0,
                weights: None,
            }],
            nmodes: h.nrows(),
            nlines: grid.len(),
        }
    }

    /// The factors as a matrix, `nmodes × 2·LANES·batches`, lane-blocked: per batch of
    /// [`LANES`] lines their real parts, then their imaginary parts.
    fn factor_matrix(model: &ModalModel, grid: &FrequencyGrid) -> Result<Mat<f64>> {
        model.check_grid(grid)?;
        let (w, z, m) = (model.omega(), model.zeta(), model.modal_mass());
        let nl = grid.len();
        Ok(Mat::from_fn(w.len(), 2 * LANES * nl.div_ceil(LANES), |r, c| {
            let within = c % (2 * LANES);
            let line = (LANES * (c / (2 * LANES)) + within % LANES).min(nl - 1);
            let om = grid.omega(line);
            let den = c64::new(w[r] * w[r] - om * om, 2.0 * z[r] * om * w[r]) * m[r];
            let hr = den.inv();
            if within < LANES {
                hr.re
            } else {
                hr.im
            }
        }))
    }

    /// As [`ModalFactors::new`], stored segment by segment as low-rank products H ≈ W_s G_s
    /// wherever that has fewer terms than modes.
    ///
    /// Each mode's factor row is scaled to a largest entry of 1 over the whole grid; per
    /// segment, a pivoted Gram–Schmidt picks the basis until the attained error meets the
    /// tolerance (see `compress_segment`), so
    /// every factor h_r(ω) is reproduced to within `tolerance` times its own largest value on
    /// the grid, and each synthesised receptance to within
    /// `tolerance · Σ_r |φ_ir φ_jr| max_ω |h_r(ω)|` plus rounding. 1e-12 keeps results equal to
    /// the exact synthesis far below any modal data's accuracy.
    ///
    /// The segment length is the one of the whole grid and 1024, 512, 256 or 128 lines whose
    /// synthesis costs least: per pair of DOFs and position, Σ_s rank_s · (2 · modes + 4 ·
    /// lines_s) flops (the product with W_s, then the sums). Costs about 6 · rank · modes ·
    /// 2·lines flops per length tried, once per model and grid.
    ///
    /// Fails as [`ModalFactors::new`] does, or if `tolerance` is not in (0, 1).
    pub fn compressed(model: &ModalModel, grid: &FrequencyGrid, tolerance: f64) -> Result<Self> {
        if !(tolerance > 0.0 && tolerance < 1.0) {
            return Err(CoreError::InvalidModalData {
                model: model.name().to_string(),
                mode: 0,
                reason: format!("compression tolerance {tolerance} must lie in (0, 1)"),
            });
        }
        let h = Self::factor_matrix(model, grid)?;
        let exact = Self::exact(&h, model, grid);
        let (m, cols) = (h.nrows(), h.ncols());
        if m < 2 {
            return Ok(exact);
        }
        let peak = row_peaks(&h);
        if peak.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
            return Ok(exact); // nothing to scale by; the exact factors are always valid
        }
        // A non-empty grid has at least one batch, so every length below is at least 1.
        let batches = cols / (2 * LANES);
        // Segments of `length` batches and their flops per pair and position.
        let plan_for = |length: usize| -> (usize, Vec<PlannedSegment>) {
            let mut total = 0;
            let mut plan = Vec::new();
            for first in (0..batches).step_by(length) {
                let len = length.min(batches - first);
                let low = compress_segment(&h, &peak, first, len, tolerance);
                total += match &low {
                    Some((w, _)) => synthesis_flops(w.ncols(), Some(m), len * LANES),
                    None => synthesis_flops(m, None, len * LANES),
                };
                plan.push((first, len, low));
            }
            (total, plan)
        };
        // The whole grid first: a shorter length must cost strictly less to be kept.
        let mut best = plan_for(batches);
        for length in SEGMENT_BATCHES.into_iter().filter(|&l| l < batches) {
            let candidate = plan_for(length);
            if candidate.0 < best.0 {
                best = candidate;
            }
        }
        let plan = best.1;
        if plan.iter().all(|(_, _, low)| low.is_none()) {
            return Ok(exact);
        }
        let (mut lanes, mut segments) = (Vec::new(), Vec::new());
        for (first, len, low) in plan {
            let offset = lanes.len();
            let (rank, weights) = match low {
                Some((weights, basis)) => {
                    lanes.extend(batch_major(&basis));
                    (weights.ncols(), Some(weights))
                }
                None => {
                    lanes.extend_from_slice(&exact.lanes[2 * first * m..2 * (first + len) * m]);
                    (m, None)
                }
            };
            segments.push(Segment {
                first,
                batches: len,
                rank,
                offset,
                weights,
            });
        }
        Ok(Self {
            lanes,
            segments,
            nmodes: m,
            nlines: grid.len(),
            spectrum: exact.spectrum,
            grid: exact.grid,
        })
    }

    /// Number of modes.
    pub fn nmodes(&self) -> usize {
        self.nmodes
    }

    /// The most terms a synthesised entry costs on any line: the modes, or the largest rank
    /// of the low-rank forms of [`ModalFactors::compressed`] (see [`ModalFactors::ranks`]).
    pub fn rank(&self) -> usize {
        self.segments.iter().map(|s| s.rank).max().unwrap_or(self.nmodes)
    }

    /// Per segment, its lines and the terms each of its entries costs.
    pub fn ranks(&self) -> impl Iterator<Item = (std::ops::Range<usize>, usize)> + '_ {
        self.segments.iter().map(|s| {
            let start = s.first * LANES;
            (start..((s.first + s.batches) * LANES).min(self.nlines), s.rank)
        })
    }

    /// The factors the stored terms give back (W_s G_s, or the exact ones), laid out as
    /// [`ModalFactors::factor_matrix`] is (tests).
    #[cfg(test)]
    fn rebuilt(&self) -> Mat<f64> {
        let batches = self.segments.iter().map(|s| s.batches).sum::<usize>();
        let mut out = Mat::zeros(self.nmodes, 2 * LANES * batches);
        for s in &self.segments {
            let basis = Mat::from_fn(s.rank, 2 * LANES * s.batches, |k, c| {
                let (b, within) = (c / (2 * LANES), c % (2 * LANES));
                self.lanes[s.offset + 2 * (b * s.rank + k) + within / LANES][within % LANES]
            });
            let part = match &s.weights {
                Some(w) => w * &basis,
                None => basis,
            };
            for c in 0..part.ncols() {
                for r in 0..self.nmodes {
                    out[(r, 2 * LANES * s.first + c)] = part[(r, c)];
                }
            }
        }
        out
    }

    /// Number of frequency lines.
    pub fn nlines(&self) -> usize {
        self.nlines
    }

    /// Writes Y(ω) = Φ diag(h) Φᵀ (+ R) for every line into `out`, laid out
    /// `[line][i][j]` with `n = shapes.nrows()`; `out.len()` must be `nlines·n²`.
    ///
    /// `shapes` is `n × nmodes` (mode shapes at the requested DOFs only).
    pub fn synthesize_symmetric(
        &self,
        shapes: MatRef<'_, f64>,
        residual: Option<MatRef<'_, f64>>,
        ws: &mut SynthesisWorkspace,
        out: &mut [c64],
    ) {
        self.load_shapes(shapes, residual, ws);
        let n = ws.n;
        assert_eq!(out.len(), self.nlines * n * n, "output buffer size");
        let (block, packed) = (n * n, n * (n + 1) / 2);
        let (mut chunk_re, mut chunk_im) = (std::mem::take(&mut ws.chunk_re), std::mem::take(&mut ws.chunk_im));
        let most = CHUNK_LINES.min(self.nlines).div_ceil(LANES) * packed;
        chunk_re.resize(most, [0.0; LANES]);
        chunk_im.resize(most, [0.0; LANES]);
        let mut start = 0;
        while start < self.nlines {
            let len = CHUNK_LINES.min(self.nlines - start);
            self.synthesize_lanes_as(ws, start, len, &mut chunk_re, &mut chunk_im, true);
            // Line by line, so each line's block is written in one place.
            for l in 0..len {
                let (b, lane) = (l / LANES, l % LANES);
                let line = &mut out[(start + l) * block..(start + l + 1) * block];
                for (p, &(i, j)) in ws.pairs.iter().enumerate() {
                    let v = c64::new(chunk_re[b * packed + p][lane], chunk_im[b * packed + p][lane]);
                    line[i * n + j] = v;
                    line[j * n + i] = v;
                }
            }
            start += len;
        }
        (ws.chunk_re, ws.chunk_im) = (chunk_re, chunk_im);
    }

    /// Prepares `ws` for synthesis by these factors at new mode shapes (`n × nmodes`, at the requested DOFs
    /// only) and optional residual flexibility (`n × n`): the per-position part of
    /// [`ModalFactors::synthesize_lanes`], done once before its calls.
    pub fn load_shapes(&self, shapes: MatRef<'_, f64>, residual: Option<MatRef<'_, f64>>, ws: &mut SynthesisWorkspace) {
        let n = shapes.nrows();
        let m = self.nmodes();
        assert_eq!(shapes.ncols(), m, "mode count of shapes and factors differ");
        ws.n = n;
        ws.pairs.clear();
        for i in 0..n {
            for j in i..n {
                ws.pairs.push((i, j));
            }
        }
        let np = ws.pairs.len();
        ws.residual.clear();
        ws.residual
            .extend(ws.pairs.iter().map(|&(i, j)| residual.map_or(0.0, |r| r[(i, j)])));
        // Column by column over contiguous slices.
        // (`max(1)`: no DOFs, no pairs, no chunks.)
        ws.products.resize(np * m, 0.0);
        for (r, products) in ws.products.chunks_exact_mut(np.max(1)).enumerate() {
            ws.shape.clear();
            ws.shape.extend(shapes.col(r).iter());
            let mut rest = products;
            for (i, &si) in ws.shape.iter().enumerate() {
                let (row, tail) = rest.split_at_mut(n - i);
                for (v, &sj) in row.iter_mut().zip(&ws.shape[i..]) {
                    *v = si * sj;
                }
                rest = tail;
            }
        }
        ws.terms.clear();
        ws.term_offsets.clear();
        for s in &self.segments {
            ws.term_offsets.push(ws.terms.len());
            let terms: &[f64] = match &s.weights {
                Some(w) => {
                    reduce(&ws.products, w.as_ref(), np, &mut ws.reduced);
                    &ws.reduced
                }
                None => &ws.products,
            };
            // Tile by tile as the kernel sums them: each tile's terms are one contiguous run.
            let mut p0 = 0;
            while p0 < np {
                let tile = pair_tile(p0, np);
                for term in terms.chunks_exact(np.max(1)) {
                    ws.terms.extend_from_slice(&term[p0..p0 + tile]);
                }
                p0 += tile;
            }
        }
    }

    /// Synthesises lines `start .. start + len` (at most [`CHUNK_LINES`]) at the shapes last
    /// given to [`ModalFactors::load_shapes`], lane-minor for the batched coupling kernel:
    /// line `start + l` goes to lane `l % LANES` of batch `l / LANES`, whose entry i·n + j
    /// is `out`'s entry batch·n² + i·n + j. Lanes past `len` in the last batch hold the
    /// following lines (past the grid's end, its last line), so every lane is finite.
    ///
    /// # Panics
    /// If `start` is not a multiple of [`LANES`], the range leaves the grid or exceeds
    /// [`CHUNK_LINES`], or `out` has fewer than `⌈len / LANES⌉ · n²` entries (programming
    /// errors).
    pub fn synthesize_lanes(&self, ws: &mut SynthesisWorkspace, start: usize, len: usize, mut out: SplitLanesMut<'_>) {
        let (re, im) = out.parts();
        self.synthesize_lanes_as(ws, start, len, re, im, false);
    }

    /// [`ModalFactors::synthesize_lanes`] into upper triangles packed row by row, the
    /// symmetric layout of [`crate::coupling::LaneBlock`]: batch b's entry (i, j), i ≤ j, is
    /// `out`'s entry b·n(n + 1)/2 + i·n − i(i − 1)/2 + j − i. Half the stores and half the
    /// buffer.
    ///
    /// # Panics
    /// As [`ModalFactors::synthesize_lanes`], with `⌈len / LANES⌉ · n(n + 1)/2` entries.
    pub fn synthesize_lanes_packed(
        &self,
        ws: &mut SynthesisWorkspace,
        start: usize,
        len: usize,
        mut out: SplitLanesMut<'_>,
    ) {
        let (re, im) = out.parts();
        self.synthesize_lanes_as(ws, start, len, re, im, true);
    }

    /// The body of both layouts.
    fn synthesize_lanes_as(
        &self,
        ws: &mut SynthesisWorkspace,
        start: usize,
        len: usize,
        re: &mut [[f64; LANES]],
        im: &mut [[f64; LANES]],
        packed: bool,
    ) {
        assert!(
            start.is_multiple_of(LANES) && start + len <= self.nlines && len <= CHUNK_LINES,
            "lines {start}..{} of {}",
            start + len,
            self.nlines
        );
        let n = ws.n;
        let block = if packed { n * (n + 1) / 2 } else { n * n };
        let batches = len.div_ceil(LANES);
        assert!(
            re.len() >= batches * block && im.len() >= batches * block,
            "lane buffers too short"
        );
        if len == 0 {
            return;
        }
        let (first, np) = (start / LANES, ws.pairs.len());
        // Batch by batch of the range, segment by segment: each run shares its terms.
        for (s, &terms_at) in self.segments.iter().zip(&ws.term_offsets) {
            let (b0, b1) = (s.first.max(first), (s.first + s.batches).min(first + batches));
            if b0 >= b1 {
                continue;
            }
            let rank = s.rank;
            let h = &self.lanes[s.offset + 2 * (b0 - s.first) * rank..s.offset + 2 * (b1 - s.first) * rank];
            let at = (b0 - first) * block;
            let mut out = Out {
                re: &mut re[at..],
                im: &mut im[at..],
                pairs: &ws.pairs,
                residual: &ws.residual,
                n,
                block,
                packed,
            };
            let terms = &ws.terms[terms_at..terms_at + np * rank];
            dispatch_fused(
                &mut out,
                #[inline(always)]
                |out| synthesize_batches::<true>(h, rank, b1 - b0, terms, out),
                #[inline(always)]
                |out| synthesize_batches::<false>(h, rank, b1 - b0, terms, out),
            );
        }
    }
}

/// The low-rank form (W, G) of the factors `h` on batches `first .. first + len`, each mode's
/// row scaled by its `peak` over the whole grid, to within `tolerance`
/// ([`ModalFactors::compressed`]); `None` where it would need as many terms as modes.
///
/// A row-pivoted Gram–Schmidt with the residual kept explicitly: each step takes the scaled
/// row of largest residual norm as the next basis vector (orthogonalised twice), and it stops
/// when no residual entry exceeds the tolerance. The residual is the attained error itself,
/// so the bound is checked, not inferred. (With faer's column-pivoted QR, |R_kk| stopped
/// decreasing below about 1e-10, probably because it downdates its column norms: on 256-line
/// segments its diagonal test gave ranks whose error was 1e-10 to 1e-8.)
fn compress_segment(
    h: &Mat<f64>,
    peak: &[f64],
    first: usize,
    len: usize,
    tolerance: f64,
) -> Option<(Mat<f64>, Mat<f64>)> {
    let (m, c0, cols) = (h.nrows(), 2 * LANES * first, 2 * LANES * len);
    let scaled = Mat::from_fn(m, cols, |r, c| h[(r, c0 + c)] / peak[r]);
    let mut residual = scaled.clone();
    // Orthonormal basis vectors of the row space, one per row of `basis`.
    let most = m.min(cols);
    let mut basis: Mat<f64> = Mat::zeros(most, cols);
    let mut rank = 0;
    loop {
        if residual.norm_max() <= tolerance {
            break;
        }
        if rank == most || rank + 1 >= m {
            return None;
        }
        let norm = |v: faer::RowRef<'_, f64>| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let pivot = (0..m)
            .map(|r| (r, norm(residual.row(r))))
            .fold((0, -1.0), |best, (r, v)| if v > best.1 { (r, v) } else { best });
        let mut q = residual.row(pivot.0).to_owned();
        for _ in 0..2 {
            // q −= (q Bᵀ) B over the vectors so far.
            let done = basis.subrows(0, rank);
            let along = &q * done.transpose();
            q -= &along * done;
        }
        let qn = norm(q.as_ref());
        if !(qn > 0.0 && qn.is_finite()) {
            return None;
        }
        q /= faer::Scale(qn);
        // Residual −= (residual qᵀ) q.
        let along = &residual * q.transpose();
        residual -= &along * &q;
        basis.row_mut(rank).copy_from(&q);
        rank += 1;
    }
    let basis = basis.subrows(0, rank).to_owned();
    let coef = &scaled * basis.transpose();
    // The form as stored, checked once more: rounding in the updates must not hide an error.
    let err = (&coef * &basis - &scaled).norm_max();
    if !(err <= tolerance) {
        return None;
    }
    Some((Mat::from_fn(m, rank, |r, k| peak[r] * coef[(r, k)]), basis))
}

/// Flops per pair of DOFs and position to synthesise `lines` lines from `rank` terms: the sums
/// (4 per term and line), and for a low-rank form over `modes` modes the product with its W
/// (2 per mode and term); `None` for exact factors, which need no product.
fn synthesis_flops(rank: usize, modes: Option<usize>, lines: usize) -> usize {
    rank * (2 * modes.unwrap_or(0) + 4 * lines)
}

/// Each row's largest magnitude: the peak of each mode's factors on the grid.
fn row_peaks(h: &Mat<f64>) -> Vec<f64> {
    (0..h.nrows())
        .map(|r| (0..h.ncols()).fold(0.0f64, |a, c| a.max(h[(r, c)].abs())))
        .collect()
}

/// A factor matrix's columns regrouped batch by batch (see [`ModalFactors::lanes`]).
fn batch_major(h: &Mat<f64>) -> Vec<Lanes> {
    let batches = h.ncols() / (2 * LANES);
    let mut lanes = Vec::with_capacity(2 * batches * h.nrows());
    for b in 0..batches {
        for k in 0..h.nrows() {
            lanes.push(std::array::from_fn(|l| h[(k, 2 * LANES * b + l)]));
            lanes.push(std::array::from_fn(|l| h[(k, 2 * LANES * b + LANES + l)]));
        }
    }
    lanes
}

/// Pairs summed together: 4 pairs' real and imaginary sums are 8 independent chains of fused
/// multiply–adds, as many as cover their latency at two per cycle. With 256-bit vectors
/// ([`crate::simd::narrow`]) those 8 sums fill all 16 registers, so the tile is summed in two
/// halves of [`NARROW_PAIRS`] pairs, each pair's sum in the same order.
const PAIR_TILE: usize = 4;

/// Pairs summed together where vectors are 256 bits wide: 8 registers of sums.
const NARROW_PAIRS: usize = 2;

/// Y of every pair on `batches` batches whose `rank` terms `h` holds (2 · rank lanes each), into
/// `out`: the sums Σ_k terms[k, p] · h_k with the term broadcast across the batch's lines.
#[inline(always)]
fn synthesize_batches<const FUSED: bool>(h: &[Lanes], rank: usize, batches: usize, terms: &[f64], out: &mut Out<'_>) {
    let np = out.pairs.len();
    let narrow = crate::simd::narrow();
    for b in 0..batches {
        let h = &h[2 * rank * b..2 * rank * (b + 1)];
        let mut p0 = 0;
        while p0 < np {
            let tile = pair_tile(p0, np);
            let terms = &terms[p0 * rank..(p0 + tile) * rank];
            if tile == PAIR_TILE && narrow {
                for first in (0..PAIR_TILE).step_by(NARROW_PAIRS) {
                    let (sr, si) = pair_sums::<NARROW_PAIRS, PAIR_TILE, FUSED>(h, terms, first);
                    for t in 0..NARROW_PAIRS {
                        out.store(b, p0 + first + t, sr[t], si[t]);
                    }
                }
            } else if tile == PAIR_TILE {
                let (sr, si) = pair_sums::<PAIR_TILE, PAIR_TILE, FUSED>(h, terms, 0);
                for t in 0..PAIR_TILE {
                    out.store(b, p0 + t, sr[t], si[t]);
                }
            } else {
                let ([sr], [si]) = pair_sums::<1, 1, FUSED>(h, terms, 0);
                out.store(b, p0, sr, si);
            }
            p0 += tile;
        }
    }
}

/// Where [`synthesize_batches`] writes, as [`ModalFactors::synthesize_lanes`] (or, `packed`,
/// `_packed`) lays lanes out: a struct with a method, not a closure, so that it is compiled
/// inside the dispatched kernel.
struct Out<'a> {
    re: &'a mut [Lanes],
    im: &'a mut [Lanes],
    pairs: &'a [(usize, usize)],
    residual: &'a [f64],
    n: usize,
    block: usize,
    packed: bool,
}

impl Out<'_> {
    /// Stores pair p's sums of batch b, with its residual flexibility.
    #[inline(always)]
    fn store(&mut self, b: usize, p: usize, vr: Lanes, vi: Lanes) {
        let (base, n) = (b * self.block, self.n);
        let res = self.residual[p];
        let vr = lanewise(vr, |v| v + res);
        if self.packed {
            // The pairs run over the upper triangle row by row: p is the packed index.
            (self.re[base + p], self.im[base + p]) = (vr, vi);
        } else {
            let (i, j) = self.pairs[p];
            (self.re[base + i * n + j], self.im[base + i * n + j]) = (vr, vi);
            (self.re[base + j * n + i], self.im[base + j * n + i]) = (vr, vi);
        }
    }
}

/// Pairs summed together from pair `p0` of `np`: [`PAIR_TILE`], then single pairs.
#[inline(always)]
fn pair_tile(p0: usize, np: usize) -> usize {
    if p0 + PAIR_TILE <= np {
        PAIR_TILE
    } else {
        1
    }
}

/// The sums of `T` pairs `first .. first + T` of a tile of `S` pairs, whose terms are `terms`
/// (term-major, `S` per term), over one batch's factors `h`. Each pair's sum runs in term
/// order whatever T and S are.
#[inline(always)]
fn pair_sums<const T: usize, const S: usize, const FUSED: bool>(
    h: &[Lanes],
    terms: &[f64],
    first: usize,
) -> ([Lanes; T], [Lanes; T]) {
    let (mut sr, mut si) = ([[0.0; LANES]; T], [[0.0; LANES]; T]);
    for (hk, w) in h.chunks_exact(2).zip(terms.chunks_exact(S)) {
        let (hr, hi) = (hk[0], hk[1]);
        let w = &w[first..first + T];
        for t in 0..T {
            let c = [w[t]; LANES];
            sr[t] = mul_add::<FUSED>(c, hr, sr[t]);
            si[t] = mul_add::<FUSED>(c, hi, si[t]);
        }
    }
    (sr, si)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::{Direction, Dof, DofSet};

    fn model(hz: &[f64], ndofs: u64) -> ModalModel {
        let dofs = DofSet::new(
            (0..ndofs)
                .flat_map(|p| Dof::of_point(p, &Direction::TRANSLATIONS))
                .collect(),
            "test",
        )
        .unwrap();
        let shapes = Mat::from_fn(dofs.len(), hz.len(), |i, r| ((1 + i * 7 + r * 13) as f64 * 0.61).sin());
        let m = hz.len();
        ModalModel::from_hz(
            "test",
            dofs,
            shapes,
            hz,
            vec![0.02; m],
            vec![1.0 + 0.1 * (m as f64).sqrt(); m],
        )
        .unwrap()
    }

    /// Worst |Y_compressed − Y_exact| over the bound's scale Σ_r |φ_ir φ_jr| max_ω |h_r(ω)|.
    fn worst_scaled_error(model: &ModalModel, grid: &FrequencyGrid, tol: f64) -> (f64, usize) {
        let exact = ModalFactors::new(model, grid).unwrap();
        let low = ModalFactors::compressed(model, grid, tol).unwrap();
        let n = model.dofs().len();
        let (mut a, mut b) = (
            vec![c64::new(0.0, 0.0); grid.len() * n * n],
            vec![c64::new(0.0, 0.0); grid.len() * n * n],
        );
        let mut ws = SynthesisWorkspace::default();
        exact.synthesize_symmetric(model.shapes(), None, &mut ws, &mut a);
        low.synthesize_symmetric(model.shapes(), None, &mut ws, &mut b);
        let peak = row_peaks(&exact.rebuilt());
        let phi = model.shapes();
        let mut worst = 0.0f64;
        for f in 0..grid.len() {
            for i in 0..n {
                for j in 0..n {
                    let scale: f64 = (0..peak.len())
                        .map(|r| (phi[(i, r)] * phi[(j, r)]).abs() * peak[r])
                        .sum();
                    let k = f * n * n + i * n + j;
                    worst = worst.max((a[k] - b[k]).norm() / scale);
                }
            }
        }
        (worst, low.rank())
    }

    #[test]
    fn packed_lanes_are_the_full_lanes_upper_triangle() {
        // 20 lines: two batches and a partial third, with compression active.
        let model = model(&[80.0, 150.0, 400.0, 900.0], 3);
        let grid = FrequencyGrid::linear(50.0, 1000.0, 20).unwrap();
        let factors = ModalFactors::compressed(&model, &grid, 1e-12).unwrap();
        let mut ws = SynthesisWorkspace::default();
        factors.load_shapes(model.shapes(), None, &mut ws);
        let n = model.dofs().len();
        let len = grid.len().min(CHUNK_LINES);
        let batches = len.div_ceil(LANES);
        let (mut re, mut im) = (vec![[0.0; LANES]; batches * n * n], vec![[0.0; LANES]; batches * n * n]);
        factors.synthesize_lanes(&mut ws, 0, len, SplitLanesMut::new(&mut re, &mut im));
        let upper = n * (n + 1) / 2;
        let (mut pre, mut pim) = (vec![[0.0; LANES]; batches * upper], vec![[0.0; LANES]; batches * upper]);
        factors.synthesize_lanes_packed(&mut ws, 0, len, SplitLanesMut::new(&mut pre, &mut pim));
        for b in 0..batches {
            let mut p = b * upper;
            for i in 0..n {
                for j in i..n {
                    assert_eq!(pre[p], re[b * n * n + i * n + j], "re ({i}, {j}) of batch {b}");
                    assert_eq!(pim[p], im[b * n * n + i * n + j], "im ({i}, {j}) of batch {b}");
                    p += 1;
                }
            }
        }
    }

    #[test]
    fn narrow_halves_of_a_pair_tile_give_its_bits() {
        // The AVX2 path sums a tile's pairs two at a time: no pair's bits may change, in
        // either build.
        // Irregular values of mixed sign, so sums in another order would round differently.
        let rank = 7;
        let h: Vec<Lanes> = (0..2 * rank)
            .map(|k| std::array::from_fn(|l| ((k * LANES + l) as f64 * 1.3).sin()))
            .collect();
        let terms: Vec<f64> = (0..rank * PAIR_TILE).map(|e| (e as f64 * 0.7 + 0.2).cos()).collect();
        let bits = |v: Lanes| v.map(f64::to_bits);
        let whole = [
            pair_sums::<PAIR_TILE, PAIR_TILE, true>(&h, &terms, 0),
            pair_sums::<PAIR_TILE, PAIR_TILE, false>(&h, &terms, 0),
        ];
        for first in (0..PAIR_TILE).step_by(NARROW_PAIRS) {
            let halves = [
                pair_sums::<NARROW_PAIRS, PAIR_TILE, true>(&h, &terms, first),
                pair_sums::<NARROW_PAIRS, PAIR_TILE, false>(&h, &terms, first),
            ];
            for (half, whole) in halves.iter().zip(&whole) {
                for t in 0..NARROW_PAIRS {
                    assert_eq!(bits(half.0[t]), bits(whole.0[first + t]), "pair {} (re)", first + t);
                    assert_eq!(bits(half.1[t]), bits(whole.1[first + t]), "pair {} (im)", first + t);
                }
            }
        }
        // And the sums are what they should be: pair 1's real part on lane 3, summed apart.
        let want: f64 = (0..rank).map(|k| terms[k * PAIR_TILE + 1] * h[2 * k][3]).sum();
        assert!((whole[0].0[1][3] - want).abs() <= 1e-15 * rank as f64);
    }

    #[test]
    fn unfused_kernel_matches_the_fused_one_to_rounding() {
        // CPUs without FMA run the `FUSED = false` build: the same sums, each product rounded
        // before its addition. 21 pairs (five tiles of four and a single pair), 3 batches (the
        // last partial), and a residual.
        let model = model(&[80.0, 150.0, 400.0, 900.0, 1300.0], 2);
        let grid = FrequencyGrid::linear(50.0, 1000.0, 20).unwrap();
        let factors = ModalFactors::new(&model, &grid).unwrap();
        let mut ws = SynthesisWorkspace::default();
        let residual = Mat::from_fn(6, 6, |i, j| 1e-9 / (1.0 + i as f64 + j as f64));
        factors.load_shapes(model.shapes(), Some(residual.as_ref()), &mut ws);
        assert_eq!(ws.pairs.len(), 21);
        let (n, batches) = (ws.n, grid.len().div_ceil(LANES));
        let size = batches * n * (n + 1) / 2;
        let (mut fused_re, mut fused_im) = (vec![[0.0; LANES]; size], vec![[0.0; LANES]; size]);
        factors.synthesize_lanes_packed(&mut ws, 0, grid.len(), SplitLanesMut::new(&mut fused_re, &mut fused_im));
        let (mut re, mut im) = (vec![[0.0; LANES]; size], vec![[0.0; LANES]; size]);
        let mut out = Out {
            re: &mut re,
            im: &mut im,
            pairs: &ws.pairs,
            residual: &ws.residual,
            n,
            block: n * (n + 1) / 2,
            packed: true,
        };
        synthesize_batches::<false>(&factors.lanes, factors.rank(), batches, &ws.terms, &mut out);
        let scale = fused_re
            .iter()
            .chain(&fused_im)
            .flatten()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        for (got, want) in re
            .iter()
            .chain(&im)
            .flatten()
            .zip(fused_re.iter().chain(&fused_im).flatten())
        {
            // Sums of five modes' terms: the builds differ by a few roundoffs of the largest.
            assert!((got - want).abs() <= 1e-14 * scale, "{got} vs {want}");
        }
    }

    #[test]
    fn compression_meets_its_bound_and_cuts_the_rank_for_modes_above_the_band() {
        let grid = FrequencyGrid::linear(1.0, 2000.0, 800).unwrap();
        let hz: Vec<f64> = (0..150).map(|r| 60.0 * (1.0 + r as f64).powf(1.3)).collect();
        let m = model(&hz, 4);
        let mut ranks = Vec::new();
        for tol in [1e-8, 1e-12] {
            let (err, rank) = worst_scaled_error(&m, &grid, tol);
            let factor_err = worst_factor_error(&m, &grid, tol);
            // The per-factor guarantee, and the receptance bound it implies (plus rounding).
            assert!(factor_err <= tol, "tol {tol}: factor error {factor_err:.2e}");
            assert!(err <= tol + 1e-13, "tol {tol}: scaled error {err:.2e}");
            assert!(rank < 60, "tol {tol}: rank {rank} of 150");
            ranks.push(rank);
        }
        // A looser tolerance must drop terms, or the truncation is not being exercised.
        assert!(ranks[0] < ranks[1], "ranks {ranks:?}");
    }

    /// Worst |(W G − H)_rc| / max_c |H_rc| over every mode r and column c.
    fn worst_factor_error(model: &ModalModel, grid: &FrequencyGrid, tol: f64) -> f64 {
        let exact = ModalFactors::new(model, grid).unwrap();
        let low = ModalFactors::compressed(model, grid, tol).unwrap();
        assert!(low.segments.iter().any(|s| s.weights.is_some()), "compressed");
        let (rebuilt, h) = (low.rebuilt(), exact.rebuilt());
        let peak = row_peaks(&h);
        let mut worst = 0.0f64;
        for (r, peak) in peak.iter().enumerate() {
            for c in 0..h.ncols() {
                worst = worst.max((rebuilt[(r, c)] - h[(r, c)]).abs() / peak);
            }
        }
        worst
    }

    #[test]
    fn segments_cut_the_terms_of_a_wide_band_and_keep_the_bound() {
        // The benchmark's column: 150 modes from 60 Hz up, 2000 lines to 2 kHz.
        let grid = FrequencyGrid::linear(1.0, 2000.0, 2000).unwrap();
        let hz: Vec<f64> = (0..150).map(|r| 60.0 * (1.0 + r as f64).powf(1.3)).collect();
        let m = model(&hz, 2);
        let tol = 1e-12;
        let low = ModalFactors::compressed(&m, &grid, tol).unwrap();
        let ranks: Vec<_> = low.ranks().collect();
        assert!(ranks.len() > 1, "one segment: {ranks:?}");
        // The segments cover the grid in order.
        assert_eq!(ranks[0].0.start, 0);
        assert_eq!(ranks.last().unwrap().0.end, grid.len());
        assert!(ranks.windows(2).all(|w| w[0].0.end == w[1].0.start), "{ranks:?}");
        // Against the whole band in one piece: fewer terms on every segment, and fewer flops.
        let h = ModalFactors::factor_matrix(&m, &grid).unwrap();
        let peak = row_peaks(&h);
        let batches = h.ncols() / (2 * LANES);
        let (w, _) = compress_segment(&h, &peak, 0, batches, tol).expect("whole band compresses");
        let whole = w.ncols();
        assert!(
            ranks.iter().all(|(_, r)| *r < whole),
            "whole band {whole}, segments {ranks:?}"
        );
        let flops = |rank: usize, lines: usize| synthesis_flops(rank, Some(150), lines);
        let segmented: usize = ranks.iter().map(|(l, r)| flops(*r, l.len())).sum();
        // About 0.75 of the whole band's on this model (ranks 14–20 on 256-line segments
        // against 30): at most 0.8.
        assert!(
            5 * segmented < 4 * flops(whole, grid.len()),
            "{segmented} flops per pair"
        );
        // The guarantees hold segment by segment.
        let factor_err = worst_factor_error(&m, &grid, tol);
        assert!(factor_err <= tol, "factor error {factor_err:.2e}");
        let (err, _) = worst_scaled_error(&m, &grid, tol);
        assert!(err <= tol + 1e-13, "scaled error {err:.2e}");
    }

    #[test]
    fn a_range_across_segments_gives_each_batch_its_own_bits() {
        // Chunks need not line up with segments: a range starting inside one segment and
        // ending inside the next gives the bits of aligned calls.
        let grid = FrequencyGrid::linear(1.0, 2000.0, 2000).unwrap();
        let hz: Vec<f64> = (0..60).map(|r| 60.0 * (1.0 + r as f64).powf(1.3)).collect();
        let m = model(&hz, 2);
        let low = ModalFactors::compressed(&m, &grid, 1e-12).unwrap();
        let ranks: Vec<_> = low.ranks().collect();
        assert!(ranks.len() > 1, "one segment: {ranks:?}");
        let boundary = ranks[0].0.end;
        let mut ws = SynthesisWorkspace::default();
        low.load_shapes(m.shapes(), None, &mut ws);
        let n = m.dofs().len();
        let upper = n * (n + 1) / 2;
        let synth = |ws: &mut SynthesisWorkspace, start: usize, len: usize| {
            let size = len.div_ceil(LANES) * upper;
            let (mut re, mut im) = (vec![[0.0; LANES]; size], vec![[0.0; LANES]; size]);
            low.synthesize_lanes_packed(ws, start, len, SplitLanesMut::new(&mut re, &mut im));
            (re, im)
        };
        let (start, len) = (boundary - 3 * LANES, 5 * LANES + 3);
        let (across_re, across_im) = synth(&mut ws, start, len);
        let (before_re, before_im) = synth(&mut ws, start, 3 * LANES);
        let (after_re, after_im) = synth(&mut ws, boundary, 2 * LANES + 3);
        let joined_re: Vec<Lanes> = before_re.into_iter().chain(after_re).collect();
        let joined_im: Vec<Lanes> = before_im.into_iter().chain(after_im).collect();
        let bits = |v: &[Lanes]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&across_re), bits(&joined_re));
        assert_eq!(bits(&across_im), bits(&joined_im));
        // And they are the receptances: against the exact synthesis of the same lines.
        let exact = ModalFactors::new(&m, &grid).unwrap();
        let mut wx = SynthesisWorkspace::default();
        exact.load_shapes(m.shapes(), None, &mut wx);
        let size = len.div_ceil(LANES) * upper;
        let (mut re, mut im) = (vec![[0.0; LANES]; size], vec![[0.0; LANES]; size]);
        exact.synthesize_lanes_packed(&mut wx, start, len, SplitLanesMut::new(&mut re, &mut im));
        let scale = re.iter().chain(&im).flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        for (got, want) in across_re
            .iter()
            .chain(&across_im)
            .flatten()
            .zip(re.iter().chain(&im).flatten())
        {
            // The bound allows 1e-12 · Σ_r |φ_ir φ_jr| max_ω |h_r| per entry, which may exceed
            // 1e-12 of these lines' largest entry; the error measured 4e-15 of that entry.
            assert!((got - want).abs() <= 1e-12 * scale, "{got} vs {want}");
        }
    }

    #[test]
    fn modes_inside_the_band_keep_their_terms() {
        let grid = FrequencyGrid::linear(1.0, 2000.0, 400).unwrap();
        let hz: Vec<f64> = (0..12).map(|r| 120.0 + 150.0 * r as f64).collect();
        let m = model(&hz, 2);
        let (err, rank) = worst_scaled_error(&m, &grid, 1e-12);
        assert!(err <= 1e-12, "scaled error {err:.2e}");
        assert!(rank >= 10, "resonant modes each need a term, got rank {rank} of 12");
    }

    /// Found by the lane-path property test: more modes than factor columns (2 · lines) made
    /// the rank search index past the QR's diagonal.
    #[test]
    fn more_modes_than_factor_columns() {
        let grid = FrequencyGrid::linear(10.0, 900.0, 3).unwrap();
        let hz: Vec<f64> = (0..20).map(|r| 40.0 + 110.0 * r as f64).collect();
        let m = model(&hz, 2);
        let (err, rank) = worst_scaled_error(&m, &grid, 1e-12);
        assert!(rank <= 6, "rank {rank} above 2 · lines");
        assert!(err <= 1e-12, "scaled error {err:.2e}");
        assert!(worst_factor_error(&m, &grid, 1e-12) <= 1e-12);
    }

    #[test]
    fn compression_rejects_a_bad_tolerance() {
        let grid = FrequencyGrid::linear(1.0, 100.0, 10).unwrap();
        let m = model(&[50.0, 80.0], 1);
        for tol in [0.0, -1.0, 1.0, f64::NAN] {
            let e = ModalFactors::compressed(&m, &grid, tol).unwrap_err().to_string();
            assert!(e.contains("compression tolerance"), "{e}");
        }
    }
}
