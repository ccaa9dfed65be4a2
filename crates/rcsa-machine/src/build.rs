//! Building a substructure's FE model and modal model from its description.

use std::collections::HashMap;

use rcsa_core::{Direction, ModalModel, PointKind, VirtualPoint};
use rcsa_fe::{
    modal_analysis, Assembled, BeamLine, BoxMesh, Damping, EigenSolver, Element, FeModel, Material, ModalOptions,
    Section, SPARSE_FROM,
};

use crate::error::{MachineError, Problem, Result};
use crate::pose::problem;
use crate::resolved::{PointSource, SubId};
use crate::schema::{BeamEnd, FeSpec, MaterialSpec, ModeSelection, RegionSpec, SubstructureSpec};
use crate::validate::Machine;

/// A substructure ready for coupling: its FE model (for references), node coordinates in its
/// body frame, and its (truncated) modal model at all nodal DOFs (at the DOFs its contacts
/// and points use, when it has residual flexibility).
#[derive(Debug, Clone)]
pub struct Substructure {
    /// Name.
    pub name: String,
    /// The FE model; `None` for a substructure known by modal data from a file.
    pub fe: Option<FeModel>,
    /// Solid (box) node ids and body-frame coordinates: the candidates for patches and tracks
    /// (every node of a modal-data file).
    pub solid_nodes: Vec<(u64, [f64; 3])>,
    /// All node ids and coordinates (solids and beams).
    pub nodes: Vec<(u64, [f64; 3])>,
    /// The modal basis of the FE model (for residuals and references): every mode when solved
    /// densely; for meshes of [`SPARSE_FROM`] free DOFs or more with a mode selection, the
    /// selected lowest modes from the sparse solver (such meshes are too large for a dense one).
    pub full_modal: ModalModel,
    /// The retained modes (none for a substructure known by FRFs only), with residual
    /// flexibility when the description asks for it; a model with residual flexibility holds
    /// only the DOFs of the nodes its contacts and points use ([`Interfaces`]).
    pub modal: ModalModel,
    /// For a substructure known by FRFs only: its receptances at the file's nodal DOFs.
    pub frf: Option<MeasuredFrf>,
}

/// The receptance matrix of an FRF-only substructure, in the file's axes, every entry present
/// (measured, reciprocal, or estimated when asked).
#[derive(Debug, Clone)]
pub struct MeasuredFrf {
    /// Receptances on the file's grid (or as measured), node ids as placed in the body.
    pub receptance: rcsa_core::FrfArray,
    /// The file's axes in the body frame (x_body = axes · x_file): the data stay in the file's
    /// axes, so a node may have any of its translations; each channel's direction is turned
    /// when the points are fitted.
    pub axes: [[f64; 3]; 3],
    /// Which entries are usable (row-major): given by the file or as a reciprocal; every entry
    /// once the estimate has filled the rest.
    pub measured: Vec<bool>,
    /// Whether the estimate filled the rest (then every entry is usable).
    pub estimated: bool,
    /// Interpolate onto a run's grid when it differs from the data's.
    pub interpolate: bool,
    /// The data file, for messages.
    pub source: String,
}

fn material(spec: &MaterialSpec, what: &str) -> std::result::Result<Material, String> {
    match spec {
        MaterialSpec::Named(n) if n == "steel" => Ok(Material::steel()),
        MaterialSpec::Named(n) if n == "cast_iron" => Ok(Material::cast_iron()),
        MaterialSpec::Named(n) => Err(format!(
            "{what}: unknown material `{n}`; use `steel`, `cast_iron` or explicit constants"
        )),
        MaterialSpec::Custom {
            youngs_modulus,
            poisson_ratio,
            density,
        } => Material::new(*youngs_modulus, *poisson_ratio, *density).map_err(|e| format!("{what}: {e}")),
    }
}

/// Coordinates rounded to 1 nm, for merging coincident nodes.
fn position_key(x: [f64; 3]) -> [i64; 3] {
    x.map(|v| (v * 1e9).round() as i64)
}

/// Whether `x` lies in the region (inclusive, with a tolerance relative to the region's size).
pub fn in_region(region: &RegionSpec, x: [f64; 3]) -> bool {
    let span = (0..3)
        .map(|a| region.max[a] - region.min[a])
        .fold(0.0f64, f64::max)
        .max(1.0);
    let tol = 1e-9 * span;
    (0..3).all(|a| x[a] >= region.min[a] - tol && x[a] <= region.max[a] + tol)
}

