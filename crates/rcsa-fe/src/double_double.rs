//! Double-double arithmetic for the reference's residuals r = b − A x: error-free sums and
//! products (Dekker's splitting, no FMA needed), so a residual keeps its digits when A x nearly
//! cancels b (the refinement in `refinement.rs` relies on it).

use rcsa_core::c64;

/// Double-double accumulator (error-free transformations with FMA), for residuals r = b − A x
/// that keep their digits when A x nearly cancels b.
#[derive(Clone, Copy, Default)]
pub(crate) struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    pub(crate) fn add(&mut self, v: f64) {
        let s = self.hi + v;
        let bb = s - self.hi;
        let err = (self.hi - (s - bb)) + (v - bb);
        self.hi = s;
        self.lo += err;
    }

    /// Adds a·b exactly (product and its rounding error).
    pub(crate) fn add_prod(&mut self, a: f64, b: f64) {
        let p = a * b;
        self.add(p);
        self.lo += product_error(a, b, p);
    }

    /// [`Dd::add_prod`] of factors split beforehand: the same bits.
    pub(crate) fn add_split_prod(&mut self, a: Halves, b: Halves) {
        let p = a.v * b.v;
        self.add(p);
        self.lo += a.product_error(b, p);
    }

    pub(crate) fn value(self) -> f64 {
        self.hi + self.lo
    }
}

/// The rounding error a·b − p of p = fl(a·b), by Dekker's splitting: plain multiplies and adds,
/// which stay inline and fast where `f64::mul_add` is a library call (this crate is compiled for
/// baseline x86-64, where it is many times slower). Exact unless the product nears underflow (below about 1e-290, where
/// the error no longer matters) or a factor nears overflow, where `mul_add` takes over.
pub(crate) fn product_error(a: f64, b: f64, p: f64) -> f64 {
    Halves::of(a).product_error(Halves::of(b), p)
}

/// A factor split for [`product_error`] once, where it enters many products: a sparse entry
/// meets every right-hand side, a solution entry every stored entry of its column.
#[derive(Clone, Copy)]
pub(crate) struct Halves {
    v: f64,
    hi: f64,
    lo: f64,
    /// |v| below the overflow guard, so Dekker's product is exact.
    exact: bool,
}

impl Halves {
    pub(crate) fn of(x: f64) -> Self {
        const SPLIT: f64 = 134_217_729.0; // 2^27 + 1
        const LARGE: f64 = 1e290;
        if x.abs() < LARGE {
            let c = SPLIT * x;
            let hi = c - (c - x);
            Self {
                v: x,
                hi,
                lo: x - hi,
                exact: true,
            }
        } else {
            Self {
                v: x,
                hi: 0.0,
                lo: 0.0,
                exact: false,
            }
        }
    }

    /// −v, split alike (the splitting commutes with negation).
    pub(crate) fn neg(self) -> Self {
        Self {
            v: -self.v,
            hi: -self.hi,
            lo: -self.lo,
            exact: self.exact,
        }
    }

    /// a·b − p for p = fl(a·b).
    pub(crate) fn product_error(self, b: Halves, p: f64) -> f64 {
        if self.exact && b.exact {
            ((self.hi * b.hi - p) + self.hi * b.lo + self.lo * b.hi) + self.lo * b.lo
        } else {
            self.v.mul_add(b.v, -p)
        }
    }
}

/// Accumulates −a·x (complex) into (re, im).
pub(crate) fn sub_cprod(re: &mut Dd, im: &mut Dd, a: c64, x: c64) {
    re.add_prod(-a.re, x.re);
    re.add_prod(a.im, x.im);
    im.add_prod(-a.re, x.im);
    im.add_prod(-a.im, x.re);
}

#[cfg(test)]
mod tests {
    use super::product_error;

    /// Dekker's splitting gives the exact rounding error of a product, the value a fused
    /// multiply–add computes, over magnitudes from 1e-140 to 1e140 and at the overflow guard.
    #[test]
    fn product_error_is_exact() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let a = (next() - 0.5) * 10f64.powf(280.0 * next() - 140.0);
            let b = (next() - 0.5) * 10f64.powf(280.0 * next() - 140.0);
            let p = a * b;
            assert_eq!(product_error(a, b, p), a.mul_add(b, -p), "{a:e} × {b:e}");
        }
        for (a, b) in [(3e300, 1e-10), (1.0 + f64::EPSILON, 1.0 - f64::EPSILON), (0.0, 5.0)] {
            let p = a * b;
            assert_eq!(product_error(a, b, p), a.mul_add(b, -p), "{a:e} × {b:e}");
        }
    }
}
