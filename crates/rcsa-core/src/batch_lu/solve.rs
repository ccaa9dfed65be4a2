//! Forward and backward substitution with the factors, four rows at a time.

use super::*;

impl BatchLu {
    /// Solves A X = B in place for every lane, with B row-major `n × k` (entry i·k + c).
    pub fn solve_in_place(&mut self, mut rhs: SplitLanesMut<'_>, k: usize) {
        let (rhs_re, rhs_im) = rhs.parts();
        dispatch_fused(
            (self, rhs_re, rhs_im),
            #[inline(always)]
            |(lu, re, im)| lu.solve_in_place_inline::<true>(re, im, k),
            #[inline(always)]
            |(lu, re, im)| lu.solve_in_place_inline::<false>(re, im, k),
        )
    }

    /// [`BatchLu::solve_in_place`]'s body, inlined into callers' dispatched kernels.
    #[inline(always)]
    pub(crate) fn solve_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        self.forward_in_place_inline::<FUSED>(rhs_re, rhs_im, k);
        self.backward_in_place_inline::<FUSED>(rhs_re, rhs_im, k);
    }

    /// Replaces B (as in [`BatchLu::solve_in_place`]) by L⁻¹ P B, the first half of the
    /// solve: with [`BatchLu::ldlt_lanes`], the half that Bᵀ A⁻¹ B needs. Inlined into the
    /// coupling kernel, its only caller, under that kernel's dispatch.
    #[inline(always)]
    pub(crate) fn forward_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        let n = self.n;
        debug_assert!(rhs_re.len() == n * k && rhs_im.len() == n * k);
        for c in 0..k {
            for i in 0..n {
                if self.perm_uniform {
                    let src = self.perm[i][0] * k + c;
                    self.x_re[i] = Line(rhs_re[src]);
                    self.x_im[i] = Line(rhs_im[src]);
                    continue;
                }
                for l in 0..LANES {
                    let src = self.perm[i][l] * k + c;
                    self.x_re[i].0[l] = rhs_re[src][l];
                    self.x_im[i].0[l] = rhs_im[src][l];
                }
            }
            let (re, im) = (&self.re[..], &self.im[..]);
            triangular::<FUSED, false>(
                &mut self.x_re,
                &mut self.x_im,
                Sweep::Forward { zeros: 0 },
                (re, im),
                None,
            );
            // Column c's own entries only: the other columns' gathers are unaffected.
            for i in 0..n {
                rhs_re[i * k + c] = self.x_re[i].0;
                rhs_im[i * k + c] = self.x_im[i].0;
            }
        }
    }

    /// Replaces L⁻¹ P B, as the forward half leaves it, by A⁻¹ B.
    #[inline(always)]
    pub(crate) fn backward_in_place_inline<const FUSED: bool>(
        &mut self,
        rhs_re: &mut [Lanes],
        rhs_im: &mut [Lanes],
        k: usize,
    ) {
        let n = self.n;
        debug_assert!(rhs_re.len() == n * k && rhs_im.len() == n * k);
        for c in 0..k {
            for i in 0..n {
                self.x_re[i] = Line(rhs_re[i * k + c]);
                self.x_im[i] = Line(rhs_im[i * k + c]);
            }
            let pivots = Some((&self.inv_re[..], &self.inv_im[..]));
            let (re, im) = (&self.re[..], &self.im[..]);
            triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Backward, (re, im), pivots);
            for i in 0..n {
                rhs_re[i * k + c] = self.x_re[i].0;
                rhs_im[i * k + c] = self.x_im[i].0;
            }
        }
    }

    /// x ← U⁻¹ L⁻¹ x for an already permuted x whose first `zeros` entries (a multiple of
    /// [`TILE`]) are zero in every lane (L⁻¹ keeps them zero).
    #[inline(always)]
    pub(super) fn substitute<const FUSED: bool>(&mut self, zeros: usize) {
        let pivots = Some((&self.inv_re[..], &self.inv_im[..]));
        // L and U share the storage: L x' = x reads row i left of L's unit diagonal, U x = x'
        // reads it right of the diagonal and then applies the reciprocal pivot.
        let (re, im) = (&self.re[..], &self.im[..]);
        triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Forward { zeros }, (re, im), None);
        triangular::<FUSED, false>(&mut self.x_re, &mut self.x_im, Sweep::Backward, (re, im), pivots);
    }
}

/// Which way [`triangular`] runs.
#[derive(Debug, Clone, Copy)]
pub(super) enum Sweep {
    /// Lower triangle, first row first; the first `zeros` entries of x, a multiple of
    /// [`TILE`], are zero in every lane (their rows, and products with them, are skipped).
    Forward { zeros: usize },
    /// Upper triangle, last row first.
    Backward,
}