/// The nodes of one substructure that the machine's contacts and points can use: the only DOFs
/// its residual flexibility is formed at.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Interfaces {
    /// Contact sides' candidate regions and patch points' regions (body frame).
    pub regions: Vec<RegionSpec>,
    /// Points given by node id.
    pub nodes: Vec<u64>,
    /// Points given by a coordinate (their nearest node).
    pub near: Vec<[f64; 3]>,
}

impl Interfaces {
    /// What the contacts and points of machine `m` use of its substructure `s`.
    pub fn of(m: &Machine, s: SubId) -> Self {
        let mut out = Self::default();
        for k in m.contact_ids() {
            let (c, spec) = (m.contact(k), m.contact_spec(k));
            for (sub, side) in [(c.carriage, &spec.carriage), (c.track, &spec.track)] {
                if sub == s {
                    out.regions.push(side.region.clone());
                }
            }
        }
        for i in m.named_ids().filter(|&i| m.named(i).sub == s) {
            match &m.named(i).source {
                PointSource::Node(id) => out.nodes.push(*id),
                PointSource::Near { at, .. } => out.near.push(*at),
                PointSource::Patch { region, .. } => out.regions.push(region.clone()),
            }
        }
        out
    }

    /// Indices into `nodes` (ids and body-frame coordinates) of the nodes these interfaces use.
    fn used(&self, nodes: &[(u64, [f64; 3])]) -> Vec<usize> {
        let distance = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
        let mut used = vec![false; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            used[i] = self.nodes.contains(&n.0) || self.regions.iter().any(|r| in_region(r, n.1));
        }
        for &at in &self.near {
            let nearest =
                (0..nodes.len()).min_by(|&a, &b| distance(nodes[a].1, at).total_cmp(&distance(nodes[b].1, at)));
            if let Some(i) = nearest {
                used[i] = true;
            }
        }
        (0..nodes.len()).filter(|&i| used[i]).collect()
    }
}

/// Where a substructure's residual flexibility is formed: the model's DOFs at the nodes the
/// machine's contacts and points use (labels before any `file_frame`), and for a sparse-solved
/// model its assembled matrices, from which static solves give the flexibility of the modes it
/// never computed.
struct ResidualSite<'a> {
    at: Vec<rcsa_core::Dof>,
    sparse: Option<&'a Assembled>,
}

impl<'a> ResidualSite<'a> {
    /// The DOFs of `full` at the nodes (`nodes[i]`, at `placed[i]` in the body frame) that
    /// `interfaces` use.
    fn new(
        full: &ModalModel,
        nodes: &[(u64, [f64; 3])],
        placed: &[(u64, [f64; 3])],
        interfaces: &Interfaces,
        sparse: Option<&'a Assembled>,
    ) -> Self {
        let ids: std::collections::HashSet<u64> = interfaces.used(placed).into_iter().map(|i| nodes[i].0).collect();
        let at = full.dofs().iter().filter(|d| ids.contains(&d.point)).copied().collect();
        Self { at, sparse }
    }

    /// As [`ResidualSite::new`] for nodes from a file that `file_frame` places.
    fn placed(
        spec: &SubstructureSpec,
        full: &ModalModel,
        nodes: &[(u64, [f64; 3])],
        interfaces: &Interfaces,
        sparse: Option<&'a Assembled>,
        path: &str,
        file: &str,
    ) -> Result<Self> {
        let placed = nodes
            .iter()
            .map(|&n| placed_node(spec, n, path, file))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self::new(full, nodes, &placed, interfaces, sparse))
    }
}

