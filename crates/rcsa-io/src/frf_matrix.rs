//! Measured receptance matrices of a substructure known by FRFs only: UFF 58/58b records or a
//! long-format CSV, gathered into one square matrix over every DOF that appears, with a mask
//! of what was measured.
//!
//! UFF: every dataset 58 with function type 4 (FRF) counts; other functions (coherence, time
//! histories) are skipped. Record 9 must say displacement (8), velocity (11) or acceleration
//! (12) and record 10 force (13); velocity and acceleration FRFs become receptances through
//! 1/(iω) and −1/ω², so a 0 Hz line is dropped for them. Direction codes ±1…±6 are ux…rz, a
//! negative code flipping the sign. Units from dataset 164 convert to SI; nodes from 15/2411.
//!
//! CSV: header `frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im`,
//! receptance in m/N (rad/N·m for rotations), one row per line and DOF pair, every pair on the
//! same frequencies. Nodes come from a separate `node,x,y,z` file.
//!
//! An FRF and its reciprocal are one measurement: a pair given one way fills the other.

use std::collections::HashMap;
use std::path::Path;

use rcsa_core::{c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray};

use crate::error::{IoError, Result};
use crate::matrix_market::csv_reader;
use crate::uff::{read_uff, DatasetData};

/// Largest square matrix a file may ask for (bytes).
const MAX_MATRIX_BYTES: u128 = 8_000_000_000;

/// A square receptance matrix over every DOF a file mentions.
#[derive(Debug, Clone)]
pub struct FrfMatrix {
    /// Receptances (SI); entries not measured are zero.
    pub frf: FrfArray,
    /// Which entries were measured (directly or as the reciprocal), row-major.
    pub measured: Vec<bool>,
    /// Node coordinates found in the file (UFF 15/2411, SI), in file order; empty for CSV.
    pub nodes: Vec<(u64, [f64; 3])>,
}

impl FrfMatrix {
    /// Number of measured entries, reciprocals included.
    pub fn measured_count(&self) -> usize {
        self.measured.iter().filter(|&&m| m).count()
    }
}

/// One FRF as read: response, reference, frequencies (Hz), receptance values, and where.
struct Series {
    response: Dof,
    reference: Dof,
    hz: Vec<f64>,
    values: Vec<c64>,
    location: String,
}

fn direction(code: i64) -> Option<(Direction, f64)> {
    let d = Direction::from_index(usize::try_from(code.unsigned_abs()).ok()?.checked_sub(1)?)?;
    Some((d, if code < 0 { -1.0 } else { 1.0 }))
}

/// Reads a UFF (`.uff`, `.unv`) or CSV (`.csv`) file of FRFs.
pub fn read_frf_matrix(path: &Path) -> Result<FrfMatrix> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "uff" | "unv" => read_uff_frfs(path),
        "csv" => read_csv_frfs(path),
        _ => Err(IoError::Invalid {
            path: path.display().to_string(),
            location: "file name".into(),
            message: "FRF files must end in .uff, .unv (UFF 58) or .csv".into(),
        }),
    }
}

