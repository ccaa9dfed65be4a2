//! A substructure's modal model from a UFF file, as commercial FE codes export it: nodes from
//! datasets 15 or 2411, normal modes from 55 (analysis type 2, real) or 2414 (analysis type 2;
//! the frequency is record 12's second field), units from 164.
//!
//! Units: 164 gives factors with SI = file value / factor. Coordinates divide by the length
//! factor; mass-normalised shapes (length/√mass) by f_L·√(f_L/f_F), since mass = force·time²/
//! length scales by f_L/f_F; modal masses multiply by f_L/f_F. A modal mass of 0 (unset, as
//! many writers leave it) means mass-normalised shapes (1). A viscous damping ratio of 0 takes
//! the caller's default for flexible modes.

use std::collections::HashMap;
use std::path::Path;

use faer::Mat;
use rcsa_core::{Direction, Dof, DofSet, ModalModel};

use crate::error::{IoError, Result};
use crate::modal_json::ModalData;
use crate::uff::{read_uff, DatasetData, NodeValues};

/// One normal mode as found: (frequency Hz, modal mass, viscous damping ratio, DOFs per node,
/// values at nodes, line of its dataset).
type ModeRecord<'a> = (f64, f64, f64, usize, &'a [NodeValues], usize);

/// Reads the normal modes and nodes of a UFF file into a modal model in SI units.
pub fn read_uff_modal(path: &Path, name: &str, default_zeta: f64) -> Result<ModalData> {
    let p = path.display().to_string();
    let bad = |location: String, message: String| IoError::Invalid {
        path: p.clone(),
        location,
        message,
    };
    let sets = read_uff(path)?;
    let (mut fl, mut ff) = (1.0, 1.0);
    let mut coords: HashMap<i64, [f64; 3]> = HashMap::new();
    let mut node_order: Vec<i64> = Vec::new();
    let mut modes: Vec<ModeRecord<'_>> = Vec::new();
    for d in &sets {
        match &d.data {
            DatasetData::Units { length, force, .. } => {
                fl = *length;
                ff = *force;
            }
            DatasetData::Nodes(nodes) => {
                for n in nodes {
                    if coords.insert(n.label, n.xyz).is_none() {
                        node_order.push(n.label);
                    }
                }
            }
            DatasetData::DataAtNodes(m) if m.analysis_type == 2 => {
                if m.data_type == 5 {
                    return Err(bad(
                        format!("line {}, dataset 55", d.line),
                        "complex normal-mode shapes are not supported".into(),
                    ));
                }
                let per = match m.data_characteristic {
                    2 => 3,
                    3 => 6,
                    c => {
                        return Err(bad(
                            format!("line {}, dataset 55", d.line),
                            format!("data characteristic {c} is not 3 or 6 DOFs"),
                        ))
                    }
                };
                modes.push((
                    m.frequency_hz.unwrap_or(0.0),
                    m.modal_mass.unwrap_or(0.0),
                    m.viscous_damping.unwrap_or(0.0),
                    per,
                    &m.nodes,
                    d.line,
                ));
            }
            DatasetData::AnalysisData(a) if a.analysis_type == 2 => {
                if a.data_type == 5 || a.data_type == 6 {
                    return Err(bad(
                        format!("line {}, dataset 2414", d.line),
                        "complex normal-mode shapes are not supported".into(),
                    ));
                }
                let per = match a.data_characteristic {
                    2 => 3,
                    3 => 6,
                    c => {
                        return Err(bad(
                            format!("line {}, dataset 2414", d.line),
                            format!("data characteristic {c} is not 3 or 6 DOFs"),
                        ))
                    }
                };
                modes.push((
                    a.record12.get(1).copied().unwrap_or(0.0),
                    0.0,
                    0.0,
                    per,
                    &a.nodes,
                    d.line,
                ));
            }
            _ => {}
        }
    }
    if modes.is_empty() {
        return Err(bad(
            "(whole file)".into(),
            "no normal modes (dataset 55 or 2414 with analysis type 2)".into(),
        ));
    }
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let per = modes[0].3;
    let first: Vec<i64> = modes[0].4.iter().map(|n| n.label).collect();
    for m in &modes {
        if m.3 != per {
            return Err(bad(
                format!("line {}", m.5),
                format!("{} DOFs per node where the first mode has {per}", m.3),
            ));
        }
        if m.4.len() != first.len() || m.4.iter().zip(&first).any(|(a, b)| a.label != *b) {
            return Err(bad(
                format!("line {}", m.5),
                "the mode's nodes differ from the first mode's".into(),
            ));
        }
        if !(m.0.is_finite() && m.0 >= 0.0) {
            return Err(bad(format!("line {}", m.5), format!("frequency {} Hz", m.0)));
        }
    }
    let mut nodes = Vec::with_capacity(first.len());
    for &label in &first {
        let xyz = coords.get(&label).ok_or_else(|| {
            bad(
                format!("node {label}"),
                "has mode-shape values but no coordinates (dataset 15 or 2411)".into(),
            )
        })?;
        let id = u64::try_from(label).map_err(|_| bad(format!("node {label}"), "negative node label".into()))?;
        nodes.push((id, xyz.map(|x| x / fl)));
    }
    let dirs: &[Direction] = if per == 6 {
        &Direction::ALL
    } else {
        &Direction::TRANSLATIONS
    };
    let labels: Vec<Dof> = nodes.iter().flat_map(|n| Dof::of_point(n.0, dirs)).collect();
    let shape_scale = 1.0 / (fl * (fl / ff).sqrt());
    let mass_scale = fl / ff;
    let mut shapes = Mat::<f64>::zeros(labels.len(), modes.len());
    let (mut omega, mut zeta, mut mass) = (Vec::new(), Vec::new(), Vec::new());
    for (r, m) in modes.iter().enumerate() {
        for (k, nv) in m.4.iter().enumerate() {
            if nv.values.len() < per {
                return Err(bad(
                    format!("line {}, node {}", m.5, nv.label),
                    format!("{} values, needs {per}", nv.values.len()),
                ));
            }
            for (j, v) in nv.values.iter().take(per).enumerate() {
                // Rotations are rad per modal coordinate: only the mass part of the unit changes.
                let s = if j < 3 { shape_scale } else { shape_scale * fl };
                shapes[(k * per + j, r)] = v.re * s;
            }
        }
        let z = if m.2 > 0.0 {
            m.2
        } else if m.0 == 0.0 {
            0.0
        } else {
            default_zeta
        };
        if !(0.0..1.0).contains(&z) {
            return Err(bad(
                format!("line {}", m.5),
                format!("damping ratio {z} outside [0, 1)"),
            ));
        }
        omega.push(2.0 * std::f64::consts::PI * m.0);
        zeta.push(z);
        mass.push(if m.1 > 0.0 { m.1 * mass_scale } else { 1.0 });
    }
    let model_err = |source| IoError::Model {
        path: p.clone(),
        source,
    };
    let dofs = DofSet::new(labels, name).map_err(model_err)?;
    let model = ModalModel::new(name, dofs, shapes, omega, zeta, mass).map_err(model_err)?;
    Ok(ModalData { model, nodes })
}