/// Builds substructure `index` of a validated description. `interfaces` are the nodes the
/// machine's contacts and points use on it ([`Interfaces::of`]), where its residual
/// flexibility is formed.
pub fn build_substructure(
    spec: &SubstructureSpec,
    index: usize,
    default_zeta: f64,
    interfaces: &Interfaces,
    file: &str,
) -> Result<Substructure> {
    let path = format!("substructures[{index}]");
    let fail = |p: String, message: String| {
        MachineError::Invalid(vec![Problem {
            file: file.into(),
            path: p,
            line: None,
            message,
        }])
    };
    if let Some(ms) = &spec.modal {
        return place(
            spec,
            from_modal_file(spec, ms, &path, default_zeta, interfaces, file)?,
            &path,
            file,
        );
    }
    if let Some(mx) = &spec.matrices {
        return place(
            spec,
            from_matrices(spec, mx, &path, default_zeta, interfaces, file)?,
            &path,
            file,
        );
    }
    if let Some(fr) = &spec.frf {
        return from_frf_file(spec, fr, &path, default_zeta, file);
    }
    let fe_spec: &FeSpec = spec
        .fe
        .as_ref()
        .ok_or_else(|| fail(path.clone(), "no `fe`, `modal`, `matrices` or `frf` source".into()))?;
    // Errors of the FE code here come from this substructure's `fe` description, so they are
    // reported at its path, as bad input.
    let in_fe = |e: rcsa_fe::FeError| fail(format!("{path}.fe"), e.to_string());
    let default_mat = material(&fe_spec.material, &spec.name).map_err(|m| fail(format!("{path}.fe.material"), m))?;
    let mut fe = FeModel::new(&spec.name);
    let mut next_id = 1u64;
    let mut solid_nodes = Vec::new();
    let mut by_position: HashMap<[i64; 3], u64> = HashMap::new();
    for (b, bx) in fe_spec.boxes.iter().enumerate() {
        let mat = match &bx.material {
            Some(m) => material(m, &spec.name).map_err(|m| fail(format!("{path}.fe.boxes[{b}].material"), m))?,
            None => default_mat,
        };
        let mesh = BoxMesh::new(bx.origin, bx.size, bx.divisions, next_id);
        next_id += mesh.nodes.len() as u64;
        // Boxes that touch share their coincident nodes, so a model built of several boxes is
        // one connected solid (conforming faces are the user's responsibility).
        let mut remap = HashMap::new();
        for &(id, x) in &mesh.nodes {
            match by_position.get(&position_key(x)) {
                Some(&existing) => {
                    remap.insert(id, existing);
                }
                None => {
                    fe.add_node(id, x).map_err(in_fe)?;
                    by_position.insert(position_key(x), id);
                    solid_nodes.push((id, x));
                }
            }
        }
        for hex in &mesh.hexes {
            let nodes = hex.map(|n| *remap.get(&n).unwrap_or(&n));
            fe.add_element(Element::Hex8 { nodes, material: mat }).map_err(in_fe)?;
        }
    }
    let mut beam_ends = HashMap::new();
    let mut beam_nodes: Vec<(u64, [f64; 3])> = Vec::new();
    for (b, bm) in fe_spec.beams.iter().enumerate() {
        let mat = match &bm.material {
            Some(m) => material(m, &spec.name).map_err(|m| fail(format!("{path}.fe.beams[{b}].material"), m))?,
            None => default_mat,
        };
        let mut line = BeamLine::new(bm.from, bm.to, bm.elements, next_id);
        next_id += line.nodes.len() as u64;
        // Beams meeting at an end point share that node (a spindle and its tool, say).
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-9 * (1.0 + a[k].abs()));
        for end in [0, line.nodes.len() - 1] {
            let x = line.nodes[end].1;
            if let Some(&(id, _)) = beam_nodes.iter().find(|n: &&(u64, [f64; 3])| close(n.1, x)) {
                let old = line.nodes[end].0;
                line.nodes[end].0 = id;
                for e in &mut line.elements {
                    for n in e.iter_mut() {
                        if *n == old {
                            *n = id;
                        }
                    }
                }
            }
        }
        beam_nodes.extend(line.nodes.iter().copied());
        // Any vector not along the beam fixes the section axes (round sections: irrelevant).
        let d = [bm.to[0] - bm.from[0], bm.to[1] - bm.from[1], bm.to[2] - bm.from[2]];
        let orientation = if d[0].abs() < 0.9 * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        fe.add_beam_line(&line, mat, Section::circle(bm.diameter), orientation)
            .map_err(in_fe)?;
        beam_ends.insert(
            bm.name.as_str(),
            (line.nodes[0], *line.nodes.last().expect("a beam line has nodes")),
        );
    }
    for (l, link) in fe_spec.links.iter().enumerate() {
        let lp = format!("{path}.fe.links[{l}]");
        let (start, end) = beam_ends[link.beam.as_str()];
        let node = if link.end == BeamEnd::Start { start } else { end };
        let patch: Vec<(u64, [f64; 3])> = solid_nodes
            .iter()
            .copied()
            .filter(|n| in_region(&link.region, n.1))
            .collect();
        if patch.is_empty() {
            return Err(fail(
                format!("{lp}.region"),
                format!("no solid node of `{}` lies in the link region", spec.name),
            ));
        }
        let vp = VirtualPoint::new(&format!("{lp} patch"), 0, node.1, PointKind::Rigid, &patch, None)
            .map_err(|e| fail(format!("{lp}.region"), e.to_string()))?;
        let (k, kr) = (link.stiffness, link.rotational_stiffness);
        fe.add_element(Element::PatchLink {
            node: node.0,
            patch: vp,
            stiffness: [k, k, k, kr, kr, kr],
        })
        .map_err(in_fe)?;
    }
    for (x, region) in fe_spec.fixed.iter().enumerate() {
        let ids: Vec<u64> = fe.nodes().filter(|n| in_region(region, n.1)).map(|n| n.0).collect();
        if ids.is_empty() {
            return Err(fail(
                format!("{path}.fe.fixed[{x}]"),
                format!("no node of `{}` lies in the fixed region", spec.name),
            ));
        }
        fe.fix(&ids, &Direction::ALL).map_err(in_fe)?;
    }
    if !fe_spec.fixed.is_empty() && fe.nodes().all(|n| fe_spec.fixed.iter().any(|r| in_region(r, n.1))) {
        return Err(fail(
            format!("{path}.fe.fixed"),
            format!(
                "the fixed regions hold every node of `{}`: nothing is left to move",
                spec.name
            ),
        ));
    }
    let zeta = spec.modal_damping.unwrap_or(default_zeta);
    fe.set_damping(Damping::Modal { zeta }).map_err(in_fe)?;
    let selection = spec.modes.as_ref().map(|m| (m.count, m.up_to_hz));
    let asm = fe.assemble().map_err(in_fe)?;
    let sparse = asm.nfree() >= SPARSE_FROM && selection.is_some_and(|(c, f)| c.is_some() || f.is_some());
    let full_modal = match selection {
        // Large meshes with a selection: only the selected lowest modes, by the sparse solver.
        Some((max_modes, up_to_hz)) if sparse => modal_analysis(
            &fe,
            &ModalOptions {
                max_modes,
                up_to_hz,
                solver: EigenSolver::Sparse,
                ..Default::default()
            },
        )
        .map_err(in_fe)?,
        _ => modal_analysis(
            &fe,
            &ModalOptions {
                solver: EigenSolver::Dense,
                ..Default::default()
            },
        )
        .map_err(in_fe)?,
    };
    // A connected free model has 6 rigid-body modes and a fixed one none; more means a part of
    // the model floats (a beam with no link, boxes that do not touch).
    let expected = if fe_spec.fixed.is_empty() { 6 } else { 0 };
    if full_modal.rigid_mode_count() > expected {
        return Err(fail(
            format!("{path}.fe"),
            format!(
                "`{}` has {} rigid-body modes where a connected model has {expected}: part of it is not connected \
                 (link every beam to a solid, or join beams at a shared end point)",
                spec.name,
                full_modal.rigid_mode_count()
            ),
        ));
    }
    let nodes: Vec<(u64, [f64; 3])> = fe.nodes().collect();
    let site = ResidualSite::new(&full_modal, &nodes, &nodes, interfaces, sparse.then_some(&asm));
    let modal = selected_modes(spec, &full_modal, site, &path, file)?;
    Ok(Substructure {
        name: spec.name.clone(),
        fe: Some(fe),
        solid_nodes,
        nodes,
        full_modal,
        modal,
        frf: None,
    })
}

