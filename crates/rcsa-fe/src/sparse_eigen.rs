//! Lowest modes of large sparse models: block Lanczos on the shift-inverted pencil
//! Op = (K − σM)⁻¹ M with full M-reorthogonalisation, on faer's sparse Cholesky.
//!
//! Why this shape: the dense solver is O(n³) in time and O(n²) in memory, while machine substructures
//! need only their lowest modes. Op is self-adjoint in the M inner product and maps the lowest
//! eigenvalues λ to its largest ones ν = 1/(λ − σ), which Lanczos finds first. The shift σ is
//! slightly negative so that K − σM is positive definite even for free-free models, whose six
//! rigid-body modes at λ = 0 are a multiplicity-6 eigenvalue: the block size is 8 so a block
//! Krylov space captures such clusters (single-vector Lanczos cannot, in exact arithmetic).
//! Full reorthogonalisation (twice, classical Gram–Schmidt) keeps the basis M-orthonormal to
//! round-off, so no spurious copies appear and the Ritz residuals are trustworthy. There is no
//! restart: the basis grows until the wanted modes converge, which for FE spectra with this
//! shift takes a few times the number of wanted modes.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::matmul::sparse_dense_matmul;
use faer::sparse::SparseColMat;
use faer::{Accum, Mat, MatRef, Par, Side};

use crate::error::{FeError, Result};

/// Block size: at least the six rigid-body modes of a free model, plus two.
pub const BLOCK: usize = 8;

/// Which of the lowest modes to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LowestModes {
    /// The lowest `n` modes (rigid-body modes included).
    Count(usize),
    /// Every mode with ω ≤ this value (rad/s).
    UpToOmega(f64),
}

/// Relative Ritz residual ‖Op φ − ν φ‖_M / ν at which a mode counts as converged. Eigenvalue
/// errors go as the residual squared, eigenvector errors as the residual over the gap.
const TOLERANCE: f64 = 1e-11;

/// Shift as a fraction of the largest diagonal ratio K_ii/M_ii (a lower bound of λ_max): small
/// enough to keep the lowest modes far apart in ν, large enough to keep K − σM well conditioned.
pub(crate) const SHIFT_FRACTION: f64 = 1e-9;

