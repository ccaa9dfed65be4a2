//! Complex values of a batch of [`LANES`] lines, lane-minor: the unit the lane kernels
//! ([`crate::batch_lu`], the coupling kernel, [`crate::ModalFactors::synthesize_lanes`]) read
//! and write. One entry holds its value on every line of the batch, real and imaginary parts
//! apart, so that arithmetic vectorises across lines; many entries are stored as two slices
//! ([`SplitLanes`], [`SplitLanesMut`]), the layout the kernels stream.

use std::ops::{Add, Mul, Neg, Range, Sub};

use crate::batch_lu::LANES;
use crate::c64;

/// One complex entry on each of the [`LANES`] lines of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComplexLanes {
    /// Real parts, one per line.
    pub re: [f64; LANES],
    /// Imaginary parts, one per line.
    pub im: [f64; LANES],
}

impl ComplexLanes {
    /// Zero on every line.
    pub const ZERO: Self = Self {
        re: [0.0; LANES],
        im: [0.0; LANES],
    };

    /// `z` on every line.
    #[inline(always)]
    pub fn splat(z: c64) -> Self {
        Self {
            re: [z.re; LANES],
            im: [z.im; LANES],
        }
    }

    /// self + a · b on every line, each part summed from the left: (self.re + a.re b.re) −
    /// a.im b.im and (self.im + a.re b.im) + a.im b.re, the order the coupling kernel's sums
    /// keep.
    #[inline(always)]
    pub fn plus_product(self, a: Self, b: Self) -> Self {
        Self {
            re: std::array::from_fn(|l| self.re[l] + a.re[l] * b.re[l] - a.im[l] * b.im[l]),
            im: std::array::from_fn(|l| self.im[l] + a.re[l] * b.im[l] + a.im[l] * b.re[l]),
        }
    }

    /// The value on line `l` of the batch.
    ///
    /// # Panics
    /// If `l ≥ LANES`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> c64 {
        c64::new(self.re[l], self.im[l])
    }
}

impl Add for ComplexLanes {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Self {
            re: std::array::from_fn(|l| self.re[l] + b.re[l]),
            im: std::array::from_fn(|l| self.im[l] + b.im[l]),
        }
    }
}

impl Sub for ComplexLanes {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Self {
            re: std::array::from_fn(|l| self.re[l] - b.re[l]),
            im: std::array::from_fn(|l| self.im[l] - b.im[l]),
        }
    }
}

impl Neg for ComplexLanes {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            re: self.re.map(|v| -v),
            im: self.im.map(|v| -v),
        }
    }
}

impl Mul for ComplexLanes {
    type Output = Self;
    /// The complex product on every line: the same bits as `b * a`, since each part is one
    /// operation on two rounded products (no fused multiply-add).
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Self {
            re: std::array::from_fn(|l| self.re[l] * b.re[l] - self.im[l] * b.im[l]),
            im: std::array::from_fn(|l| self.re[l] * b.im[l] + self.im[l] * b.re[l]),
        }
    }
}

impl Mul<f64> for ComplexLanes {
    type Output = Self;
    #[inline(always)]
    fn mul(self, a: f64) -> Self {
        Self {
            re: self.re.map(|v| v * a),
            im: self.im.map(|v| v * a),
        }
    }
}

/// Entries of a batch as two slices of equal length, real parts and imaginary parts.
#[derive(Debug, Clone, Copy)]
pub struct SplitLanes<'a> {
    re: &'a [[f64; LANES]],
    im: &'a [[f64; LANES]],
}

impl<'a> SplitLanes<'a> {
    /// The entries whose parts are `re[k]`, `im[k]`.
    ///
    /// # Panics
    /// If `re` and `im` differ in length (a programming error).
    #[inline(always)]
    pub fn new(re: &'a [[f64; LANES]], im: &'a [[f64; LANES]]) -> Self {
        assert_eq!(re.len(), im.len(), "as many imaginary parts as real ones");
        Self { re, im }
    }

    /// Number of entries.
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.re.len()
    }

    /// Whether there is no entry.
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.re.is_empty()
    }

    /// Entry `k`.
    ///
    /// # Panics
    /// If `k ≥ len()`.
    #[inline(always)]
    pub fn get(&self, k: usize) -> ComplexLanes {
        ComplexLanes {
            re: self.re[k],
            im: self.im[k],
        }
    }

    /// Entries `range`.
    ///
    /// # Panics
    /// If the range leaves the entries.
    #[inline(always)]
    pub fn slice(&self, range: Range<usize>) -> Self {
        Self {
            re: &self.re[range.clone()],
            im: &self.im[range],
        }
    }

    /// The real parts.
    #[inline(always)]
    pub fn re(&self) -> &'a [[f64; LANES]] {
        self.re
    }

    /// The imaginary parts.
    #[inline(always)]
    pub fn im(&self) -> &'a [[f64; LANES]] {
        self.im
    }
}