/// A substructure from a modal-data file, resolved against the machine file's directory.
fn from_modal_file(
    spec: &SubstructureSpec,
    ms: &crate::schema::ModalSourceSpec,
    path: &str,
    default_zeta: f64,
    interfaces: &Interfaces,
    file: &str,
) -> Result<Substructure> {
    let (key, name) = match (&ms.uff, &ms.json) {
        (Some(u), _) => ("uff", u),
        (None, Some(j)) => ("json", j),
        (None, None) => return Err(problem(file, format!("{path}.modal"), "no `uff` or `json` file".into())),
    };
    let fail = |message: String| problem(file, format!("{path}.modal.{key}"), message);
    let base = std::path::Path::new(file).parent().unwrap_or(std::path::Path::new(""));
    let data_path = base.join(name);
    let zeta = spec.modal_damping.unwrap_or(default_zeta);
    let data = if key == "uff" {
        rcsa_io::read_uff_modal(&data_path, &spec.name, zeta)
    } else {
        rcsa_io::read_modal_json(&data_path, &spec.name, zeta)
    }
    .map_err(|e| fail(e.to_string()))?;
    let full = data.model;
    match &spec.modes {
        Some(ModeSelection { count: Some(n), .. }) if *n > full.nmodes() => {
            return Err(problem(
                file,
                format!("{path}.modes.count"),
                format!(
                    "`{}` asks for {n} modes; {} has {}",
                    spec.name,
                    data_path.display(),
                    full.nmodes()
                ),
            ));
        }
        _ => {}
    }
    let site = ResidualSite::placed(spec, &full, &data.nodes, interfaces, None, path, file)?;
    let modal = selected_modes(spec, &full, site, path, file)?;
    Ok(Substructure {
        name: spec.name.clone(),
        fe: None,
        solid_nodes: data.nodes.clone(),
        nodes: data.nodes,
        full_modal: full,
        modal,
        frf: None,
    })
}

