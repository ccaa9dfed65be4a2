//! Lane-minor receptance blocks: the kernel's input layout, full or packed upper triangles.

use super::*;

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
    pub(super) re: &'a [[f64; LANES]],
    /// Imaginary parts, as many.
    pub(super) im: &'a [[f64; LANES]],
    /// See [`LaneBlock::symmetric`].
    pub(super) symmetric: bool,
}

impl<'a> LaneBlock<'a> {
    /// A block of receptances in general (n² entries, row-major).
    #[inline(always)]
    pub fn general(entries: SplitLanes<'a>) -> Self {
        Self {
            re: entries.re(),
            im: entries.im(),
            symmetric: false,
        }
    }

    /// A block whose entry (i, j) equals entry (j, i) bit for bit, as in the blocks
    /// [`crate::ModalFactors::synthesize_lanes`] writes: n² entries, or the upper triangle
    /// packed (n(n + 1)/2). When every block of a batch is symmetric, the kernel reads only
    /// their upper triangles, forms half of Z and mirrors it, and takes (Y Bᵀ)_{O,:} as the
    /// transpose of (B Y)_{:,O}: half the memory traffic. Claiming it of a block that is not
    /// symmetric couples the mirror image of its upper triangle.
    pub fn symmetric(entries: SplitLanes<'a>) -> Self {
        Self {
            symmetric: true,
            ..Self::general(entries)
        }
    }

    /// The block's entries.
    #[inline(always)]
    pub fn entries(&self) -> SplitLanes<'a> {
        SplitLanes::new(self.re, self.im)
    }

    /// Whether the block was given as [`LaneBlock::symmetric`].
    pub fn is_symmetric(&self) -> bool {
        self.symmetric
    }
}

/// A component's required receptances on every line, gathered once into [`LaneBlock`]s (for
/// a position-invariant side coupled at many positions).
#[derive(Debug, Clone)]
pub struct LaneBlocks {
    pub(super) re: Vec<[f64; LANES]>,
    pub(super) im: Vec<[f64; LANES]>,
    pub(super) block: usize,
    pub(super) nlines: usize,
    pub(super) symmetric: bool,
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

impl CouplingPlan {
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
}
