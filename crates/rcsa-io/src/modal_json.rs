//! The JSON modal-data format `rcsa-modal-1`: nodes with positions and mode shapes from any FE
//! code, so a substructure need not be meshed by rcsa (see docs/modal-format.md).
//!
//! ```json
//! {
//!   "format": "rcsa-modal-1",
//!   "name": "housing",
//!   "dofs_per_node": 3,
//!   "nodes": [ { "id": 1, "position": [0.0, 0.0, 0.0] }, ... ],
//!   "modes": [
//!     { "frequency_hz": 0.0, "shape": [ux1, uy1, uz1, ux2, ...] },
//!     { "frequency_hz": 412.5, "damping_ratio": 0.02, "modal_mass": 1.0, "shape": [...] }
//!   ]
//! }
//! ```
//!
//! SI units and the body frame of the substructure; shapes list each node's DOFs in node order
//! (ux, uy, uz, then rx, ry, rz when `dofs_per_node` is 6). `modal_mass` defaults to 1 (mass-
//! normalised shapes); a missing `damping_ratio` takes the caller's default (0 for rigid-body
//! modes, `frequency_hz` = 0). Modes must be in ascending frequency order. Numbers are read with
//! serde_json's `float_roundtrip` parser: the default fast path is off by an ulp now and then,
//! which the round-trip test caught.

use std::collections::HashSet;
use std::path::Path;

use faer::Mat;
use rcsa_core::{Direction, Dof, DofSet, ModalModel};
use serde::{Deserialize, Serialize};

use crate::error::{IoError, Result};

/// The format tag every file carries.
pub const FORMAT: &str = "rcsa-modal-1";

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    format: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    name: Option<String>,
    dofs_per_node: u8,
    nodes: Vec<NodeDoc>,
    modes: Vec<ModeDoc>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeDoc {
    id: u64,
    position: [f64; 3],
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModeDoc {
    frequency_hz: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    damping_ratio: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    modal_mass: Option<f64>,
    shape: Vec<f64>,
}

/// A substructure known by modal data: its model at every node DOF and the node positions.
#[derive(Debug, Clone)]
pub struct ModalData {
    /// The modal model (DOF labels: node id × direction).
    pub model: ModalModel,
    /// Node ids and body-frame positions (m), in file order.
    pub nodes: Vec<(u64, [f64; 3])>,
}

/// Reads a modal-data file. `name` names the model (the file's own `name` is informative);
/// `default_zeta` is the damping ratio of flexible modes that give none.
pub fn read_modal_json(path: &Path, name: &str, default_zeta: f64) -> Result<ModalData> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| IoError::File {
        path: p.clone(),
        source,
    })?;
    parse_modal_json(&text, &p, name, default_zeta)
}