/// Lowest eigenpairs of K φ = λ M φ (K symmetric positive semi-definite, M symmetric positive
/// definite, both sparse and square): eigenvalues ascending and M-orthonormal eigenvectors
/// (columns). Also returns max K_ii/M_ii, the scale rigid-body tolerances refer to.
pub fn lowest_eigenpairs(
    name: &str,
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    want: LowestModes,
) -> Result<(Vec<f64>, Mat<f64>, f64)> {
    let fail = |reason: String| FeError::SolveFailed {
        model: name.into(),
        reason,
    };
    let n = k.nrows();
    let mut scale = 0.0f64;
    for i in 0..n {
        let mi = diagonal(m, i);
        if !(mi > 0.0) {
            return Err(FeError::MassNotPositiveDefinite {
                model: name.into(),
                near: format!("free DOF index {i}"),
            });
        }
        scale = scale.max(diagonal(k, i) / mi);
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(fail("stiffness matrix has no positive diagonal entry".into()));
    }
    let sigma = -SHIFT_FRACTION * scale;
    let shifted = shifted_matrix(k, m, sigma).map_err(|e| fail(format!("building K − σM: {e}")))?;
    let llt = shifted
        .sp_cholesky(Side::Lower)
        .map_err(|e| fail(format!("K − σM is not positive definite ({e:?}): is K indefinite?")))?;
    if n <= DENSE_BELOW {
        return dense_lowest(name, k, m, want, scale);
    }
    let b = BLOCK;
    let wanted_at_least = match want {
        LowestModes::Count(c) => c.min(n),
        LowestModes::UpToOmega(_) => 1,
    };
    // The basis may grow to MAX_BASIS vectors, always leaving room for one more block within n
    // (its R gives the residuals); buffers start at a few times the wanted modes and double.
    let max_dim = (((n - b) / b) * b).min(MAX_BASIS);
    let mut capacity = (3 * wanted_at_least + 12 * b)
        .div_ceil(b)
        .saturating_mul(b)
        .min(max_dim);
    let mut v = Mat::<f64>::zeros(n, capacity + b);
    let mut mv = Mat::<f64>::zeros(n, capacity + b);
    // h holds Op V = V H: column block j of H is the projection of Op V_j on the basis.
    let mut h = Mat::<f64>::zeros(capacity + b, capacity);
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut w = Mat::<f64>::from_fn(n, b, |_, _| lcg(&mut seed));
    if orthonormalise_block(m, &mut v, &mut mv, 0, &mut w, &mut seed).is_none() {
        return Err(fail("could not start the Krylov basis".into()));
    }
    let mut dim = b;
    let mut next_check = (wanted_at_least + 2 * b).min(max_dim);
    loop {
        if dim + b > capacity + b {
            capacity = (2 * capacity).min(max_dim);
            v.resize_with(n, capacity + b, |_, _| 0.0);
            mv.resize_with(n, capacity + b, |_, _| 0.0);
            h.resize_with(capacity + b, capacity, |_, _| 0.0);
        }
        let j0 = dim - b;
        // W = (K − σM)⁻¹ M V_j, orthogonalised twice against the basis.
        let mut w = mv.as_ref().subcols(j0, b).to_owned();
        llt.solve_in_place(w.as_mut());
        for _pass in 0..2 {
            let c = mv.as_ref().subcols(0, dim).transpose() * &w;
            w -= v.as_ref().subcols(0, dim) * &c;
            let mut hc = h.as_mut().submatrix_mut(0, j0, dim, b);
            hc += &c;
        }
        let r = orthonormalise_block(m, &mut v, &mut mv, dim, &mut w, &mut seed)
            .ok_or_else(|| fail(format!("Krylov basis lost orthogonality at {dim} vectors")))?;
        h.as_mut().submatrix_mut(dim, j0, b, b).copy_from(&r);
        if dim >= next_check || dim >= max_dim {
            let res = ritz(h.as_ref(), dim, b, r.as_ref());
            if let Some(pick) = converged(&res, want, sigma) {
                let s = Mat::<f64>::from_fn(dim, pick, |i, c| res.vectors[(i, c)]);
                let phi = v.as_ref().subcols(0, dim) * &s;
                return Ok(rayleigh_sorted(k, m, phi, scale));
            }
            if dim >= max_dim {
                let done = (0..dim).take_while(|&c| res.converged(c)).count();
                return Err(fail(format!(
                    "sparse eigensolver: only the lowest {done} modes converged in a basis of {dim} vectors \
                     ({want:?} requested); ask for fewer modes or a lower frequency"
                )));
            }
            next_check = (dim + (dim / 4).max(2 * b)).min(max_dim);
        }
        dim += b;
    }
}

/// Largest Krylov basis: 1 500 vectors of a 20 000-DOF model are 480 MB with M V; a request
/// needing more is better split (fewer modes) than solved slowly.
const MAX_BASIS: usize = 1500;

/// Below this many DOFs the dense solver is both fast and exact enough.
const DENSE_BELOW: usize = 400;

/// Small models: dense solve, then the same selection.
fn dense_lowest(
    name: &str,
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    want: LowestModes,
    scale: f64,
) -> Result<(Vec<f64>, Mat<f64>, f64)> {
    let (lambda, psi) = crate::eigen::generalized_eigen(name, &k.to_dense(), &m.to_dense())?;
    let keep = match want {
        LowestModes::Count(c) => c.min(lambda.len()),
        LowestModes::UpToOmega(w) => lambda.iter().take_while(|&&l| l <= w * w).count(),
    };
    Ok((lambda[..keep].to_vec(), psi.subcols(0, keep).to_owned(), scale))
}