/// Entries of a batch to write, as two slices of equal length.
#[derive(Debug)]
pub struct SplitLanesMut<'a> {
    re: &'a mut [[f64; LANES]],
    im: &'a mut [[f64; LANES]],
}

impl<'a> SplitLanesMut<'a> {
    /// The entries whose parts are `re[k]`, `im[k]`.
    ///
    /// # Panics
    /// If `re` and `im` differ in length (a programming error).
    #[inline(always)]
    pub fn new(re: &'a mut [[f64; LANES]], im: &'a mut [[f64; LANES]]) -> Self {
        assert_eq!(re.len(), im.len(), "as many imaginary parts as real ones");
        Self { re, im }
    }

    /// Sets entry `k`.
    ///
    /// # Panics
    /// If `k` is past the entries.
    #[inline(always)]
    pub fn set(&mut self, k: usize, z: ComplexLanes) {
        self.re[k] = z.re;
        self.im[k] = z.im;
    }

    /// The entries for reading (their number, entry `k`).
    #[inline(always)]
    pub fn as_ref(&self) -> SplitLanes<'_> {
        SplitLanes {
            re: self.re,
            im: self.im,
        }
    }

    /// The two slices, for kernels that stream them apart.
    #[inline(always)]
    pub fn parts(&mut self) -> (&mut [[f64; LANES]], &mut [[f64; LANES]]) {
        (self.re, self.im)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_complex_arithmetic_on_every_line() {
        let a = ComplexLanes {
            re: std::array::from_fn(|l| 1.0 + l as f64),
            im: std::array::from_fn(|l| 0.5 - l as f64),
        };
        let b = ComplexLanes {
            re: std::array::from_fn(|l| -2.0 + 0.25 * l as f64),
            im: std::array::from_fn(|l| 3.0 + 0.125 * l as f64),
        };
        for l in 0..LANES {
            let (x, y) = (a.lane(l), b.lane(l));
            assert_eq!((a + b).lane(l), x + y);
            assert_eq!((a - b).lane(l), x - y);
            assert_eq!((-a).lane(l), -x);
            assert_eq!((a * b).lane(l), x * y);
            assert_eq!((a * 1.5).lane(l), x * 1.5);
        }
        assert_eq!(a * b, b * a, "the product is the same bits either way round");
        let c = ComplexLanes::splat(c64::new(0.25, -4.0));
        for l in 0..LANES {
            let (x, y, z) = (c.lane(l), a.lane(l), b.lane(l));
            let re = x.re + y.re * z.re - y.im * z.im;
            let im = x.im + y.re * z.im + y.im * z.re;
            assert_eq!(c.plus_product(a, b).lane(l), c64::new(re, im));
        }
        assert_eq!(
            ComplexLanes::splat(c64::new(2.0, -1.0)).lane(LANES - 1),
            c64::new(2.0, -1.0)
        );
    }

    #[test]
    fn views_read_and_write_entries_by_index() {
        let (mut re, mut im) = (vec![[0.0; LANES]; 3], vec![[0.0; LANES]; 3]);
        let mut out = SplitLanesMut::new(&mut re, &mut im);
        out.set(1, ComplexLanes::splat(c64::new(1.0, 2.0)));
        assert_eq!(out.as_ref().get(1), ComplexLanes::splat(c64::new(1.0, 2.0)));
        assert_eq!(out.as_ref().slice(1..3).get(0), out.as_ref().get(1));
        assert_eq!(out.as_ref().len(), 3);
        let view = SplitLanes::new(&re, &im);
        assert_eq!(view.get(1).lane(0), c64::new(1.0, 2.0));
        assert_eq!(view.get(2), ComplexLanes::ZERO);
    }

    #[test]
    #[should_panic(expected = "as many imaginary parts")]
    fn unequal_parts_are_refused() {
        let (re, im) = (vec![[0.0; LANES]; 2], vec![[0.0; LANES]; 3]);
        let _ = SplitLanes::new(&re, &im);
    }
}