fn read_uff_frfs(path: &Path) -> Result<FrfMatrix> {
    let p = path.display().to_string();
    let bad = |location: String, message: String| IoError::Invalid {
        path: p.clone(),
        location,
        message,
    };
    let sets = read_uff(path)?;
    let (mut fl, mut ff) = (1.0, 1.0);
    let mut nodes = Vec::new();
    let mut series = Vec::new();
    for d in &sets {
        match &d.data {
            DatasetData::Units { length, force, .. } => (fl, ff) = (*length, *force),
            DatasetData::Nodes(list) => {
                for n in list {
                    let id = u64::try_from(n.label).map_err(|_| {
                        bad(
                            format!("line {}, dataset {}", d.line, d.kind),
                            format!("node {}", n.label),
                        )
                    })?;
                    nodes.push((id, n.xyz));
                }
            }
            DatasetData::Function(f) if f.function_type == 4 => {
                let location = format!("line {}, dataset 58", d.line);
                let dof = |(node, code): (i64, i64), what: &str| -> Result<(Dof, f64)> {
                    let id = u64::try_from(node).map_err(|_| bad(location.clone(), format!("{what} node {node}")))?;
                    let (dir, sign) = direction(code)
                        .ok_or_else(|| bad(location.clone(), format!("{what} direction {code} is not ±1…±6")))?;
                    Ok((Dof::new(id, dir), sign))
                };
                let (response, s1) = dof(f.response, "response")?;
                let (reference, s2) = dof(f.reference, "reference")?;
                if f.denominator != 13 {
                    return Err(bad(
                        location,
                        format!(
                            "record 10 gives ordinate denominator type {}, not force (13)",
                            f.denominator
                        ),
                    ));
                }
                // Receptance from what was measured; ω = 0 has none for velocity or acceleration.
                let order = match f.numerator {
                    8 => 0,
                    11 => 1,
                    12 => 2,
                    t => {
                        return Err(bad(
                            location,
                            format!(
                                "record 9 gives ordinate numerator type {t}; rcsa needs displacement (8), \
                                 velocity (11) or acceleration (12) over force"
                            ),
                        ))
                    }
                };
                // Length/force units convert like the receptance itself, whatever the order.
                let scale = s1 * s2 * ff / fl;
                let mut hz = Vec::with_capacity(f.abscissa.len());
                let mut values = Vec::with_capacity(f.abscissa.len());
                for (&x, &y) in f.abscissa.iter().zip(&f.ordinate) {
                    let iw = c64::new(0.0, 2.0 * std::f64::consts::PI * x);
                    if order > 0 && x == 0.0 {
                        continue;
                    }
                    let y = match order {
                        0 => y,
                        1 => y / iw,
                        _ => y / (iw * iw),
                    };
                    hz.push(x);
                    values.push(y * scale);
                }
                series.push(Series {
                    response,
                    reference,
                    hz,
                    values,
                    location,
                });
            }
            _ => {}
        }
    }
    if series.is_empty() {
        return Err(bad("file".into(), "no dataset 58 with function type 4 (FRF)".into()));
    }
    let nodes = nodes.into_iter().map(|(id, x)| (id, x.map(|c| c / fl))).collect();
    assemble(&p, series, nodes)
}

fn read_csv_frfs(path: &Path) -> Result<FrfMatrix> {
    let p = path.display().to_string();
    let mut reader = csv_reader(path)?;
    let expected = [
        "frequency_hz",
        "response_node",
        "response_dir",
        "reference_node",
        "reference_dir",
        "re",
        "im",
    ];
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| IoError::Invalid {
            path: p.clone(),
            location: "line 1".into(),
            message: e.to_string(),
        })?
        .iter()
        .map(str::to_string)
        .collect();
    if header != expected {
        return Err(IoError::Invalid {
            path: p,
            location: "line 1".into(),
            message: format!("header must be `{}`", expected.join(",")),
        });
    }
    let mut by_pair: HashMap<(Dof, Dof), usize> = HashMap::new();
    let mut series: Vec<Series> = Vec::new();
    for (k, rec) in reader.records().enumerate() {
        let line = k + 2;
        let bad = |message: String| IoError::Invalid {
            path: p.clone(),
            location: format!("line {line}"),
            message,
        };
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let f: Vec<&str> = rec.iter().collect();
        let [hz, rn, rd, fnode, fd, re, im] = f[..] else {
            return Err(bad(format!("needs {} fields", expected.len())));
        };
        let num = |v: &str, what: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("{what} `{v}` is not a finite number")))
        };
        let dof = |node: &str, dir: &str| -> Result<Dof> {
            let id: u64 = node.parse().map_err(|_| bad(format!("`{node}` is not a node id")))?;
            let d = Direction::parse(dir).ok_or_else(|| bad(format!("`{dir}` is not ux, uy, uz, rx, ry or rz")))?;
            Ok(Dof::new(id, d))
        };
        let pair = (dof(rn, rd)?, dof(fnode, fd)?);
        let at = *by_pair.entry(pair).or_insert_with(|| {
            series.push(Series {
                response: pair.0,
                reference: pair.1,
                hz: Vec::new(),
                values: Vec::new(),
                location: format!("line {line}"),
            });
            series.len() - 1
        });
        series[at].hz.push(num(hz, "frequency")?);
        series[at].values.push(c64::new(num(re, "re")?, num(im, "im")?));
    }
    if series.is_empty() {
        return Err(IoError::Invalid {
            path: p,
            location: "file".into(),
            message: "no FRF rows".into(),
        });
    }
    assemble(&p, series, Vec::new())
}