/// A substructure from FE matrices in Matrix Market files, analysed like a built-in model.
fn from_matrices(
    spec: &SubstructureSpec,
    mx: &crate::schema::MatricesSpec,
    path: &str,
    default_zeta: f64,
    interfaces: &Interfaces,
    file: &str,
) -> Result<Substructure> {
    let fail = |key: &str, message: String| problem(file, format!("{path}.matrices.{key}"), message);
    let base = std::path::Path::new(file).parent().unwrap_or(std::path::Path::new(""));
    let k = rcsa_io::read_matrix_market(&base.join(&mx.stiffness)).map_err(|e| fail("stiffness", e.to_string()))?;
    let m = rcsa_io::read_matrix_market(&base.join(&mx.mass)).map_err(|e| fail("mass", e.to_string()))?;
    if k.n != m.n {
        return Err(fail(
            "mass",
            format!("{} × {0} mass for a {} × {1} stiffness", m.n, k.n),
        ));
    }
    let dofs = rcsa_io::read_dof_map(&base.join(&mx.dofs), k.n).map_err(|e| fail("dofs", e.to_string()))?;
    let all_nodes = rcsa_io::read_nodes_csv(&base.join(&mx.nodes)).map_err(|e| fail("nodes", e.to_string()))?;
    let mut ids: Vec<u64> = dofs.iter().map(|d| d.point).collect();
    ids.sort_unstable();
    ids.dedup();
    let nodes: Vec<(u64, [f64; 3])> = ids
        .iter()
        .map(|id| {
            all_nodes
                .iter()
                .find(|n| n.0 == *id)
                .copied()
                .ok_or_else(|| fail("nodes", format!("node {id} of the DOF map has no coordinates")))
        })
        .collect::<Result<_>>()?;
    let zeta = spec.modal_damping.unwrap_or(default_zeta);
    let selection = spec.modes.as_ref().map(|s| (s.count, s.up_to_hz));
    // As for built-in meshes: large models with a selection go to the sparse solver.
    let sparse = k.n >= SPARSE_FROM && selection.is_some();
    let options = ModalOptions {
        max_modes: if sparse { selection.and_then(|s| s.0) } else { None },
        up_to_hz: if sparse { selection.and_then(|s| s.1) } else { None },
        solver: if sparse {
            EigenSolver::Sparse
        } else {
            EigenSolver::Dense
        },
        ..Default::default()
    };
    let residual = sparse && spec.modes.as_ref().is_some_and(|s| s.residual);
    // The matrices are kept only when a residual will be formed from them.
    let asm = residual.then(|| Assembled {
        free: dofs.clone(),
        all: dofs.clone(),
        k: k.entries.clone(),
        m: m.entries.clone(),
        c: Vec::new(),
    });
    let full = rcsa_fe::modal_analysis_of_matrices(
        &spec.name,
        &dofs,
        k.entries,
        m.entries,
        Damping::Modal { zeta },
        &options,
    )?;
    let site = ResidualSite::placed(spec, &full, &nodes, interfaces, asm.as_ref(), path, file)?;
    let modal = selected_modes(spec, &full, site, path, file)?;
    Ok(Substructure {
        name: spec.name.clone(),
        fe: None,
        solid_nodes: nodes.clone(),
        nodes,
        full_modal: full,
        modal,
        frf: None,
    })
}

