//! The batch kernel: Z = B Y Bᵀ + Γ and −(B Y)_{:,O} formed on [`LANES`] lines at once,
//! factored ([`BatchLu`]), and the outputs' correction applied.

use super::*;

impl CouplingPlan {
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
    pub(super) fn with_blocks<R>(&self, re: &[Lanes], im: &[Lanes], f: impl FnOnce(&[LaneBlock<'_>]) -> R) -> R {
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

    /// The batch kernel on receptances gathered lane-minor (component c's required block
    /// row-major in `blocks[c]`). Every step is a vector operation across the batch's lines, as
    /// in [`BatchLu`]: scalar complex arithmetic per line was most of a short coupling's time.
    pub(super) fn solve_gathered(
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
    pub(super) fn solve_gathered_inline<const FUSED: bool>(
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
    pub(super) fn form_output_rows(&self, symmetric: bool, blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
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
    pub(super) fn uncoupled_output(
        &self,
        blocks: &[LaneBlock<'_>],
        i: (usize, usize),
        j: (usize, usize),
    ) -> ComplexLanes {
        let ((ci, li), (cj, lj)) = (i, j);
        if ci != cj {
            return ComplexLanes::ZERO;
        }
        let at = block_index(self.required[ci].len(), blocks[ci].re.len(), li, lj);
        ComplexLanes {
            re: blocks[ci].re[at],
            im: blocks[ci].im[at],
        }
    }

    /// Y_c,OO = Y_OO + (Y Bᵀ)_{O,:} A for the lanes not in `ldlt`, with A in the right-hand
    /// sides' place.
    #[inline(always)]
    pub(super) fn outputs_from_a(&self, ldlt: [bool; LANES], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        let (ybt, a) = (
            SplitLanes::new(&ws.ybt_re, &ws.ybt_im),
            SplitLanes::new(&ws.rhs_re, &ws.rhs_im),
        );
        for (i, &(ci, li)) in self.outputs_local.iter().enumerate() {
            for (j, &(cj, lj)) in self.outputs_local.iter().enumerate() {
                let mut acc = self.uncoupled_output(blocks, (ci, li), (cj, lj));
                for s in 0..nr {
                    acc = acc.plus_product(ybt.get(i * nr + s), a.get(s * no + j));
                }
                let at = i * no + j;
                for l in (0..LANES).filter(|&l| !ldlt[l]) {
                    ws.out_re[at][l] = acc.re[l];
                    ws.out_im[at][l] = acc.im[l];
                }
            }
        }
    }

    /// Y_c,OO = Y_OO − Rᵀ Z⁻¹ R = Y_OO − Wᵀ D⁻¹ W for the lanes in `ldlt` (Z = L D Lᵀ), with
    /// W = L⁻¹ R in the right-hand sides' place (R = −(B Y)_{:,O}, so (Y Bᵀ)_{O,:} = −Rᵀ).
    /// Only called with symmetric blocks; each entry (i, j), i ≤ j, is summed once and
    /// mirrored, so these outputs are symmetric bit for bit. Each term is −d_s⁻¹ (w_si w_sj),
    /// the product of the two outputs' entries first, which gives the same bits either way
    /// round, so an entry does not depend on which of its outputs comes first (two stage
    /// caches may list a stage's outputs in different orders).
    #[inline(always)]
    pub(super) fn outputs_from_ldlt(&self, ldlt: [bool; LANES], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
        let nr = self.rows.len();
        let no = self.outputs.len();
        let w = SplitLanes::new(&ws.rhs_re, &ws.rhs_im);
        for (i, &(ci, li)) in self.outputs_local.iter().enumerate() {
            for (j, &(cj, lj)) in self.outputs_local.iter().enumerate().skip(i) {
                let mut acc = self.uncoupled_output(blocks, (ci, li), (cj, lj));
                for s in 0..nr {
                    acc = acc.plus_product(-ws.lu.inverse_pivot(s), w.get(s * no + i) * w.get(s * no + j));
                }
                for at in [i * no + j, j * no + i] {
                    for l in (0..LANES).filter(|&l| ldlt[l]) {
                        ws.out_re[at][l] = acc.re[l];
                        ws.out_im[at][l] = acc.im[l];
                    }
                }
            }
        }
    }

    /// Z and the right-hand sides as direct sums over receptance entries.
    #[inline(always)]
    pub(super) fn form_direct(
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
                ws.lu.set_lanes(r, s, ComplexLanes { re: zr, im: zi });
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
    pub(super) fn form_through_by(&self, omegas: &[f64], blocks: &[LaneBlock<'_>], ws: &mut CouplingWorkspace) {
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
                // Flat loops over lane-minor rows, vectorised across lanes and entries alike.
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
                ws.lu.set_lanes(r, s, ComplexLanes { re: zr, im: zi });
            }
            for (k, &o) in self.outputs.iter().enumerate() {
                ws.rhs_re[r * no + k] = neg(by_re[o]);
                ws.rhs_im[r * no + k] = neg(by_im[o]);
            }
        }
    }
}

/// Work buffers of a [`CouplingPlan`] for one batch of up to [`LANES`] lines, lane-minor
/// (one `[f64; LANES]` per entry) so the kernel vectorises across lines.
#[derive(Debug)]
pub struct CouplingWorkspace {
    /// How the direct sums read each component's block in the current batch.
    pub(super) layouts: Vec<Layout>,
    /// The components' required receptance blocks, row-major one after the other.
    pub(super) y_re: Vec<Lanes>,
    pub(super) y_im: Vec<Lanes>,
    /// B Y, row-major `constraints × required DOFs`.
    pub(super) by_re: Vec<Lanes>,
    pub(super) by_im: Vec<Lanes>,
    /// (Y Bᵀ)_{O,:}, row-major `outputs × constraints`.
    pub(super) ybt_re: Vec<Lanes>,
    pub(super) ybt_im: Vec<Lanes>,
    /// Coupled receptance at the outputs, row-major `outputs × outputs`.
    pub(super) out_re: Vec<Lanes>,
    pub(super) out_im: Vec<Lanes>,
    /// A of the last solved line, row-major `constraints × outputs`.
    pub(super) a: Vec<c64>,
    /// Whether A is left out ([`CouplingWorkspace::outputs_only`]).
    pub(super) outputs_only: bool,
    /// Right-hand sides −(B Y)_{:,O}, then A, split by lane: `constraints × outputs`.
    pub(super) rhs_re: Vec<[f64; LANES]>,
    pub(super) rhs_im: Vec<[f64; LANES]>,
    /// One line's outputs for [`CouplingPlan::solve_line`].
    pub(super) line_out: Vec<c64>,
    pub(super) noutputs: usize,
    pub(super) lu: BatchLu,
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
    /// takes one solve per batch instead of about three (docs/performance.md has the
    /// benchmark's figures with either estimate).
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
