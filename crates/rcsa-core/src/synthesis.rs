//! Batched receptance synthesis: Y(ω) = Φ_S diag(h(ω)) Φ_Sᵀ at the (i, j) pairs of the upper
//! triangle, written lane-minor for the coupling kernel: per batch of [`LANES`] lines and pair
//! p, Σ_r φ_ir φ_jr · h_r(ω) with the real product broadcast across the lines.
//!
//! Splitting the complex modal factors into real and imaginary parts halves the flops of a
//! complex product (the shapes are real). The kernel sums four pairs at once over the terms,
//! its results straight in the coupling kernel's layout; a faer GEMM over every line of a
//! chunk did the same flops but needed a second pass to regroup its output by batch
//! (the 6-DOF benchmark's synthesis stage, run alternately: 1.4–1.5 ms then, 1.2–1.4 ms now).
//!
//! [`ModalFactors::compressed`] also factors the modal factors into a low-rank product
//! H ≈ W G. Modes far above the band contribute smooth, nearly static terms whose factors span
//! only a few functions of ω, so a 150-mode model on a 2 kHz band typically needs 30–45 basis
//! functions at 1e-12: the per-position sums shrink by that ratio while W and G are computed
//! once per sweep.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

use crate::batch_lu::LANES;
use crate::c64;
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
    /// The factors (exact), or the basis G of the low-rank form H ≈ W G, batch-major: term k
    /// of batch b is `lanes[2(b·rank + k)]` (real parts) and `lanes[2(b·rank + k) + 1]`
    /// (imaginary parts).
    lanes: Vec<Lanes>,
    /// Terms per entry: the modes, or the rank of the low-rank form.
    rank: usize,
    /// W (`nmodes × rank`) of the low-rank form.
    weights: Option<Mat<f64>>,
    nmodes: usize,
    nlines: usize,
}

/// Reusable buffers for [`ModalFactors::synthesize_symmetric`]; allocate once per sweep.
#[derive(Debug, Clone)]
pub struct SynthesisWorkspace {
    /// DOFs of the loaded shapes.
    n: usize,
    /// Residual flexibility per (i, j) pair (zeros without one).
    residual: Vec<f64>,
    products: Mat<f64>,
    /// `products · W` when the factors are compressed.
    reduced: Mat<f64>,
    /// The synthesis terms (`products` or `reduced`) of each tile of pairs the kernel sums
    /// together, term-major within the tile: term k of pair p0 + t at `p0 · rank + k · T + t`.
    terms: Vec<f64>,
    /// One chunk's packed lanes, for [`ModalFactors::synthesize_symmetric`].
    chunk_re: Vec<Lanes>,
    chunk_im: Vec<Lanes>,
    pairs: Vec<(usize, usize)>,
}

impl Default for SynthesisWorkspace {
    fn default() -> Self {
        Self {
            n: 0,
            residual: Vec::new(),
            products: Mat::zeros(0, 0),
            reduced: Mat::zeros(0, 0),
            terms: Vec::new(),
            chunk_re: Vec::new(),
            chunk_im: Vec::new(),
            pairs: Vec::new(),
        }
    }
}