/// A substructure known by FRFs only, placed by `file_frame` and completed by the cross
/// estimate when asked.
fn from_frf_file(
    spec: &SubstructureSpec,
    fr: &crate::schema::FrfSpec,
    path: &str,
    default_zeta: f64,
    file: &str,
) -> Result<Substructure> {
    let fail = |key: &str, message: String| problem(file, format!("{path}.frf.{key}"), message);
    let base = std::path::Path::new(file).parent().unwrap_or(std::path::Path::new(""));
    let data_path = base.join(&fr.file);
    let data = rcsa_io::read_frf_matrix(&data_path).map_err(|e| fail("file", e.to_string()))?;
    let mut nodes = data.nodes.clone();
    if let Some(np) = &fr.nodes {
        nodes = rcsa_io::read_nodes_csv(&base.join(np)).map_err(|e| fail("nodes", e.to_string()))?;
    }
    if nodes.is_empty() {
        return Err(fail(
            "nodes",
            format!(
                "{} holds no node coordinates; give `nodes:` (CSV node,x,y,z)",
                data_path.display()
            ),
        ));
    }
    let mut frf = data.frf;
    let mut measured = data.measured;
    let mut estimated = false;
    if let Some(ce) = &fr.cross_estimate {
        let zeta = spec.modal_damping.unwrap_or(default_zeta);
        let omega: Vec<f64> = ce.modes_hz.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
        let zetas = ce.damping.clone().unwrap_or_else(|| vec![zeta; omega.len()]);
        // `build_substructure` is public and may see a description `validate` never checked.
        let refs: Vec<rcsa_core::Dof> = ce
            .references
            .iter()
            .enumerate()
            .map(|(i, d)| {
                Direction::parse(&d.direction)
                    .map(|dir| rcsa_core::Dof::new(d.node, dir))
                    .ok_or_else(|| {
                        fail(
                            &format!("cross_estimate.references[{i}].direction"),
                            format!("unknown direction `{}`; use x, y, z, rx, ry or rz", d.direction),
                        )
                    })
            })
            .collect::<Result<_>>()?;
        let est = rcsa_core::estimate_cross_receptances(&frf, &measured, &refs, &omega, &zetas)
            .map_err(|e| fail("cross_estimate", format!("{}: {e}", data_path.display())))?;
        frf = est.receptance;
        estimated = true;
    }
    // file_frame: node ids offset and coordinates R x + t; the receptances keep the file's
    // axes (R is applied to each channel's direction instead, see `MeasuredFrf::axes`).
    let mut axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if let Some(ff) = &spec.file_frame {
        let shifted = |id| offset_id(id, ff.node_offset.unwrap_or(0), path, file);
        let r = ff
            .rotation
            .unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        let t = ff.translation.unwrap_or([0.0; 3]);
        for n in nodes.iter_mut() {
            n.0 = shifted(n.0)?;
            n.1 = [0, 1, 2].map(|i| (0..3).map(|k| r[i][k] * n.1[k]).sum::<f64>() + t[i]);
        }
        let labels: Vec<rcsa_core::Dof> = frf
            .outputs()
            .iter()
            .map(|d| Ok(rcsa_core::Dof::new(shifted(d.point)?, d.dir)))
            .collect::<Result<_>>()?;
        let set = rcsa_core::DofSet::new(labels, &spec.name)?;
        frf = rcsa_core::FrfArray::from_data(frf.grid().clone(), set.clone(), set, frf.data().to_vec())?;
        axes = r;
    }
    if estimated {
        measured.iter_mut().for_each(|m| *m = true);
    }
    let modal = ModalModel::new(
        &spec.name,
        frf.outputs().clone(),
        faer::Mat::zeros(frf.outputs().len(), 0),
        vec![],
        vec![],
        vec![],
    )?;
    Ok(Substructure {
        name: spec.name.clone(),
        fe: None,
        solid_nodes: nodes.clone(),
        nodes,
        full_modal: modal.clone(),
        modal,
        frf: Some(MeasuredFrf {
            receptance: frf,
            axes,
            measured,
            estimated,
            interpolate: fr.interpolate,
            source: data_path.display().to_string(),
        }),
    })
}