/// One square matrix from the series: common grid, every DOF, reciprocals filled.
fn assemble(p: &str, series: Vec<Series>, nodes: Vec<(u64, [f64; 3])>) -> Result<FrfMatrix> {
    let bad = |location: &str, message: String| IoError::Invalid {
        path: p.into(),
        location: location.into(),
        message,
    };
    let hz = series[0].hz.clone();
    for s in &series {
        if let Some(f) = s.values.iter().position(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(bad(
                &s.location,
                format!(
                    "FRF {}/{} is not finite at {} Hz",
                    s.response,
                    s.reference,
                    s.hz.get(f).copied().unwrap_or(f64::NAN)
                ),
            ));
        }
    }
    for s in &series {
        let same = s.hz.len() == hz.len()
            && s.hz
                .iter()
                .zip(&hz)
                .all(|(a, b)| (a - b).abs() <= 1e-9 * b.abs().max(1.0));
        if !same {
            return Err(bad(
                &s.location,
                format!(
                    "FRF {}/{} has {} lines from {} Hz; the first FRF ({}) has {} from {} Hz: every FRF must share one grid",
                    s.response,
                    s.reference,
                    s.hz.len(),
                    s.hz.first().copied().unwrap_or(f64::NAN),
                    series[0].location,
                    hz.len(),
                    hz.first().copied().unwrap_or(f64::NAN)
                ),
            ));
        }
    }
    let grid = FrequencyGrid::from_hz(hz).map_err(|e| bad(&series[0].location, e.to_string()))?;
    let mut labels: Vec<Dof> = Vec::new();
    for s in &series {
        for d in [s.response, s.reference] {
            if !labels.contains(&d) {
                labels.push(d);
            }
        }
    }
    let n = labels.len();
    // The matrix is stored square over every DOF named: a file of many FRFs between distinct
    // DOFs would otherwise ask for memory far beyond its own size.
    let bytes = (n as u128).pow(2) * grid.len() as u128 * std::mem::size_of::<c64>() as u128;
    if bytes > MAX_MATRIX_BYTES {
        return Err(bad(
            "file",
            format!(
                "{n} DOFs × {n} × {} lines would take {:.1} GB as a square matrix (limit {} GB)",
                grid.len(),
                bytes as f64 / 1e9,
                MAX_MATRIX_BYTES / 1_000_000_000
            ),
        ));
    }
    let index: HashMap<Dof, usize> = labels.iter().enumerate().map(|(i, &d)| (d, i)).collect();
    let set = DofSet::new(labels, "measured FRF DOFs").map_err(|e| bad("file", e.to_string()))?;
    let mut frf = FrfArray::zeros(grid, set.clone(), set);
    let mut measured = vec![false; n * n];
    let mut source: HashMap<(usize, usize), &str> = HashMap::with_capacity(series.len());
    for s in &series {
        let (i, j) = (index[&s.response], index[&s.reference]);
        if let Some(first) = source.insert((i, j), &s.location) {
            return Err(bad(
                &s.location,
                format!("FRF {}/{} given twice (first at {first})", s.response, s.reference),
            ));
        }
        measured[i * n + j] = true;
        for (f, &v) in s.values.iter().enumerate() {
            frf.at_mut(f)[(i, j)] = v;
        }
    }
    for i in 0..n {
        for j in 0..n {
            if measured[i * n + j] && !measured[j * n + i] {
                for f in 0..frf.grid().len() {
                    let v = frf.get(f, i, j);
                    frf.at_mut(f)[(j, i)] = v;
                }
                measured[j * n + i] = true;
            }
        }
    }
    Ok(FrfMatrix { frf, measured, nodes })
}