/// Solves a triangular system in place, [`TILE`] rows at a time. Row i of `rows` (n × n,
/// row-major, conjugated when `CONJ`) holds the triangle's entries left of the diagonal
/// ([`Sweep::Forward`]) or right of it. The diagonal is the unit one, or with `pivots` the
/// reciprocals of its entries (conjugated when `CONJ`). A function rather than closures, so
/// that it is compiled inside the dispatched kernel.
#[inline(always)]
pub(super) fn triangular<const FUSED: bool, const CONJ: bool>(
    xr: &mut [Line],
    xi: &mut [Line],
    sweep: Sweep,
    rows: (&[Line], &[Line]),
    pivots: Option<(&[Line], &[Line])>,
) {
    let (forward, skip) = match sweep {
        Sweep::Forward { zeros } => (true, zeros),
        Sweep::Backward => (false, 0),
    };
    // Only a unit-diagonal forward sweep leaves leading zeros zero; whole tiles keep every
    // other row's order of summation.
    debug_assert!(skip == 0 || (pivots.is_none() && skip % TILE == 0));
    let n = xr.len();
    let mut done = 0;
    while done < n - skip {
        let tile = TILE.min(n - skip - done);
        // The tile's rows i0 .. i0 + tile; the finished unknowns are `first` .. `first + done`.
        let (i0, first) = if forward {
            (skip + done, skip)
        } else {
            (n - done - tile, n - done)
        };
        let at = TileAt {
            forward,
            i0,
            first,
            done,
        };
        // One instance per tile size, so that every index into the tile is a constant and its
        // sums stay in registers: with a run-time size they went through the stack.
        match tile {
            TILE => triangular_tile::<TILE, FUSED, CONJ>(xr, xi, at, rows, pivots),
            3 => triangular_tile::<3, FUSED, CONJ>(xr, xi, at, rows, pivots),
            2 => triangular_tile::<2, FUSED, CONJ>(xr, xi, at, rows, pivots),
            _ => triangular_tile::<1, FUSED, CONJ>(xr, xi, at, rows, pivots),
        }
        done += tile;
    }
}

/// Where one tile of [`triangular`] lies.
#[derive(Debug, Clone, Copy)]
pub(super) struct TileAt {
    forward: bool,
    /// The tile's first row.
    i0: usize,
    /// The finished unknowns are `first .. first + done`.
    first: usize,
    done: usize,
}

/// Rows `at.i0 .. at.i0 + T` of [`triangular`]: their dot products with the finished
/// unknowns, then the tile's own triangle in order of dependence. Each row's dot product runs
/// in the same order whatever T is ([`dot_tile`]), so the tile size changes no bits.
#[inline(always)]
pub(super) fn triangular_tile<const T: usize, const FUSED: bool, const CONJ: bool>(
    xr: &mut [Line],
    xi: &mut [Line],
    at: TileAt,
    rows: (&[Line], &[Line]),
    pivots: Option<(&[Line], &[Line])>,
) {
    let (n, i0) = (xr.len(), at.i0);
    let (mut sr, mut si) = ([ZERO; T], [ZERO; T]);
    for t in 0..T {
        (sr[t], si[t]) = (xr[i0 + t].0, xi[i0 + t].0);
    }
    let x = span(xr, xi, at.first, at.done);
    let mut a = [(&[][..], &[][..]); T];
    for (t, a) in a.iter_mut().enumerate() {
        *a = span(rows.0, rows.1, (i0 + t) * n + at.first, at.done);
    }
    (sr, si) = dot_tile::<T, FUSED, CONJ>((sr, si), x, a);
    for step in 0..T {
        let t = if at.forward { step } else { T - 1 - step };
        let i = i0 + t;
        let (tile_re, tile_im) = span(rows.0, rows.1, i * n + i0, T);
        let (mut zr, mut zi) = (sr[t], si[t]);
        for u in 0..T {
            if (at.forward && u < t) || (!at.forward && u > t) {
                let (ar, ai) = (tile_re[u].0, tile_im[u].0);
                let ai = if CONJ { ai.map(|v| -v) } else { ai };
                (zr, zi) = cmul_sub::<FUSED>(zr, zi, ar, ai, sr[u], si[u]);
            }
        }
        (sr[t], si[t]) = match pivots {
            Some((inv_re, inv_im)) => {
                let inv_im = if CONJ { inv_im[i].0.map(|v| -v) } else { inv_im[i].0 };
                cmul::<FUSED>(zr, zi, inv_re[i].0, inv_im)
            }
            None => (zr, zi),
        };
    }
    for t in 0..T {
        xr[i0 + t] = Line(sr[t]);
        xi[i0 + t] = Line(si[t]);
    }
}
