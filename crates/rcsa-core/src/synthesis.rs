//! Batched receptance synthesis: all frequency lines of Y = Φ_S diag(h(ω)) Φ_Sᵀ as one real GEMM
//! per chunk of lines, `[φ_ir φ_jr]_(ij),r × [Re h_r(ω), Im h_r(ω)]_r,ω`.
//!
//! Splitting the complex modal factors into real and imaginary columns halves the flops of a
//! complex GEMM (the shapes are real), and treating the (i, j) pairs as rows lets one GEMM serve
//! every frequency line at once instead of many tiny products.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

use crate::c64;
use crate::error::Result;
use crate::grid::FrequencyGrid;
use crate::modal::ModalModel;

/// Frequency lines per GEMM chunk: bounds the workspace at `pairs × 2·CHUNK` doubles.
const CHUNK: usize = 512;

/// Modal factors h_r(ω) / m_r of one modal model on one grid, laid out `nmodes × 2·nlines`
/// (real and imaginary parts interleaved per line). Depends only on natural frequencies,
/// damping and modal masses, so it is reused whenever only mode shapes change (re-projected
/// track patches at a new position).
#[derive(Debug, Clone)]
pub struct ModalFactors {
    h: Mat<f64>,
    nlines: usize,
}

/// Reusable buffers for [`ModalFactors::synthesize_symmetric`]; allocate once per sweep.
#[derive(Debug, Clone)]
pub struct SynthesisWorkspace {
    products: Mat<f64>,
    result: Mat<f64>,
    pairs: Vec<(usize, usize)>,
}

impl Default for SynthesisWorkspace {
    fn default() -> Self {
        Self {
            products: Mat::zeros(0, 0),
            result: Mat::zeros(0, 0),
            pairs: Vec::new(),
        }
    }
}

impl ModalFactors {
    /// Computes the factors; fails if the grid holds 0 Hz and the model has rigid-body modes.
    pub fn new(model: &ModalModel, grid: &FrequencyGrid) -> Result<Self> {
        model.check_grid(grid)?;
        let (w, z, m) = (model.omega(), model.zeta(), model.modal_mass());
        let nl = grid.len();
        let h = Mat::from_fn(w.len(), 2 * nl, |r, c| {
            let om = grid.omega(c / 2);
            let den = c64::new(w[r] * w[r] - om * om, 2.0 * z[r] * om * w[r]) * m[r];
            let hr = den.inv();
            if c % 2 == 0 {
                hr.re
            } else {
                hr.im
            }
        });
        Ok(Self { h, nlines: nl })
    }

    /// Number of modes.
    pub fn nmodes(&self) -> usize {
        self.h.nrows()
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
        let n = shapes.nrows();
        let m = self.nmodes();
        assert_eq!(shapes.ncols(), m, "mode count of shapes and factors differ");
        assert_eq!(out.len(), self.nlines * n * n, "output buffer size");
        ws.pairs.clear();
        for i in 0..n {
            for j in i..n {
                ws.pairs.push((i, j));
            }
        }
        let np = ws.pairs.len();
        if ws.products.nrows() != np || ws.products.ncols() != m {
            ws.products = Mat::zeros(np, m);
        }
        for (p, &(i, j)) in ws.pairs.iter().enumerate() {
            for r in 0..m {
                ws.products[(p, r)] = shapes[(i, r)] * shapes[(j, r)];
            }
        }
        let block = n * n;
        let mut start = 0;
        while start < self.nlines {
            let len = CHUNK.min(self.nlines - start);
            if ws.result.nrows() != np || ws.result.ncols() < 2 * len {
                ws.result = Mat::zeros(np, 2 * CHUNK.min(self.nlines));
            }
            let mut dst = ws.result.as_mut().subcols_mut(0, 2 * len);
            matmul(
                dst.as_mut(),
                Accum::Replace,
                ws.products.as_ref(),
                self.h.as_ref().subcols(2 * start, 2 * len),
                1.0,
                Par::Seq,
            );
            for (p, &(i, j)) in ws.pairs.iter().enumerate() {
                let res = residual.map_or(0.0, |r| r[(i, j)]);
                for l in 0..len {
                    let v = c64::new(dst[(p, 2 * l)] + res, dst[(p, 2 * l + 1)]);
                    let base = (start + l) * block;
                    out[base + i * n + j] = v;
                    out[base + j * n + i] = v;
                }
            }
            start += len;
        }
    }
}
