//! Batched small dense complex LU (threshold partial pivoting on the equilibrated matrix, see
//! [`PIVOT_THRESHOLD`]) with a Hager–Higham estimate of each system's reciprocal condition
//! number: the per-frequency interface solve.
//!
//! Interface systems are tiny (3–6 DOFs per pair, a few pairs) and solved once per frequency
//! line, thousands of times per position. Solved one at a time they are latency-bound scalar
//! complex arithmetic. Here [`LANES`]
//! lines of the same size are stored split into real and imaginary parts, lane-minor, so every
//! step of the elimination, the substitutions and the estimator is a vector operation across
//! lines. Pivoting stays per lane: the pivot search compares all lanes at once, and rows swap
//! whole when every lane picks the same pivot (neighbouring lines nearly always do), lane by
//! lane otherwise. Each lane gets exactly the factors and estimate the one-line algorithm would
//! give it.
//!
//! The elimination runs in Crout order (column k of L, then row k of U, each entry one dot
//! product over the finished factors), four entries at a time with their partial sums in
//! registers: the right-looking order loads and stores every trailing entry at every step, which
//! bound the kernel at two to three times its arithmetic. The substitutions work the same way,
//! four rows at a time. Copies of Uᵀ and Lᵀ make every one of these dot products run over
//! contiguous slices, so the loops carry no index arithmetic or bounds checks. For complex
//! symmetric systems, [`BatchLu::factor_symmetric`] takes each row of U from the column below
//! the diagonal until a lane exchanges rows, and reads only the upper triangle, so that callers
//! store each entry once (each entry is a cache line: the mirrored stores cost the 6-DOF
//! coupling benchmark about 3 %). Every entry's lanes sit on a cache line of their
//! own, so 512-bit accesses never split a line. The public entry points run under run-time
//! dispatch: AVX-512 or AVX2 with fused multiply–add where the CPU has them, the baseline
//! without FMA elsewhere (see the `simd` module). Results are bit-identical across vector
//! widths within the fused build and within the unfused one.

mod arith;
mod condition;
mod factor;
mod solve;
#[cfg(test)]
mod tests;

use crate::complex_lanes::{ComplexLanes, SplitLanesMut};
use crate::simd::{dispatch_fused, lanewise, lanewise2, lanewise3, mul_add, mul_sub, Lanes};
use arith::*;
use solve::{triangular, Sweep};

/// Number of systems factored together: one AVX-512 register of f64 (two AVX2 registers).
pub const LANES: usize = 8;

/// Entries whose dot products run together: 4 × 4 partial sums of 8 lanes fill 16 of
/// AVX-512's 32 registers and keep both FMA units busy through the 4-cycle FMA latency.
const TILE: usize = 4;

/// The pivot rule's threshold τ: column k's diagonal stays the pivot while its weighted
/// magnitude |z_kk| / √|a_kk| is at least τ times the column's largest, |z_ik| / √|a_ii|
/// (i ≥ k, a_ii the original diagonal of the row now at i); otherwise the largest is
/// exchanged in. This is threshold partial pivoting (τ = 0.1, UMFPACK's default pivot
/// tolerance) on the symmetrically equilibrated matrix D A D, d_i = 1 / √|a_ii|, whose
/// multipliers it bounds by 1/τ; no scaled matrix is formed, only the comparison is weighted.
///
/// Why not strict partial pivoting on A: an interface matrix mixes translations (m/N) with
/// rotations (rad/N·m), so the unweighted choice changed with the units, and in the 6-DOF
/// benchmark it exchanged rows in 47 % of the batches (41 % in the first two columns), which ends
/// [`BatchLu::factor_symmetric`]'s mirroring. Weighted, the choice does not depend on the DOFs'
/// units (a test scales them), and with the threshold 91 % of the batches keep their rows.
pub const PIVOT_THRESHOLD: f64 = 0.1;

const ZERO: Lanes = [0.0; LANES];

/// How [`BatchLu::factor`] estimates ‖A⁻¹‖ for the reciprocal condition number it returns.
///
/// Both are lower bounds on ‖A⁻¹‖ (each is the norm of a column of A⁻¹), so both reciprocal
/// estimates are at least the true reciprocal condition number, as LAPACK's are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConditionEstimate {
    /// Hager's (1984) iteration as Higham (1988) refined it, LAPACK's `dlacn2`: from the column
    /// of the smallest pivot, adjoint solves climb to a local maximum of ‖A⁻¹x‖ over the
    /// unit ball's vertices. Two to ten solves per batch (2.8 on the 6-DOF benchmark).
    #[default]
    HagerHigham,
    /// The iteration's first step only: the norm of A⁻¹'s column at the smallest pivot, one
    /// solve whose forward sweep mostly runs over zeros. Never larger than
    /// [`ConditionEstimate::HagerHigham`]'s, and equal to it wherever that converges at its
    /// first vertex (78 % of the 6-DOF benchmark's lines). For sweeps where the estimate only
    /// screens for singular interfaces: a near-singular interface has a tiny pivot, and its
    /// column of A⁻¹ is the large one. How far below the true norm it can fall is tested
    /// against exact inverses.
    FirstProbe,
}