impl ModalFactors {
    /// Computes the factors; fails if the grid holds 0 Hz and the model has rigid-body modes.
    pub fn new(model: &ModalModel, grid: &FrequencyGrid) -> Result<Self> {
        let h = Self::factor_matrix(model, grid)?;
        Ok(Self::from_matrix(&h, None, grid.len()))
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

    /// Factors stored from `h` (a [`ModalFactors::factor_matrix`], or the basis G of a
    /// low-rank form with its `weights` W).
    fn from_matrix(h: &Mat<f64>, weights: Option<Mat<f64>>, nlines: usize) -> Self {
        Self {
            nmodes: weights.as_ref().map_or(h.nrows(), |w| w.nrows()),
            lanes: batch_major(h),
            rank: h.nrows(),
            weights,
            nlines,
        }
    }

    /// As [`ModalFactors::new`], stored as a low-rank product H ≈ W G when that has fewer
    /// terms than modes.
    ///
    /// Each mode's factor row is scaled to a largest entry of 1; a column-pivoted QR picks the
    /// basis, and the attained error is checked, so every factor h_r(ω) is reproduced to within
    /// `tolerance` times its own largest value on the grid, and each synthesised receptance to
    /// within `tolerance · Σ_r |φ_ir φ_jr| max_ω |h_r(ω)|` plus rounding. 1e-12 keeps results
    /// equal to the exact synthesis far below any modal data's accuracy. Costs a QR of the
    /// `2·lines × modes` factors, once per model and grid.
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
        let nlines = grid.len();
        let exact = || Self::from_matrix(&h, None, nlines);
        let (m, cols) = (h.nrows(), h.ncols());
        if m < 2 {
            return Ok(exact());
        }
        let peak: Vec<f64> = (0..m)
            .map(|r| (0..cols).fold(0.0f64, |a, c| a.max(h[(r, c)].abs())))
            .collect();
        if peak.iter().any(|p| !(p.is_finite() && *p > 0.0)) {
            return Ok(exact()); // nothing to scale by; the exact factors are always valid
        }
        // Column-pivoted QR of the tall scaled factors H̃ᵀ (lines × modes): H̃ᵀ P = Q R with
        // |R_kk| non-increasing, and every row of H̃ lies within |R_kk| (2-norm) of the span of
        // Q's first k columns. (faer's SVD reconstructed this matrix only to ~5e-11, so it
        // cannot honour tolerances near 1e-12; the QR is accurate to rounding.)
        let scaled = Mat::from_fn(cols, m, |c, r| h[(r, c)] / peak[r]);
        let qr = scaled.col_piv_qr();
        let r_diag = qr.thin_R().diagonal().column_vector().to_owned();
        let q = qr.compute_thin_Q();
        // With fewer factor columns (2 · lines) than modes, Q has only that many columns, and
        // they span every row exactly.
        let most = m.min(cols);
        let mut rank = (0..most).take_while(|&k| r_diag[k].abs() > tolerance).count();
        // The bound holds up to rounding: check the error actually attained and add terms
        // until it meets the tolerance (or compression stops paying).
        let (weights, basis) = loop {
            if rank >= m {
                return Ok(exact());
            }
            let basis = q.subcols(0, rank);
            let coef = scaled.transpose() * basis;
            let rebuilt = &coef * basis.transpose();
            let err = (0..m)
                .flat_map(|r| (0..cols).map(move |c| (r, c)))
                .fold(0.0f64, |a, (r, c)| a.max((rebuilt[(r, c)] - scaled[(c, r)]).abs()));
            if err <= tolerance {
                let weights = Mat::from_fn(m, rank, |r, k| peak[r] * coef[(r, k)]);
                break (weights, basis.transpose().to_owned());
            }
            if rank == most {
                return Ok(exact());
            }
            rank = most.min(rank + 1 + rank / 8);
        };
        Ok(Self::from_matrix(&basis, Some(weights), nlines))
    }

    /// Number of modes.
    pub fn nmodes(&self) -> usize {
        self.nmodes
    }

