//! Iterative refinement that returns the best solution it has the residual of.
//!
//! x ← x + A⁻¹r with r = b − A x in extra precision, as LAPACK's `zgerfs` does: corrections go
//! on while each at least halves the residual's largest entry, up to a fixed count, and a
//! correction that does not lower it is discarded. So the residual reported is the residual of
//! the solution returned, which is what a convergence check must look at; a correction that
//! made things worse (an approximate inverse that is not a contraction) never reaches the
//! caller.

use faer::{Mat, MatRef};
use rcsa_core::c64;

/// At most this many corrections: with an accurate factorization one brings the residual to
/// round-off; the Woodbury solve near a resonance of its undamped part may need a second.
pub(crate) const MAX_CORRECTIONS: usize = 3;

/// A refined solution and its residual's largest entry (modulus; NaN if the residual has one).
pub(crate) struct Refined {
    pub x: Mat<c64>,
    pub residual: f64,
}

/// Refines `x0` (an approximate solution of A x = b) with `solve` (an approximate A⁻¹) and
/// `residual` (b − A x, computed more accurately than `solve`).
pub(crate) fn refine(
    x0: Mat<c64>,
    solve: impl Fn(MatRef<'_, c64>) -> Mat<c64>,
    residual: impl Fn(&Mat<c64>) -> Mat<c64>,
) -> Refined {
    let mut x = x0;
    let mut r = residual(&x);
    let mut rnorm = largest_modulus(&r);
    for _ in 0..MAX_CORRECTIONS {
        if rnorm == 0.0 {
            break;
        }
        let candidate = &x + solve(r.as_ref());
        let rc = residual(&candidate);
        let rcnorm = largest_modulus(&rc);
        // `!(<)` also discards a candidate whose residual is NaN.
        if !(rcnorm < rnorm) {
            break;
        }
        let halved = rcnorm <= 0.5 * rnorm;
        (x, r, rnorm) = (candidate, rc, rcnorm);
        if !halved {
            break;
        }
    }
    Refined { x, residual: rnorm }
}

/// The largest |r_ij|, NaN if any entry is NaN (faer's `norm_max` passes over NaN entries,
/// which would let a NaN correction look like convergence).
fn largest_modulus(r: &Mat<c64>) -> f64 {
    let mut m = 0.0f64;
    for c in r.col_iter() {
        for z in c.iter() {
            let v = z.norm();
            if v.is_nan() {
                return f64::NAN;
            }
            m = m.max(v);
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use faer::linalg::solvers::Solve;

    use super::*;

    /// A x = b for a 3 × 3 complex A, solved with an approximate inverse (I − sP) A⁻¹, P the
    /// projector onto (1, −1, 1). The first residual lies in the range of A P A⁻¹, so each
    /// correction multiplies the residual by exactly s (up to rounding).
    struct Case {
        a: Mat<c64>,
        b: Mat<c64>,
        exact: Mat<c64>,
        lu: faer::linalg::solvers::PartialPivLu<c64>,
        sp: Mat<c64>,
    }

    impl Case {
        fn new(s: f64) -> Self {
            let a = Mat::<c64>::from_fn(3, 3, |i, j| {
                c64::new(
                    if i == j { 4.0 } else { 1.0 / (1.0 + (i + 2 * j) as f64) },
                    0.3 * (i as f64 - j as f64),
                )
            });
            let b = Mat::<c64>::from_fn(3, 2, |i, j| c64::new(1.0 + i as f64, j as f64 - 0.5));
            let lu = a.partial_piv_lu();
            let exact = lu.solve(&b);
            let sp = Mat::<c64>::from_fn(3, 3, |i, j| c64::new(if (i + j) % 2 == 0 { s } else { -s } / 3.0, 0.0));
            Self { a, b, exact, lu, sp }
        }

        fn approx(&self, r: MatRef<'_, c64>) -> Mat<c64> {
            let y = self.lu.solve(r);
            &y - &self.sp * &y
        }

        fn residual(&self, x: &Mat<c64>) -> Mat<c64> {
            &self.b - &self.a * x
        }
    }

    /// Refines from the approximate solution; also returns the first residual and the solves.
    fn run(s: f64) -> (Refined, Mat<c64>, Mat<c64>, usize) {
        let case = Case::new(s);
        let calls = std::cell::Cell::new(0);
        let solve = |r: MatRef<'_, c64>| {
            calls.set(calls.get() + 1);
            case.approx(r)
        };
        let x0 = solve(case.b.as_ref());
        let refined = refine(x0.clone(), solve, |x| case.residual(x));
        (refined, case.exact.clone(), case.residual(&x0), calls.get())
    }

    /// A contraction by 0.1: every correction gains a digit, so all three are taken and the
    /// reported residual is that of the returned x.
    #[test]
    fn corrections_go_on_while_they_halve_the_residual() {
        let (refined, exact, r0, calls) = run(0.1);
        assert_eq!(calls, 1 + MAX_CORRECTIONS);
        let e = (&refined.x - &exact).norm_max() / exact.norm_max();
        assert!(e < 2e-4, "{e:e}");
        assert!(
            refined.residual < 1.1e-3 * largest_modulus(&r0),
            "{:e}",
            refined.residual
        );
    }

    /// A contraction by 0.7 lowers the residual without halving it: one correction is kept and
    /// refinement stops.
    #[test]
    fn a_correction_that_does_not_halve_the_residual_is_the_last() {
        let (refined, _, r0, calls) = run(0.7);
        assert_eq!(calls, 2);
        assert!(refined.residual < largest_modulus(&r0) && refined.residual > 0.5 * largest_modulus(&r0));
    }

    /// An approximate inverse that amplifies the error (factor 3): the correction raises the
    /// residual, is discarded, and the first solution is returned with its own residual.
    #[test]
    fn a_correction_that_raises_the_residual_is_discarded() {
        let case = Case::new(3.0);
        let x0 = case.approx(case.b.as_ref());
        let refined = refine(x0.clone(), |r| case.approx(r), |x| case.residual(x));
        assert_eq!(refined.x, x0);
        assert_eq!(refined.residual, largest_modulus(&case.residual(&x0)));
    }

    /// An exact solve: the residual is round-off after one correction at most, and NaN never
    /// replaces a finite solution.
    #[test]
    fn exact_solves_stop_at_round_off_and_nan_is_never_kept() {
        let (refined, exact, _, _) = run(0.0);
        assert!((&refined.x - &exact).norm_max() <= 1e-15 * exact.norm_max());
        // A solve that returns NaN in one entry: faer's `norm_max` would pass over it.
        let case = Case::new(0.0);
        let x0 = case.approx(case.b.as_ref()) + Mat::<c64>::from_fn(3, 2, |_, _| c64::new(1e-3, 0.0));
        let nan = refine(
            x0.clone(),
            |r| {
                let mut y = case.approx(r);
                y[(1, 0)] = c64::new(f64::NAN, 0.0);
                y
            },
            |x| case.residual(x),
        );
        assert_eq!(nan.x, x0);
        assert!(nan.residual.is_finite());
    }
}