/// A_ii of a sparse matrix (duplicates summed).
pub(crate) fn diagonal(a: &SparseColMat<usize, f64>, i: usize) -> f64 {
    let a = a.as_ref();
    a.row_idx_of_col_raw(i)
        .iter()
        .zip(a.val_of_col(i))
        .filter(|(&r, _)| r == i)
        .map(|(_, &v)| v)
        .sum()
}

/// K − σM as one sparse matrix.
pub(crate) fn shifted_matrix(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    sigma: f64,
) -> std::result::Result<SparseColMat<usize, f64>, String> {
    use faer::sparse::Triplet;
    let mut t = Vec::with_capacity(k.compute_nnz() + m.compute_nnz());
    for (a, f) in [(k, 1.0), (m, -sigma)] {
        let a = a.as_ref();
        for c in 0..a.ncols() {
            for (&r, &val) in a.row_idx_of_col_raw(c).iter().zip(a.val_of_col(c)) {
                t.push(Triplet::new(r, c, f * val));
            }
        }
    }
    SparseColMat::try_new_from_triplets(k.nrows(), k.ncols(), &t).map_err(|e| format!("{e:?}"))
}

/// M-orthonormalises the columns of `w` against each other (the caller has already
/// orthogonalised them against the basis) and stores them as basis columns `dim..dim + b`,
/// with M times them in `mv`. Returns R with W = Q R. A column that vanishes (the Krylov space
/// became invariant) is replaced by a fresh random direction, with a zero row in R.
fn orthonormalise_block(
    m: &SparseColMat<usize, f64>,
    v: &mut Mat<f64>,
    mv: &mut Mat<f64>,
    dim: usize,
    w: &mut Mat<f64>,
    seed: &mut u64,
) -> Option<Mat<f64>> {
    let (n, b) = (w.nrows(), w.ncols());
    let mut r = Mat::<f64>::zeros(b, b);
    let mut mcol = Mat::<f64>::zeros(n, 1);
    for q in 0..b {
        let before = m_norm(m, w.as_ref().subcols(q, 1), &mut mcol);
        let mut fresh = false;
        for attempt in 0..3 {
            for _pass in 0..2 {
                // Against the earlier columns of this block, then (for a random replacement)
                // against the whole basis.
                for p in 0..q {
                    let c = dot(mv.as_ref().subcols(dim + p, 1), w.as_ref().subcols(q, 1));
                    if !fresh {
                        r[(p, q)] += c;
                    }
                    let vp = v.as_ref().subcols(dim + p, 1).to_owned();
                    let mut wq = w.as_mut().subcols_mut(q, 1);
                    wq -= c * &vp;
                }
                if fresh {
                    let c = mv.as_ref().subcols(0, dim).transpose() * w.as_ref().subcols(q, 1);
                    let mut wq = w.as_mut().subcols_mut(q, 1);
                    wq -= v.as_ref().subcols(0, dim) * &c;
                }
            }
            let norm = m_norm(m, w.as_ref().subcols(q, 1), &mut mcol);
            if norm > 1e-10 * before.max(f64::MIN_POSITIVE) && norm.is_finite() {
                if !fresh {
                    r[(q, q)] = norm;
                }
                let inv = 1.0 / norm;
                for i in 0..n {
                    v[(i, dim + q)] = w[(i, q)] * inv;
                    mv[(i, dim + q)] = mcol[(i, 0)] * inv;
                }
                break;
            }
            if attempt == 2 {
                return None;
            }
            // Invariant subspace: continue with a random direction (zero coupling in R).
            fresh = true;
            for i in 0..n {
                w[(i, q)] = lcg(seed);
            }
        }
    }
    Some(r)
}

/// ‖x‖_M, leaving M x in `mx`.
fn m_norm(m: &SparseColMat<usize, f64>, x: MatRef<'_, f64>, mx: &mut Mat<f64>) -> f64 {
    sparse_dense_matmul(mx.as_mut(), Accum::Replace, m.as_ref(), x, 1.0, Par::Seq);
    dot(x, mx.as_ref()).max(0.0).sqrt()
}

fn dot(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    (0..a.nrows()).map(|i| a[(i, 0)] * b[(i, 0)]).sum()
}

