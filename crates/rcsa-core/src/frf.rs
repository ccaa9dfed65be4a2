//! FRF arrays laid out `[frequency][output dof][input dof]`, complex f64, with label lookup.

use faer::{MatMut, MatRef};

use crate::c64;
use crate::dof::{Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::grid::FrequencyGrid;

/// Receptances (or any FRF) on a grid between labelled output and input DOFs.
///
/// Storage is one contiguous row-major block per frequency line, so [`FrfArray::at`] is a free
/// view and the layout matches NumPy's `[frequency][output][input]`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfArray {
    grid: FrequencyGrid,
    outputs: DofSet,
    inputs: DofSet,
    data: Vec<c64>,
}

impl FrfArray {
    /// A zero-filled array.
    pub fn zeros(grid: FrequencyGrid, outputs: DofSet, inputs: DofSet) -> Self {
        let n = grid.len() * outputs.len() * inputs.len();
        Self {
            grid,
            outputs,
            inputs,
            data: vec![c64::new(0.0, 0.0); n],
        }
    }

    /// Wraps existing data; its length must be `frequencies × outputs × inputs`.
    pub fn from_data(grid: FrequencyGrid, outputs: DofSet, inputs: DofSet, data: Vec<c64>) -> Result<Self> {
        let n = grid.len() * outputs.len() * inputs.len();
        if data.len() != n {
            return Err(CoreError::DimensionMismatch {
                context: "FRF array data".into(),
                expected: n,
                found: data.len(),
            });
        }
        if data.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            return Err(CoreError::NonFinite {
                context: "FRF array data".into(),
            });
        }
        Ok(Self {
            grid,
            outputs,
            inputs,
            data,
        })
    }

    /// The frequency grid.
    pub fn grid(&self) -> &FrequencyGrid {
        &self.grid
    }

    /// Output (response) DOFs, the rows.
    pub fn outputs(&self) -> &DofSet {
        &self.outputs
    }

    /// Input (excitation) DOFs, the columns.
    pub fn inputs(&self) -> &DofSet {
        &self.inputs
    }

    /// Raw data, `[frequency][output][input]`.
    pub fn data(&self) -> &[c64] {
        &self.data
    }

    /// Mutable raw data, `[frequency][output][input]`.
    pub fn data_mut(&mut self) -> &mut [c64] {
        &mut self.data
    }

    fn block(&self) -> usize {
        self.outputs.len() * self.inputs.len()
    }

    /// The matrix at frequency line `f`.
    pub fn at(&self, f: usize) -> MatRef<'_, c64> {
        let b = self.block();
        MatRef::from_row_major_slice(&self.data[f * b..(f + 1) * b], self.outputs.len(), self.inputs.len())
    }

    /// The mutable matrix at frequency line `f`.
    pub fn at_mut(&mut self, f: usize) -> MatMut<'_, c64> {
        let b = self.block();
        let (no, ni) = (self.outputs.len(), self.inputs.len());
        MatMut::from_row_major_slice_mut(&mut self.data[f * b..(f + 1) * b], no, ni)
    }

    /// Entry at line `f` by position.
    pub fn get(&self, f: usize, output: usize, input: usize) -> c64 {
        self.data[f * self.block() + output * self.inputs.len() + input]
    }

    /// Entry at line `f` by labels.
    pub fn get_by_label(&self, f: usize, output: &Dof, input: &Dof) -> Result<c64> {
        let o = self.outputs.require(output, "FRF outputs")?;
        let i = self.inputs.require(input, "FRF inputs")?;
        Ok(self.get(f, o, i))
    }

    /// The FRF between two labels over the whole grid.
    pub fn series(&self, output: &Dof, input: &Dof) -> Result<Vec<c64>> {
        let o = self.outputs.require(output, "FRF outputs")?;
        let i = self.inputs.require(input, "FRF inputs")?;
        Ok((0..self.grid.len()).map(|f| self.get(f, o, i)).collect())
    }

    /// A sub-array on chosen output and input labels (copies).
    pub fn select(&self, outputs: &[Dof], inputs: &[Dof]) -> Result<FrfArray> {
        let oi = self.outputs.require_all(outputs, "FRF outputs")?;
        let ii = self.inputs.require_all(inputs, "FRF inputs")?;
        let mut data = Vec::with_capacity(self.grid.len() * oi.len() * ii.len());
        for f in 0..self.grid.len() {
            for &o in &oi {
                for &i in &ii {
                    data.push(self.get(f, o, i));
                }
            }
        }
        Ok(FrfArray {
            grid: self.grid.clone(),
            outputs: DofSet::new(outputs.to_vec(), "selected outputs")?,
            inputs: DofSet::new(inputs.to_vec(), "selected inputs")?,
            data,
        })
    }

    /// The array on another grid by linear interpolation of real and imaginary parts between
    /// neighbouring lines: the explicit step for data measured on a different grid. Every line
    /// of `grid` must lie within this array's frequency range (no extrapolation); the error
    /// names the first that does not.
    pub fn interpolated(&self, grid: &FrequencyGrid) -> Result<FrfArray> {
        let hz = self.grid.hz();
        let (lo, hi) = (hz[0], hz[hz.len() - 1]);
        let b = self.block();
        let mut data = Vec::with_capacity(grid.len() * b);
        for &f in grid.hz() {
            if !(f >= lo && f <= hi) {
                return Err(CoreError::InvalidGrid {
                    reason: format!("{f} Hz lies outside the data's range {lo}–{hi} Hz; rcsa does not extrapolate"),
                });
            }
            let k = hz.partition_point(|&x| x < f).min(hz.len() - 1);
            if hz[k] == f || k == 0 {
                data.extend_from_slice(&self.data[k * b..(k + 1) * b]);
                continue;
            }
            let t = (f - hz[k - 1]) / (hz[k] - hz[k - 1]);
            let (a, c) = (&self.data[(k - 1) * b..k * b], &self.data[k * b..(k + 1) * b]);
            data.extend(a.iter().zip(c).map(|(&a, &c)| a * (1.0 - t) + c * t));
        }
        Ok(FrfArray {
            grid: grid.clone(),
            outputs: self.outputs.clone(),
            inputs: self.inputs.clone(),
            data,
        })
    }

    /// The array in a rotated frame: every point's translations (and rotations) turn by `r`
    /// (x_new = r · x_old) on both sides, Y′ = R Y Rᵀ block by block. Each point must carry
    /// all three of a kind it has; the error names the first that does not.
    pub fn rotated(&self, r: &[[f64; 3]; 3]) -> Result<FrfArray> {
        let groups = |set: &DofSet| -> Result<Vec<[usize; 3]>> {
            let mut out = Vec::new();
            let mut seen = std::collections::HashSet::new();
            for d in set.iter() {
                let kind = if d.dir.index() < 3 { 0 } else { 3 };
                if !seen.insert((d.point, kind)) {
                    continue;
                }
                let idx: Vec<Option<usize>> = (0..3)
                    .map(|k| set.position(&Dof::new(d.point, crate::Direction::ALL[kind + k])))
                    .collect();
                match idx[..] {
                    [Some(a), Some(b), Some(c)] => out.push([a, b, c]),
                    _ => {
                        return Err(CoreError::InvalidCoupling {
                            reason: format!(
                                "rotating receptances needs all three {} of point {}",
                                if kind == 0 { "translations" } else { "rotations" },
                                d.point
                            ),
                        })
                    }
                }
            }
            Ok(out)
        };
        let (rows, cols) = (groups(&self.outputs)?, groups(&self.inputs)?);
        let mut out = self.clone();
        let ni = self.inputs.len();
        let b = self.block();
        for f in 0..self.grid.len() {
            let m = &mut out.data[f * b..(f + 1) * b];
            for g in &rows {
                for j in 0..ni {
                    let v: [c64; 3] = std::array::from_fn(|a| m[g[a] * ni + j]);
                    for a in 0..3 {
                        m[g[a] * ni + j] = (0..3).map(|k| v[k] * r[a][k]).sum();
                    }
                }
            }
            for row in m.chunks_exact_mut(ni) {
                for g in &cols {
                    let v: [c64; 3] = std::array::from_fn(|a| row[g[a]]);
                    for a in 0..3 {
                        row[g[a]] = (0..3).map(|k| v[k] * r[a][k]).sum();
                    }
                }
            }
        }
        Ok(out)
    }

    /// Applies a 6 × 6 map `g` to the six DOFs (ux … rz) of `point` on whichever sides carry
    /// them: rows become g · rows, columns become columns · gᵀ. With [`crate::rigid_transfer`]
    /// this moves a rigid virtual point's receptances to a new centre without re-projecting.
    /// A side holding only some of the point's six DOFs is an error naming the point.
    pub fn transform_point(&mut self, point: u64, g: &[[f64; 6]; 6]) -> Result<()> {
        let six = |set: &DofSet| -> Result<Option<[usize; 6]>> {
            let idx: Vec<Option<usize>> = crate::Direction::ALL
                .iter()
                .map(|&d| set.position(&Dof::new(point, d)))
                .collect();
            match idx.iter().filter(|i| i.is_some()).count() {
                0 => Ok(None),
                6 => Ok(Some(std::array::from_fn(|i| idx[i].expect("counted")))),
                n => Err(CoreError::InvalidCoupling {
                    reason: format!("point {point} has {n} of its six rigid DOFs; a 6 × 6 map needs all"),
                }),
            }
        };
        let (rows, cols) = (six(&self.outputs)?, six(&self.inputs)?);
        let ni = self.inputs.len();
        let b = self.block();
        for f in 0..self.grid.len() {
            let m = &mut self.data[f * b..(f + 1) * b];
            if let Some(r) = rows {
                for j in 0..ni {
                    let v: [c64; 6] = std::array::from_fn(|a| m[r[a] * ni + j]);
                    for a in 0..6 {
                        m[r[a] * ni + j] = (0..6).map(|k| v[k] * g[a][k]).sum();
                    }
                }
            }
            if let Some(c) = cols {
                for row in m.chunks_exact_mut(ni) {
                    let v: [c64; 6] = std::array::from_fn(|a| row[c[a]]);
                    for a in 0..6 {
                        row[c[a]] = (0..6).map(|k| v[k] * g[a][k]).sum();
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dof::Direction;

    /// Rotating receptances equals synthesising from rotated mode shapes (Φ′ = R Φ per point),
    /// and interpolation reproduces lines it hits and is linear between them.
    #[test]
    fn rotation_matches_rotated_shapes_and_interpolation_is_linear() {
        use crate::modal::ModalModel;
        let dofs = DofSet::of_points(&[1, 2], &Direction::TRANSLATIONS, "d").unwrap();
        let phi = faer::Mat::from_fn(6, 3, |i, r| ((i * 3 + r * 5) as f64 * 0.7).sin());
        let (c, s) = (0.6f64, 0.8f64);
        let r = [[c, -s, 0.0], [s * 0.6, c * 0.6, -0.8], [s * 0.8, c * 0.8, 0.6]];
        let turned = faer::Mat::from_fn(6, 3, |i, m| {
            (0..3).map(|k| r[i % 3][k] * phi[(3 * (i / 3) + k, m)]).sum()
        });
        let model = |shapes| {
            ModalModel::from_hz(
                "m",
                dofs.clone(),
                shapes,
                &[30.0, 70.0, 160.0],
                vec![0.02; 3],
                vec![1.0; 3],
            )
            .unwrap()
        };
        let grid = FrequencyGrid::linear(10.0, 200.0, 5).unwrap();
        let y = model(phi).receptance(&grid, dofs.as_slice()).unwrap();
        let direct = model(turned).receptance(&grid, dofs.as_slice()).unwrap();
        let rotated = y.rotated(&r).unwrap();
        for f in 0..grid.len() {
            let scale = direct.at(f).norm_max();
            for i in 0..6 {
                for j in 0..6 {
                    assert!((rotated.get(f, i, j) - direct.get(f, i, j)).norm() <= 1e-13 * scale);
                }
            }
        }
        let part = DofSet::new(vec![Dof::new(1, Direction::Ux)], "p").unwrap();
        let one = FrfArray::zeros(grid.clone(), part.clone(), part);
        assert!(one
            .rotated(&r)
            .unwrap_err()
            .to_string()
            .contains("all three translations of point 1"));
        // The grid's lines are 10, 57.5, 105, 152.5 and 200 Hz.
        let fine = FrequencyGrid::from_hz(vec![10.0, 33.75, 57.5, 200.0]).unwrap();
        let yi = y.interpolated(&fine).unwrap();
        assert_eq!(yi.get(0, 1, 2), y.get(0, 1, 2));
        assert_eq!(yi.get(2, 1, 2), y.get(1, 1, 2));
        assert_eq!(yi.get(3, 4, 5), y.get(4, 4, 5));
        let mid = (y.get(0, 2, 3) + y.get(1, 2, 3)) * 0.5;
        assert!((yi.get(1, 2, 3) - mid).norm() <= 1e-15 * mid.norm());
        let beyond = FrequencyGrid::from_hz(vec![5.0]).unwrap();
        assert!(y
            .interpolated(&beyond)
            .unwrap_err()
            .to_string()
            .contains("5 Hz lies outside"));
    }

    #[test]
    fn layout_is_frequency_output_input() {
        let g = FrequencyGrid::linear(1.0, 2.0, 2).unwrap();
        let o = DofSet::of_points(&[1], &Direction::TRANSLATIONS, "o").unwrap();
        let i = DofSet::of_points(&[2], &[Direction::Ux, Direction::Uy], "i").unwrap();
        let data: Vec<c64> = (0..12).map(|k| c64::new(k as f64, 0.0)).collect();
        let a = FrfArray::from_data(g, o, i, data).unwrap();
        // line 1, output uz (2), input uy (1) -> 6 + 2*2 + 1 = 11
        assert_eq!(a.get(1, 2, 1).re, 11.0);
        assert_eq!(a.at(1)[(2, 1)].re, 11.0);
        let d = a
            .get_by_label(0, &Dof::new(1, Direction::Uy), &Dof::new(2, Direction::Ux))
            .unwrap();
        assert_eq!(d.re, 2.0);
        let s = a
            .select(&[Dof::new(1, Direction::Uz)], &[Dof::new(2, Direction::Uy)])
            .unwrap();
        assert_eq!(s.get(1, 0, 0).re, 11.0);
    }
}