    /// Number of terms each synthesised entry costs: the modes, or the rank of the low-rank
    /// form of [`ModalFactors::compressed`].
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The stored factors back as [`ModalFactors::factor_matrix`] lays them out (tests).
    #[cfg(test)]
    fn matrix(&self) -> Mat<f64> {
        let batches = self.lanes.len() / (2 * self.rank).max(1);
        Mat::from_fn(self.rank, 2 * LANES * batches, |k, c| {
            let (b, within) = (c / (2 * LANES), c % (2 * LANES));
            self.lanes[2 * (b * self.rank + k) + within / LANES][within % LANES]
        })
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
        if ws.products.nrows() != np || ws.products.ncols() != m {
            ws.products = Mat::zeros(np, m);
        }
        for (p, &(i, j)) in ws.pairs.iter().enumerate() {
            for r in 0..m {
                ws.products[(p, r)] = shapes[(i, r)] * shapes[(j, r)];
            }
        }
        if let Some(w) = &self.weights {
            if ws.reduced.nrows() != np || ws.reduced.ncols() != w.ncols() {
                ws.reduced = Mat::zeros(np, w.ncols());
            }
            matmul(
                ws.reduced.as_mut(),
                Accum::Replace,
                ws.products.as_ref(),
                w.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        let terms = match &self.weights {
            Some(_) => ws.reduced.as_ref(),
            None => ws.products.as_ref(),
        };
        // Tile by tile as the kernel sums them: each tile's terms are one contiguous run.
        ws.terms.clear();
        let mut p0 = 0;
        while p0 < np {
            let tile = pair_tile(p0, np);
            for k in 0..terms.ncols() {
                ws.terms.extend((p0..p0 + tile).map(|p| terms[(p, k)]));
            }
            p0 += tile;
        }
    }

    /// Synthesises lines `start .. start + len` (at most [`CHUNK_LINES`]) at the shapes last
    /// given to [`ModalFactors::load_shapes`], lane-minor for the batched coupling kernel:
    /// line `start + l` goes to lane `l % LANES` of batch `l / LANES`, whose entry i·n + j
    /// is `re[batch·n² + i·n + j]`, `im[…]`. Lanes past `len` in the last batch hold the
    /// following lines (past the grid's end, its last line), so every lane is finite.
    ///
    /// # Panics
    /// If `start` is not a multiple of [`LANES`], the range leaves the grid or exceeds
    /// [`CHUNK_LINES`], or the buffers are shorter than `⌈len / LANES⌉ · n²` (programming
    /// errors).
    pub fn synthesize_lanes(
        &self,
        ws: &mut SynthesisWorkspace,
        start: usize,
        len: usize,
        re: &mut [[f64; LANES]],
        im: &mut [[f64; LANES]],
    ) {
        self.synthesize_lanes_as(ws, start, len, re, im, false);
    }

    /// [`ModalFactors::synthesize_lanes`] into upper triangles packed row by row, the
    /// symmetric layout of [`crate::coupling::LaneBlock`]: batch b's entry (i, j), i ≤ j, is
    /// `re[b·n(n + 1)/2 + i·n − i(i − 1)/2 + j − i]`. Half the stores and half the buffer.
    ///
    /// # Panics
    /// As [`ModalFactors::synthesize_lanes`], with buffers of `⌈len / LANES⌉ · n(n + 1)/2`.
    pub fn synthesize_lanes_packed(
        &self,
        ws: &mut SynthesisWorkspace,
        start: usize,
        len: usize,
        re: &mut [[f64; LANES]],
        im: &mut [[f64; LANES]],
    ) {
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
        let (first, rank) = (start / LANES, self.rank());
        let h = &self.lanes[2 * first * rank..2 * (first + batches) * rank];
        let mut out = Out {
            re,
            im,
            pairs: &ws.pairs,
            residual: &ws.residual,
            n,
            block,
            packed,
        };
        let terms = &ws.terms[..];
        dispatch_fused(
            &mut out,
            #[inline(always)]
            |out| synthesize_batches::<true>(h, batches, terms, out),
            #[inline(always)]
            |out| synthesize_batches::<false>(h, batches, terms, out),
        );
    }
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
/// multiply–adds, as many as cover their latency at two per cycle. (Two batches at once, 16
/// chains sharing each broadcast, measured no faster.) With 256-bit vectors
/// ([`crate::simd::narrow`]) those 8 sums fill all 16 registers, so the tile is summed in two
/// halves of [`NARROW_PAIRS`] pairs, each pair's sum in the same order.
const PAIR_TILE: usize = 4;

/// Pairs summed together where vectors are 256 bits wide: 8 registers of sums.
const NARROW_PAIRS: usize = 2;

/// Y of every pair on `batches` batches whose terms `h` holds (2 · rank lanes each), into
/// `out`: the sums Σ_k terms[k, p] · h_k with the term broadcast across the batch's lines.
#[inline(always)]
fn synthesize_batches<const FUSED: bool>(h: &[Lanes], batches: usize, terms: &[f64], out: &mut Out<'_>) {
    let np = out.pairs.len();
    let rank = h.len() / batches.max(1) / 2;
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
/// `_packed`) lays lanes out. A struct with a method, not a closure: LLVM compiled a closure
/// outside the dispatched kernel.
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
        let h = exact.matrix();
        let peak: Vec<f64> = (0..exact.nmodes())
            .map(|r| (0..h.ncols()).fold(0.0f64, |acc, c| acc.max(h[(r, c)].abs())))
            .collect();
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
        factors.synthesize_lanes(&mut ws, 0, len, &mut re, &mut im);
        let upper = n * (n + 1) / 2;
        let (mut pre, mut pim) = (vec![[0.0; LANES]; batches * upper], vec![[0.0; LANES]; batches * upper]);
        factors.synthesize_lanes_packed(&mut ws, 0, len, &mut pre, &mut pim);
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
        factors.synthesize_lanes_packed(&mut ws, 0, grid.len(), &mut fused_re, &mut fused_im);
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
        synthesize_batches::<false>(&factors.lanes, batches, &ws.terms, &mut out);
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
        let w = low.weights.as_ref().expect("compressed");
        let (rebuilt, h) = (w * low.matrix(), exact.matrix());
        let mut worst = 0.0f64;
        for r in 0..h.nrows() {
            let peak = (0..h.ncols()).fold(0.0f64, |a, c| a.max(h[(r, c)].abs()));
            for c in 0..h.ncols() {
                worst = worst.max((rebuilt[(r, c)] - h[(r, c)]).abs() / peak);
            }
        }
        worst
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
