//! UFF writers: dataset 2411 (nodes) with 55 (normal modes, one dataset per mode) for modal
//! models, and 58 (frequency response functions, complex double precision) for FRF arrays, in
//! the fixed Fortran formats other tools read. Files are written under a temporary name and
//! renamed when complete.
//!
//! Precision follows the formats: 2411 coordinates and 58 ordinates carry 17 and 13 significant
//! digits, 55 mode shapes and modal data only 6 (E13.5, as the format prescribes).

use std::fmt::Write as _;
use std::path::Path;

use rcsa_core::{Direction, Dof, FrfArray, ModalModel};

use crate::error::{IoError, Result};

/// `v` as Fortran `Ew.d` (`-1.23450E+01`), right-aligned in `width` columns. Writers refuse
/// non-finite data before formatting; here they come out as `NaN`/`inf` rather than a panic.
pub(crate) fn fortran_e(v: f64, width: usize, decimals: usize) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    let s = format!("{v:.decimals$e}");
    let Some((mantissa, exp)) = s.split_once('e') else {
        return format!("{s:>width$}");
    };
    let exp: i32 = exp.parse().unwrap_or(0);
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{:>width$}", format!("{mantissa}E{sign}{:02}", exp.abs()))
}

/// UFF direction code of a DOF direction (1–6 for +X … +RZ).
fn direction_code(d: Direction) -> i32 {
    d.index() as i32 + 1
}

fn node_label(dof: &Dof, path: &str) -> Result<i64> {
    i64::try_from(dof.point)
        .ok()
        .filter(|&l| l < 10_000_000_000)
        .ok_or_else(|| IoError::Invalid {
            path: path.into(),
            location: format!("DOF {dof}"),
            message: format!("point id {} does not fit UFF's 10-digit node label", dof.point),
        })
}

fn delimiter(s: &mut String) {
    s.push_str("    -1\n");
}

fn text_record(s: &mut String, t: &str) {
    let t: String = t
        .chars()
        .filter(|c| c.is_ascii() && !c.is_ascii_control())
        .take(80)
        .collect();
    let _ = writeln!(s, "{t:<80}");
}

/// Writes `model`'s normal modes at `nodes` as datasets 2411 and 55. Every node must carry the
/// same DOFs in the model: the three translations or all six.
pub fn write_uff55(path: &Path, model: &ModalModel, nodes: &[(u64, [f64; 3])]) -> Result<()> {
    let p = path.display().to_string();
    let has = |id: u64, d: Direction| model.dofs().position(&Dof::new(id, d)).is_some();
    let six = nodes.first().is_some_and(|n| has(n.0, Direction::Rx));
    let dirs: &[Direction] = if six { &Direction::ALL } else { &Direction::TRANSLATIONS };
    let mut rows = Vec::with_capacity(nodes.len());
    for &(id, _) in nodes {
        let r: Vec<usize> = dirs
            .iter()
            .map(|&d| {
                model.dofs().position(&Dof::new(id, d)).ok_or_else(|| IoError::Invalid {
                    path: p.clone(),
                    location: format!("node {id}"),
                    message: format!("the model has no {d} at node {id} (every node needs the same DOFs)"),
                })
            })
            .collect::<Result<_>>()?;
        node_label(&Dof::new(id, Direction::Ux), &p)?;
        rows.push(r);
    }
    let mut s = String::new();
    delimiter(&mut s);
    s.push_str("  2411\n");
    for &(id, x) in nodes {
        let _ = writeln!(s, "{id:>10}{:>10}{:>10}{:>10}", 0, 0, 11);
        let _ = writeln!(
            s,
            "{}{}{}",
            fortran_e(x[0], 25, 16),
            fortran_e(x[1], 25, 16),
            fortran_e(x[2], 25, 16)
        );
    }
    delimiter(&mut s);
    let shapes = model.shapes();
    for r in 0..model.nmodes() {
        delimiter(&mut s);
        s.push_str("    55\n");
        text_record(&mut s, &format!("{} mode {}", model.name(), r + 1));
        for _ in 0..4 {
            text_record(&mut s, "NONE");
        }
        // Structural model, normal mode, 3 or 6 DOF, (8: displacement), real, values per node.
        let _ = writeln!(
            s,
            "{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
            1,
            2,
            if six { 3 } else { 2 },
            8,
            2,
            dirs.len()
        );
        let _ = writeln!(s, "{:>10}{:>10}{:>10}{:>10}", 2, 4, 1, r + 1);
        let hz = model.omega()[r] / (2.0 * std::f64::consts::PI);
        let _ = writeln!(
            s,
            "{}{}{}{}",
            fortran_e(hz, 13, 5),
            fortran_e(model.modal_mass()[r], 13, 5),
            fortran_e(model.zeta()[r], 13, 5),
            fortran_e(0.0, 13, 5)
        );
        for (k, &(id, _)) in nodes.iter().enumerate() {
            let _ = writeln!(s, "{id:>10}");
            for chunk in rows[k].chunks(6) {
                let line: String = chunk.iter().map(|&i| fortran_e(shapes[(i, r)], 13, 5)).collect();
                let _ = writeln!(s, "{line}");
            }
        }
        delimiter(&mut s);
    }
    crate::atomic::write_atomic(path, s.as_bytes())
}