/// `id` + the `file_frame` node offset, or an error naming the offset when it overflows.
fn offset_id(id: u64, offset: u64, path: &str, file: &str) -> Result<u64> {
    id.checked_add(offset).ok_or_else(|| {
        problem(
            file,
            format!("{path}.file_frame.node_offset"),
            format!("node {id} + {offset} overflows a node id"),
        )
    })
}

/// A file's node (id, coordinates) as `file_frame` places it in the body: id + offset, R x + t.
fn placed_node(spec: &SubstructureSpec, node: (u64, [f64; 3]), path: &str, file: &str) -> Result<(u64, [f64; 3])> {
    let Some(ff) = &spec.file_frame else {
        return Ok(node);
    };
    let r = ff
        .rotation
        .unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let t = ff.translation.unwrap_or([0.0; 3]);
    let x = [0, 1, 2].map(|i| (0..3).map(|k| r[i][k] * node.1[k]).sum::<f64>() + t[i]);
    Ok((offset_id(node.0, ff.node_offset.unwrap_or(0), path, file)?, x))
}

/// Applies `file_frame` to a substructure read from files: node ids offset, coordinates
/// R x + t, mode-shape rows rotated by R.
fn place(spec: &SubstructureSpec, mut sub: Substructure, path: &str, file: &str) -> Result<Substructure> {
    let Some(ff) = &spec.file_frame else {
        return Ok(sub);
    };
    let shifted = |id| offset_id(id, ff.node_offset.unwrap_or(0), path, file);
    let r = ff
        .rotation
        .unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let map = |nodes: &mut Vec<(u64, [f64; 3])>| -> Result<()> {
        for n in nodes.iter_mut() {
            *n = placed_node(spec, *n, path, file)?;
        }
        Ok(())
    };
    map(&mut sub.nodes)?;
    map(&mut sub.solid_nodes)?;
    let moved = |m: &ModalModel| -> Result<ModalModel> {
        let labels: Vec<rcsa_core::Dof> = m
            .dofs()
            .iter()
            .map(|d| Ok(rcsa_core::Dof::new(shifted(d.point)?, d.dir)))
            .collect::<Result<_>>()?;
        let relabelled = m.relabelled(rcsa_core::DofSet::new(labels, &spec.name)?)?;
        crate::pose::rotate_rows(&relabelled, &r)
    };
    sub.full_modal = moved(&sub.full_modal)?;
    sub.modal = moved(&sub.modal)?;
    Ok(sub)
}

/// The most DOFs a substructure's residual flexibility is formed at: a dense matrix over the
/// DOFs its contacts and points use (8 · n² bytes, 288 MB at this limit).
pub const RESIDUAL_DOF_LIMIT: usize = 6000;