/// One entry's lanes, on a 64-byte boundary (one cache line).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct Line(Lanes);

const ZERO_LINE: Line = Line(ZERO);

/// Factorisation buffers for [`LANES`] systems of one size, allocated once, reused per batch.
#[derive(Debug, Clone)]
pub struct BatchLu {
    n: usize,
    /// Row-major matrices (entry i·n + j), overwritten by L (unit lower) and U.
    re: Vec<Line>,
    im: Vec<Line>,
    /// Uᵀ (entry j·n + p = u_pj, p < j) and Lᵀ (entry j·n + i = l_ij, i > j), row-major: every
    /// dot product of the elimination and the substitutions then runs over two contiguous
    /// slices, which needs no index arithmetic or bounds check per term.
    ut_re: Vec<Line>,
    ut_im: Vec<Line>,
    lt_re: Vec<Line>,
    lt_im: Vec<Line>,
    /// Row permutation per lane: row i of lane l's factors is row `perm[i][l]` of its matrix.
    perm: Vec<[usize; LANES]>,
    /// Whether every lane has the same permutation (then gathers move whole lanes).
    perm_uniform: bool,
    /// Per lane: factored by [`BatchLu::factor_symmetric`] without a row exchange, so that
    /// A = L D Lᵀ with D the diagonal of U ([`BatchLu::ldlt_lanes`]).
    ldlt: [bool; LANES],
    /// Whether the strictly lower triangle holds the matrix's entries and Lᵀ holds L's
    /// columns. [`BatchLu::factor_symmetric`] needs neither until a lane exchanges rows: it
    /// reads the upper triangle only, so a caller need not store each entry twice, and a batch
    /// that keeps its rows solves its adjoint through L and U. Both are filled in at the first
    /// row exchange ([`BatchLu::fill_for_exchange`]).
    filled: bool,
    /// The adjoint solve's copy of x, for the lanes that take the other path.
    s_re: Vec<Line>,
    s_im: Vec<Line>,
    /// Pivot-search weight of each row, 1 / |a_ii| of the original row now at that position
    /// (moved with the rows): see [`PIVOT_THRESHOLD`].
    weight: Vec<Line>,
    /// Reciprocals of U's diagonal: divisions dominate tiny solves otherwise.
    inv_re: Vec<Line>,
    inv_im: Vec<Line>,
    /// How `factor` estimates ‖A⁻¹‖.
    estimate: ConditionEstimate,
    /// Estimator probe and scratch vectors.
    x_re: Vec<Line>,
    x_im: Vec<Line>,
    t_re: Vec<Line>,
    t_im: Vec<Line>,
}

impl BatchLu {
    /// Buffers for `n × n` systems.
    pub fn new(n: usize) -> Self {
        let v = || vec![ZERO_LINE; n];
        Self {
            n,
            re: vec![ZERO_LINE; n * n],
            im: vec![ZERO_LINE; n * n],
            ut_re: vec![ZERO_LINE; n * n],
            ut_im: vec![ZERO_LINE; n * n],
            lt_re: vec![ZERO_LINE; n * n],
            lt_im: vec![ZERO_LINE; n * n],
            perm: vec![[0; LANES]; n],
            perm_uniform: true,
            ldlt: [false; LANES],
            filled: true,
            s_re: v(),
            s_im: v(),
            weight: v(),
            inv_re: v(),
            inv_im: v(),
            estimate: ConditionEstimate::default(),
            x_re: v(),
            x_im: v(),
            t_re: v(),
            t_im: v(),
        }
    }

    /// The system size n.
    pub fn size(&self) -> usize {
        self.n
    }

    /// Chooses how later factorisations estimate ‖A⁻¹‖ (Hager–Higham unless set).
    pub fn set_condition_estimate(&mut self, estimate: ConditionEstimate) {
        self.estimate = estimate;
    }

    /// How factorisations estimate ‖A⁻¹‖.
    pub fn condition_estimate(&self) -> ConditionEstimate {
        self.estimate
    }

    /// Sets entry (i, j) of lane `lane`'s matrix (before [`BatchLu::factor`]).
    #[inline]
    pub fn set(&mut self, lane: usize, i: usize, j: usize, z: crate::c64) {
        self.re[i * self.n + j].0[lane] = z.re;
        self.im[i * self.n + j].0[lane] = z.im;
    }

    /// Sets entry (i, j) of every lane at once.
    pub fn set_lanes(&mut self, i: usize, j: usize, z: ComplexLanes) {
        self.re[i * self.n + j] = Line(z.re);
        self.im[i * self.n + j] = Line(z.im);
    }

    /// Makes lane `lane` the identity: unused lanes of a partial batch stay finite and cheap.
    pub fn set_identity(&mut self, lane: usize) {
        for i in 0..self.n {
            for j in 0..self.n {
                self.re[i * self.n + j].0[lane] = if i == j { 1.0 } else { 0.0 };
                self.im[i * self.n + j].0[lane] = 0.0;
            }
        }
    }
}