/// [`read_modal_json`] on text already in memory; `path` is used in errors only.
pub fn parse_modal_json(text: &str, path: &str, name: &str, default_zeta: f64) -> Result<ModalData> {
    let doc: FileDoc = serde_json::from_str(text).map_err(|e| IoError::Syntax {
        path: path.into(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let bad = |location: String, message: String| IoError::Invalid {
        path: path.into(),
        location,
        message,
    };
    if doc.format != FORMAT {
        return Err(bad(
            "format".into(),
            format!("`{}` is not a known format; expected `{FORMAT}`", doc.format),
        ));
    }
    let dirs: &[Direction] = match doc.dofs_per_node {
        3 => &Direction::TRANSLATIONS,
        6 => &Direction::ALL,
        n => return Err(bad("dofs_per_node".into(), format!("must be 3 or 6, not {n}"))),
    };
    if doc.nodes.is_empty() {
        return Err(bad("nodes".into(), "no nodes".into()));
    }
    let mut seen = HashSet::new();
    for (i, n) in doc.nodes.iter().enumerate() {
        if !seen.insert(n.id) {
            return Err(bad(format!("nodes[{i}].id"), format!("node {} appears twice", n.id)));
        }
        if n.position.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("nodes[{i}].position"), "not finite".into()));
        }
    }
    if doc.modes.is_empty() {
        return Err(bad("modes".into(), "no modes".into()));
    }
    if !(0.0..1.0).contains(&default_zeta) {
        return Err(bad(
            "(default damping)".into(),
            format!("ratio {default_zeta} outside [0, 1)"),
        ));
    }
    let ndof = doc.nodes.len() * dirs.len();
    let mut omega = Vec::with_capacity(doc.modes.len());
    let mut zeta = Vec::with_capacity(doc.modes.len());
    let mut mass = Vec::with_capacity(doc.modes.len());
    let mut shapes = Mat::<f64>::zeros(ndof, doc.modes.len());
    let mut last_hz = 0.0;
    for (r, mode) in doc.modes.iter().enumerate() {
        let at = |field: &str| format!("modes[{r}].{field}");
        let f = mode.frequency_hz;
        if !(f.is_finite() && f >= 0.0) {
            return Err(bad(at("frequency_hz"), format!("{f} is not a frequency ≥ 0 Hz")));
        }
        if f < last_hz {
            return Err(bad(
                at("frequency_hz"),
                format!("{f} Hz is below the previous mode's {last_hz} Hz; list modes in ascending order"),
            ));
        }
        last_hz = f;
        let z = match mode.damping_ratio {
            Some(z) if !(0.0..1.0).contains(&z) => {
                return Err(bad(at("damping_ratio"), format!("{z} is outside [0, 1)")));
            }
            Some(z) => z,
            None if f == 0.0 => 0.0,
            None => default_zeta,
        };
        let mm = mode.modal_mass.unwrap_or(1.0);
        if !(mm.is_finite() && mm > 0.0) {
            return Err(bad(at("modal_mass"), format!("{mm} is not a positive mass")));
        }
        if mode.shape.len() != ndof {
            return Err(bad(
                at("shape"),
                format!(
                    "{} values for {} nodes × {} DOFs = {ndof}",
                    mode.shape.len(),
                    doc.nodes.len(),
                    dirs.len()
                ),
            ));
        }
        if let Some(i) = mode.shape.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("modes[{r}].shape[{i}]"), "not finite".into()));
        }
        for (i, &v) in mode.shape.iter().enumerate() {
            shapes[(i, r)] = v;
        }
        omega.push(2.0 * std::f64::consts::PI * f);
        zeta.push(z);
        mass.push(mm);
    }
    let labels: Vec<Dof> = doc.nodes.iter().flat_map(|n| Dof::of_point(n.id, dirs)).collect();
    let model_err = |source| IoError::Model {
        path: path.into(),
        source,
    };
    let dofs = DofSet::new(labels, name).map_err(model_err)?;
    let model = ModalModel::new(name, dofs, shapes, omega, zeta, mass).map_err(model_err)?;
    Ok(ModalData {
        model,
        nodes: doc.nodes.iter().map(|n| (n.id, n.position)).collect(),
    })
}

/// Writes `model` at `nodes` as a modal-data file (temporary file, then rename). Every node
/// must carry the same DOFs in the model: the 3 translations, or all 6 DOFs.
pub fn write_modal_json(path: &Path, model: &ModalModel, nodes: &[(u64, [f64; 3])]) -> Result<()> {
    let p = path.display().to_string();
    let bad = |location: String, message: String| IoError::Invalid {
        path: p.clone(),
        location,
        message,
    };
    let has = |id: u64, d: Direction| model.dofs().position(&Dof::new(id, d)).is_some();
    let six = nodes.first().is_some_and(|n| has(n.0, Direction::Rx));
    let dirs: &[Direction] = if six { &Direction::ALL } else { &Direction::TRANSLATIONS };
    let mut rows = Vec::with_capacity(nodes.len() * dirs.len());
    for &(id, _) in nodes {
        for &d in dirs {
            rows.push(model.dofs().position(&Dof::new(id, d)).ok_or_else(|| {
                bad(
                    format!("node {id}"),
                    format!("the model has no {d} at node {id} (every node needs the same DOFs)"),
                )
            })?);
        }
        if !six && has(id, Direction::Rx) {
            return Err(bad(
                format!("node {id}"),
                "has rotations while the first node has none (mixed DOFs per node)".into(),
            ));
        }
    }
    let s = model.shapes();
    let doc = FileDoc {
        format: FORMAT.into(),
        name: Some(model.name().into()),
        dofs_per_node: dirs.len() as u8,
        nodes: nodes.iter().map(|&(id, position)| NodeDoc { id, position }).collect(),
        modes: (0..model.nmodes())
            .map(|r| ModeDoc {
                frequency_hz: model.omega()[r] / (2.0 * std::f64::consts::PI),
                damping_ratio: Some(model.zeta()[r]),
                modal_mass: (model.modal_mass()[r] != 1.0).then_some(model.modal_mass()[r]),
                shape: rows.iter().map(|&i| s[(i, r)]).collect(),
            })
            .collect(),
    };
    let bytes = serde_json::to_vec(&doc).map_err(|e| IoError::File {
        path: p.clone(),
        source: std::io::Error::other(e),
    })?;
    crate::atomic::write_atomic(path, &bytes)
}