/// The modes `spec.modes` keeps of `full` (all of them without a selection), with the
/// residual flexibility of the others when the selection asks for it, formed at `site`'s DOFs
/// only and the model then restricted to them: summed over the modes left out of a complete
/// basis (or of a file's modes), or for a sparse-solved model by static solves.
fn selected_modes(
    spec: &SubstructureSpec,
    full: &ModalModel,
    site: ResidualSite<'_>,
    path: &str,
    file: &str,
) -> Result<ModalModel> {
    let all = 0..full.nmodes();
    let kept: Vec<usize> = match &spec.modes {
        Some(ModeSelection { count: Some(n), .. }) => all.take(*n).collect(),
        Some(ModeSelection { up_to_hz: Some(f), .. }) => {
            let w = 2.0 * std::f64::consts::PI * f;
            all.filter(|&r| full.omega()[r] <= w).collect()
        }
        _ => all.collect(),
    };
    let modal = full.select_modes(&kept)?;
    if !spec.modes.as_ref().is_some_and(|m| m.residual) {
        return Ok(modal);
    }
    let fail = |message: String| problem(file, format!("{path}.modes.residual"), message);
    let at = &site.at;
    if at.is_empty() {
        return Err(fail(format!(
            "no contact or point of the machine uses a node of `{}`, so there is no DOF to form its \
             residual flexibility at",
            spec.name
        )));
    }
    if at.len() > RESIDUAL_DOF_LIMIT {
        return Err(fail(format!(
            "the contacts and points of `{}` use {} of its DOFs; residual flexibility is formed \
             densely at them, for at most {RESIDUAL_DOF_LIMIT}: narrow the contact regions",
            spec.name,
            at.len()
        )));
    }
    let residual = match site.sparse {
        Some(asm) => rcsa_fe::missing_mode_flexibility(&spec.name, asm, &modal, at).map_err(|e| fail(e.to_string()))?,
        None => {
            let mut is_kept = vec![false; full.nmodes()];
            kept.iter().for_each(|&r| is_kept[r] = true);
            let dropped: Vec<usize> = (0..full.nmodes()).filter(|&r| !is_kept[r]).collect();
            if dropped.iter().all(|&r| full.omega()[r] == 0.0) {
                return Err(fail(format!(
                    "`{}` keeps all {} modes it has, so there is no residual to add",
                    spec.name,
                    full.nmodes()
                )));
            }
            full.restricted(at)?.static_flexibility(&dropped)?
        }
    };
    Ok(modal.restricted(at)?.with_residual(residual)?)
}

/// Checks that `subs` are `m`'s substructures as [`build_all`] builds them: one per entry of the
/// description, in its order, with its names. The functions that take both index one by the
/// other, so each public one checks first rather than panic on a mismatched pair.
pub(crate) fn check_built(m: &Machine, subs: &[Substructure]) -> Result<()> {
    let (specs, file) = (&m.file.substructures, m.source());
    if subs.len() != specs.len() {
        return Err(problem(
            file,
            "substructures".into(),
            format!(
                "{} built substructures given for the machine's {}: build them from this machine \
                 (`build_all`)",
                subs.len(),
                specs.len()
            ),
        ));
    }
    if let Some(i) = (0..subs.len()).find(|&i| subs[i].name != specs[i].name) {
        return Err(problem(
            file,
            format!("substructures[{i}]"),
            format!(
                "built substructure {i} is `{}` where the machine has `{}`: build them from this \
                 machine (`build_all`)",
                subs[i].name, specs[i].name
            ),
        ));
    }
    Ok(())
}

/// Builds every substructure of a validated machine, in description order. Fails, naming the
/// substructure, when the description's grid starts at 0 Hz and a substructure has rigid-body
/// modes (infinite receptance there): validation cannot know that before the modes are solved,
/// and every sweep would fail on it later.
pub fn build_all(m: &Machine) -> Result<Vec<Substructure>> {
    build_all_telling(m, |_| {})
}

/// [`build_all`], calling `starting(i)` before substructure `i` is built (a caller shows what a
/// long modal analysis is working on).
pub fn build_all_telling(m: &Machine, mut starting: impl FnMut(SubId)) -> Result<Vec<Substructure>> {
    let file = m.source();
    let subs: Vec<Substructure> = m
        .substructure_ids()
        .map(|s| {
            starting(s);
            build_substructure(
                m.substructure(s),
                s.index(),
                m.file.modal_damping,
                &Interfaces::of(m, s),
                file,
            )
        })
        .collect::<Result<_>>()?;
    if m.file.frequency.start_hz == 0.0 {
        if let Some((i, s)) = subs.iter().enumerate().find(|(_, s)| s.modal.rigid_mode_count() > 0) {
            return Err(problem(
                file,
                "frequency.start_hz".into(),
                format!(
                    "the grid starts at 0 Hz, but substructure `{}` (substructures[{i}]) has {} \
                     rigid-body mode(s), whose receptance is infinite there: start the grid above 0 Hz",
                    s.name,
                    s.modal.rigid_mode_count()
                ),
            ));
        }
    }
    Ok(subs)
}
