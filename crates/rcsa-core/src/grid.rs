//! Frequency grids: the lines, in Hz, at which receptances are evaluated.

use crate::error::{CoreError, Result};

/// A strictly increasing set of non-negative, finite frequency lines in Hz.
///
/// Kernels work in rad/s; [`FrequencyGrid::omega`] converts.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyGrid {
    hz: Vec<f64>,
}

impl FrequencyGrid {
    /// A grid from explicit lines in Hz. Rejects empty, unsorted, repeated, negative and
    /// non-finite lines.
    pub fn from_hz(hz: Vec<f64>) -> Result<Self> {
        if hz.is_empty() {
            return Err(CoreError::InvalidGrid {
                reason: "no frequency lines".into(),
            });
        }
        for (i, &f) in hz.iter().enumerate() {
            if !f.is_finite() {
                return Err(CoreError::InvalidGrid {
                    reason: format!("line {i} is not finite ({f})"),
                });
            }
            if f < 0.0 {
                return Err(CoreError::InvalidGrid {
                    reason: format!("line {i} is negative ({f} Hz)"),
                });
            }
            if i > 0 && f <= hz[i - 1] {
                return Err(CoreError::InvalidGrid {
                    reason: format!(
                        "lines must increase strictly: line {i} ({f} Hz) follows {} Hz",
                        hz[i - 1]
                    ),
                });
            }
        }
        Ok(Self { hz })
    }

    /// `n` equally spaced lines from `start_hz` to `stop_hz` inclusive.
    pub fn linear(start_hz: f64, stop_hz: f64, n: usize) -> Result<Self> {
        Self::check_range(start_hz, stop_hz, n)?;
        if n == 1 {
            return Self::from_hz(vec![start_hz]);
        }
        let step = (stop_hz - start_hz) / (n - 1) as f64;
        Self::from_hz(pinned(n, start_hz, stop_hz, |i| start_hz + step * i as f64))
    }

    /// `n` logarithmically spaced lines from `start_hz` (> 0) to `stop_hz` inclusive.
    pub fn logarithmic(start_hz: f64, stop_hz: f64, n: usize) -> Result<Self> {
        Self::check_range(start_hz, stop_hz, n)?;
        if start_hz <= 0.0 {
            return Err(CoreError::InvalidGrid {
                reason: format!("a logarithmic grid must start above 0 Hz (got {start_hz})"),
            });
        }
        if n == 1 {
            return Self::from_hz(vec![start_hz]);
        }
        let (l0, l1) = (start_hz.ln(), stop_hz.ln());
        let step = (l1 - l0) / (n - 1) as f64;
        Self::from_hz(pinned(n, start_hz, stop_hz, |i| (l0 + step * i as f64).exp()))
    }

    fn check_range(start_hz: f64, stop_hz: f64, n: usize) -> Result<()> {
        if n == 0 {
            return Err(CoreError::InvalidGrid {
                reason: "zero frequency lines requested".into(),
            });
        }
        if !start_hz.is_finite() || !stop_hz.is_finite() {
            return Err(CoreError::InvalidGrid {
                reason: format!("range {start_hz}..{stop_hz} Hz is not finite"),
            });
        }
        if n > 1 && stop_hz <= start_hz {
            return Err(CoreError::InvalidGrid {
                reason: format!("stop {stop_hz} Hz must exceed start {start_hz} Hz"),
            });
        }
        Ok(())
    }

    /// Number of lines.
    pub fn len(&self) -> usize {
        self.hz.len()
    }

    /// Always false: a grid holds at least one line.
    pub fn is_empty(&self) -> bool {
        self.hz.is_empty()
    }

    /// The lines in Hz.
    pub fn hz(&self) -> &[f64] {
        &self.hz
    }

    /// Angular frequency of line `i` in rad/s.
    pub fn omega(&self, i: usize) -> f64 {
        2.0 * std::f64::consts::PI * self.hz[i]
    }

    /// Index of the first 0 Hz line, if any.
    pub fn zero_line(&self) -> Option<usize> {
        self.hz.iter().position(|&f| f == 0.0)
    }

    /// A grid made of every `step`-th line (for coarse reference solves).
    pub fn decimate(&self, step: usize) -> Self {
        let step = step.max(1);
        Self {
            hz: self.hz.iter().copied().step_by(step).collect(),
        }
    }
}

/// `n` ≥ 2 lines from `line(i)`, the first and last exactly the range's ends: `exp(ln 5)` is
/// 4.999999999999999, and a grid asked to start at 5 Hz should start there.
fn pinned(n: usize, start_hz: f64, stop_hz: f64, line: impl Fn(usize) -> f64) -> Vec<f64> {
    (0..n)
        .map(|i| match i {
            0 => start_hz,
            _ if i == n - 1 => stop_hz,
            _ => line(i),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_and_log_endpoints() {
        let g = FrequencyGrid::linear(10.0, 20.0, 11).unwrap();
        assert_eq!(g.len(), 11);
        assert!((g.hz()[10] - 20.0).abs() < 1e-12);
        assert!((g.hz()[1] - 11.0).abs() < 1e-12);
        let l = FrequencyGrid::logarithmic(1.0, 1000.0, 4).unwrap();
        for (a, b) in l.hz().iter().zip([1.0, 10.0, 100.0, 1000.0]) {
            assert!((a - b).abs() < 1e-9 * b);
        }
        // The ends are the ones asked for, to the bit (exp(ln 5) alone is 4.999999999999999).
        for (start, stop, n) in [(5.0, 2000.0, 12), (5.0, 1500.0, 1000), (0.1, 7.3, 3)] {
            for g in [
                FrequencyGrid::logarithmic(start, stop, n).unwrap(),
                FrequencyGrid::linear(start, stop, n).unwrap(),
            ] {
                assert_eq!((g.hz()[0], g.hz()[n - 1], g.len()), (start, stop, n));
            }
        }
        assert!((g.omega(0) - 20.0 * std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_grids() {
        assert!(FrequencyGrid::from_hz(vec![]).is_err());
        assert!(FrequencyGrid::from_hz(vec![1.0, 1.0]).is_err());
        assert!(FrequencyGrid::from_hz(vec![2.0, 1.0]).is_err());
        assert!(FrequencyGrid::from_hz(vec![-1.0, 1.0]).is_err());
        assert!(FrequencyGrid::from_hz(vec![f64::NAN]).is_err());
        assert!(FrequencyGrid::linear(5.0, 1.0, 3).is_err());
        assert!(FrequencyGrid::logarithmic(0.0, 1.0, 3).is_err());
        assert!(FrequencyGrid::linear(0.0, 1.0, 0).is_err());
    }
}