/// Writes every output × input pair of `frf` as a dataset 58 (frequency response function,
/// complex double precision; even abscissa when the grid is linear, the explicit frequencies
/// otherwise). `ordinate` names the quantity and unit (e.g. `("Receptance", "m/N")`).
pub fn write_uff58(path: &Path, frf: &FrfArray, ordinate: (&str, &str)) -> Result<()> {
    let p = path.display().to_string();
    let hz = frf.grid().hz();
    let n = hz.len();
    let even = n >= 2 && {
        let dx = (hz[n - 1] - hz[0]) / (n - 1) as f64;
        hz.iter()
            .enumerate()
            .all(|(k, &f)| (f - (hz[0] + dx * k as f64)).abs() <= 1e-9 * hz[n - 1].abs())
    };
    let dx = if n >= 2 {
        (hz[n - 1] - hz[0]) / (n - 1) as f64
    } else {
        0.0
    };
    if let Some(k) = frf.data().iter().position(|z| !(z.re.is_finite() && z.im.is_finite())) {
        let per_line = frf.outputs().len() * frf.inputs().len();
        let (f, rest) = (k / per_line, k % per_line);
        return Err(IoError::Invalid {
            path: p,
            location: format!(
                "FRF {}/{}",
                frf.outputs().get(rest / frf.inputs().len()),
                frf.inputs().get(rest % frf.inputs().len())
            ),
            message: format!("not finite at {} Hz; UFF 58 cannot carry it", hz[f]),
        });
    }
    let mut s = String::new();
    for (o, out) in frf.outputs().iter().enumerate() {
        for (i, inp) in frf.inputs().iter().enumerate() {
            let (rn, rd) = (node_label(out, &p)?, direction_code(out.dir));
            let (fnode, fd) = (node_label(inp, &p)?, direction_code(inp.dir));
            delimiter(&mut s);
            s.push_str("    58\n");
            text_record(&mut s, &format!("{} {out}/{inp}", ordinate.0));
            for _ in 0..4 {
                text_record(&mut s, "NONE");
            }
            // Record 6: FRF (4), id, version, load case, response and reference DOFs.
            let _ = writeln!(
                s,
                "{:>5}{:>10}{:>5}{:>10} {:<10}{:>10}{:>4} {:<10}{:>10}{:>4}",
                4, 1, 0, 0, "NONE", rn, rd, "NONE", fnode, fd
            );
            let _ = writeln!(
                s,
                "{:>10}{:>10}{:>10}{}{}{}",
                6,
                n,
                if even { 1 } else { 0 },
                fortran_e(hz.first().copied().unwrap_or(0.0), 13, 5),
                fortran_e(dx, 13, 5),
                fortran_e(0.0, 13, 5)
            );
            // Records 8–11: abscissa (18 frequency), numerator, denominator, z axis.
            let axis = |s: &mut String, kind: i32, label: &str, unit: &str| {
                let _ = writeln!(s, "{kind:>10}{:>5}{:>5}{:>5} {label:<20} {unit:<20}", 0, 0, 0);
            };
            axis(&mut s, 18, "Frequency", "Hz");
            axis(&mut s, 8, ordinate.0, ordinate.1);
            axis(&mut s, 13, "Force", "N");
            axis(&mut s, 0, "NONE", "NONE");
            if even {
                let vals: Vec<f64> = (0..n)
                    .flat_map(|f| [frf.get(f, o, i).re, frf.get(f, o, i).im])
                    .collect();
                for chunk in vals.chunks(4) {
                    let line: String = chunk.iter().map(|&v| fortran_e(v, 20, 12)).collect();
                    let _ = writeln!(s, "{line}");
                }
            } else {
                for f in 0..n {
                    let z = frf.get(f, o, i);
                    let _ = writeln!(
                        s,
                        "{}{}{}",
                        fortran_e(hz[f], 13, 5),
                        fortran_e(z.re, 20, 12),
                        fortran_e(z.im, 20, 12)
                    );
                }
            }
            delimiter(&mut s);
        }
    }
    crate::atomic::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_exponent_format() {
        assert_eq!(fortran_e(12.345, 13, 5), "  1.23450E+01");
        assert_eq!(fortran_e(-0.00012, 13, 5), " -1.20000E-04");
        assert_eq!(fortran_e(0.0, 13, 5), "  0.00000E+00");
        assert_eq!(fortran_e(-0.0, 13, 5), "  0.00000E+00");
        assert_eq!(fortran_e(f64::NAN, 13, 5), "          NaN");
        assert_eq!(fortran_e(1e-300, 13, 5), " 1.00000E-300");
        assert_eq!(fortran_e(-1e-300, 13, 5), "-1.00000E-300");
    }
}