/// Ritz values (descending ν), vectors and residual norms of the basis' first `dim` vectors.
struct Ritz {
    nu: Vec<f64>,
    vectors: Mat<f64>,
    residual: Vec<f64>,
}

impl Ritz {
    fn converged(&self, c: usize) -> bool {
        self.nu[c] > 0.0 && self.residual[c] <= TOLERANCE * self.nu[c]
    }
}

fn ritz(h: MatRef<'_, f64>, dim: usize, b: usize, r: MatRef<'_, f64>) -> Ritz {
    let t = Mat::<f64>::from_fn(dim, dim, |i, j| 0.5 * (h[(i, j)] + h[(j, i)]));
    let (vals, vecs) = crate::eigen::symmetric_eigen(&t);
    // Descending ν = ascending λ.
    let order: Vec<usize> = (0..dim).rev().collect();
    let nu: Vec<f64> = order.iter().map(|&i| vals[i]).collect();
    let vectors = Mat::<f64>::from_fn(dim, dim, |i, c| vecs[(i, order[c])]);
    // Op V s − ν V s = V_next R s_last: its M-norm is ‖R s_last‖ (V_next is M-orthonormal).
    let residual = (0..dim)
        .map(|c| {
            (0..b)
                .map(|p| {
                    (0..b)
                        .map(|q| r[(p, q)] * vectors[(dim - b + q, c)])
                        .sum::<f64>()
                        .powi(2)
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    Ritz { nu, vectors, residual }
}

/// The number of leading Ritz pairs to return if all wanted ones have converged.
fn converged(res: &Ritz, want: LowestModes, sigma: f64) -> Option<usize> {
    match want {
        LowestModes::Count(n) => {
            let n = n.min(res.nu.len());
            (0..n).all(|c| res.converged(c)).then_some(n)
        }
        LowestModes::UpToOmega(w) => {
            let cut = w * w;
            // All pairs up to the cut converged, and the first one above it too, so no mode
            // below the cut can still be hiding behind an unconverged Ritz value.
            for c in 0..res.nu.len() {
                if !res.converged(c) {
                    return None;
                }
                if sigma + 1.0 / res.nu[c] > cut {
                    return Some(c);
                }
            }
            None
        }
    }
}

/// Eigenvalues as Rayleigh quotients of the original pencil (more accurate than σ + 1/ν),
/// M-normalised vectors, sorted ascending.
fn rayleigh_sorted(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    mut phi: Mat<f64>,
    scale: f64,
) -> (Vec<f64>, Mat<f64>, f64) {
    let (n, nm) = (phi.nrows(), phi.ncols());
    let mut kphi = Mat::<f64>::zeros(n, nm);
    let mut mphi = Mat::<f64>::zeros(n, nm);
    sparse_dense_matmul(kphi.as_mut(), Accum::Replace, k.as_ref(), phi.as_ref(), 1.0, Par::Seq);
    sparse_dense_matmul(mphi.as_mut(), Accum::Replace, m.as_ref(), phi.as_ref(), 1.0, Par::Seq);
    let mut pairs: Vec<(f64, usize)> = (0..nm)
        .map(|c| {
            let num: f64 = (0..n).map(|i| phi[(i, c)] * kphi[(i, c)]).sum();
            let den: f64 = (0..n).map(|i| phi[(i, c)] * mphi[(i, c)]).sum();
            (num / den, c)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    for c in 0..nm {
        let den: f64 = (0..n).map(|i| phi[(i, c)] * mphi[(i, c)]).sum();
        let s = 1.0 / den.sqrt();
        for i in 0..n {
            phi[(i, c)] *= s;
        }
    }
    let lambda = pairs.iter().map(|p| p.0).collect();
    let sorted = Mat::<f64>::from_fn(n, nm, |i, c| phi[(i, pairs[c].1)]);
    (lambda, sorted, scale)
}

/// Deterministic pseudo-random numbers in [−1, 1): the start block must not depend on the run.
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}
