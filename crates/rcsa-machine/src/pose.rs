//! Kinematics and one-shot coupling at a pose: body frames from axis values, the track nodes in
//! each contact window, virtual points on both sides, and the coupled receptance at the outputs.

use std::collections::BTreeMap;

use faer::Mat;
use rcsa_core::{
    ContactPair, CoupledFrf, CouplingOptions, CouplingPlan, Direction, Dof, DofSet, FrequencyGrid, FrfArray, Joint,
    JointDirection, ModalModel, OutputRef, PointKind, PointRef, VirtualPoint,
};

use crate::build::{in_region, Substructure};
use crate::error::{MachineError, Problem, Result};
use crate::labels::PointLabels;
use crate::schema::{DirectionLaw, MachineFile};
use crate::validate::Machine;

/// A rigid placement: x_machine = r · x_body + t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Rotation (body → machine).
    pub r: [[f64; 3]; 3],
    /// Translation (m).
    pub t: [f64; 3],
}

impl Frame {
    /// The identity.
    pub const IDENTITY: Frame = Frame {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// Maps a body point to the machine frame.
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let mut y = self.t;
        for i in 0..3 {
            for j in 0..3 {
                y[i] += self.r[i][j] * x[j];
            }
        }
        y
    }

    /// Maps a machine point to the body frame.
    pub fn inverse_apply(&self, y: [f64; 3]) -> [f64; 3] {
        let d = [y[0] - self.t[0], y[1] - self.t[1], y[2] - self.t[2]];
        let mut x = [0.0; 3];
        for i in 0..3 {
            for j in 0..3 {
                x[i] += self.r[j][i] * d[j];
            }
        }
        x
    }

    /// self ∘ other (apply `other` first).
    pub fn then(&self, inner: &Frame) -> Frame {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| self.r[i][k] * inner.r[k][j]).sum();
            }
        }
        Frame {
            r,
            t: self.apply(inner.t),
        }
    }

    /// Rotation by `angle` (rad) about the line through `p` along unit `n` (right-hand rule).
    pub fn rotation_about(p: [f64; 3], n: [f64; 3], angle: f64) -> Frame {
        let (c, s) = (angle.cos(), angle.sin());
        let [x, y, z] = n;
        let r = [
            [
                c + x * x * (1.0 - c),
                x * y * (1.0 - c) - z * s,
                x * z * (1.0 - c) + y * s,
            ],
            [
                y * x * (1.0 - c) + z * s,
                c + y * y * (1.0 - c),
                y * z * (1.0 - c) - x * s,
            ],
            [
                z * x * (1.0 - c) - y * s,
                z * y * (1.0 - c) + x * s,
                c + z * z * (1.0 - c),
            ],
        ];
        let rot = Frame { r, t: [0.0; 3] };
        let rp = rot.apply(p);
        Frame {
            r,
            t: [p[0] - rp[0], p[1] - rp[1], p[2] - rp[2]],
        }
    }

    /// Whether the rotation is the identity (to round-off).
    pub fn is_translation(&self) -> bool {
        (0..3).all(|i| (0..3).all(|j| (self.r[i][j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12))
    }
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

/// A pose: axis name → value (m for linear axes, degrees for rotary ones).
pub type Pose = BTreeMap<String, f64>;

/// A pose for messages, `x = 0.1, z = 0.4`: each value rounded to 13 significant digits, so a
/// midpoint computed as 0.5 · (0.1 + 0.7) reads 0.4, not 0.39999999999999997.
pub fn pose_text(pose: &Pose) -> String {
    pose.iter()
        .map(|(a, v)| {
            let rounded: f64 = format!("{v:.12e}").parse().unwrap_or(*v);
            format!("{a} = {rounded}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

pub(crate) fn problem(file: &str, path: String, message: String) -> MachineError {
    MachineError::Invalid(vec![Problem {
        file: file.into(),
        path,
        line: None,
        message,
    }])
}

/// Body frames of all substructures at `pose`.
pub fn body_frames(m: &Machine, pose: &Pose, file: &str) -> Result<Vec<Frame>> {
    let f = &m.file;
    let n = f.substructures.len();
    let mut frames: Vec<Option<Frame>> = vec![None; n];
    let place = |s: usize| {
        f.kinematics
            .iter()
            .find(|p| p.substructure == f.substructures[s].name)
            .expect("validated")
    };
    // Parents before children: walk up from each substructure.
    fn resolve(
        s: usize,
        m: &Machine,
        pose: &Pose,
        frames: &mut Vec<Option<Frame>>,
        file: &str,
        place: &dyn Fn(usize) -> Frame,
    ) -> Result<Frame> {
        if let Some(fr) = frames[s] {
            return Ok(fr);
        }
        let parent = match m.parent[s] {
            Some(p) => resolve(p, m, pose, frames, file, place)?,
            None => Frame::IDENTITY,
        };
        let mut local = place(s);
        if let Some(a) = m.axis_of[s] {
            let axis = &m.file.axes[a];
            let v = *pose.get(&axis.name).ok_or_else(|| {
                problem(
                    file,
                    "positions".into(),
                    format!("the pose gives no value for axis `{}`", axis.name),
                )
            })?;
            let motion = if let Some(l) = &axis.linear {
                let d = unit(l.direction);
                Frame {
                    t: [v * d[0], v * d[1], v * d[2]],
                    ..Frame::IDENTITY
                }
            } else {
                let ro = axis.rotary.as_ref().expect("validated");
                Frame::rotation_about(ro.point, unit(ro.direction), v.to_radians())
            };
            local = motion.then(&local);
        }
        let fr = parent.then(&local);
        frames[s] = Some(fr);
        Ok(fr)
    }
    let offsets = |s: usize| Frame {
        t: place(s).offset,
        ..Frame::IDENTITY
    };
    for s in 0..n {
        resolve(s, m, pose, &mut frames, file, &offsets)?;
    }
    Ok(frames.into_iter().map(|f| f.expect("resolved")).collect())
}

/// The virtual points of one contact at a pose, each in its own body frame.
#[derive(Debug, Clone)]
pub struct ContactPoints {
    /// Carriage virtual point.
    pub carriage: VirtualPoint,
    /// Track virtual point (window nodes).
    pub track: VirtualPoint,
}

/// The carriage patch and the track window nodes of every contact at a pose.
pub fn contact_points(
    m: &Machine,
    subs: &[Substructure],
    frames: &[Frame],
    pose: &Pose,
    file: &str,
) -> Result<Vec<ContactPoints>> {
    crate::build::check_built(m, subs, file)?;
    if frames.len() != subs.len() {
        return Err(problem(
            file,
            "substructures".into(),
            format!(
                "{} body frames given for the machine's {} substructures (`body_frames`)",
                frames.len(),
                subs.len()
            ),
        ));
    }
    let labels = PointLabels::new(subs, m.file.contacts.len(), m.file.points.len(), file)?;
    (0..m.file.contacts.len())
        .map(|k| contact_point_pair(m, subs, frames, pose, file, &labels, k))
        .collect()
}

/// Contact k's two virtual points at a pose, as [`contact_points`] (checked arguments).
fn contact_point_pair(
    m: &Machine,
    subs: &[Substructure],
    frames: &[Frame],
    pose: &Pose,
    file: &str,
    labels: &PointLabels,
    k: usize,
) -> Result<ContactPoints> {
    let f: &MachineFile = &m.file;
    let idx = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
    let c = &f.contacts[k];
    let path = format!("contacts[{k}]");
    let (cs, ts) = (idx(&c.carriage.substructure), idx(&c.track.substructure));
    let kind = if c.dofs == 6 {
        PointKind::Rigid
    } else {
        PointKind::Translational
    };
    let patch: Vec<(u64, [f64; 3])> = subs[cs]
        .solid_nodes
        .iter()
        .copied()
        .filter(|n| in_region(&c.carriage.region, n.1))
        .collect();
    if patch.is_empty() {
        return Err(problem(
            file,
            format!("{path}.carriage.region"),
            format!(
                "contact `{}`: no node of `{}` lies in the carriage region (contacts use the nodes of solid elements; beam nodes carry no patch: reach a beam through a link to a solid, or put the region on a solid)",
                c.name, c.carriage.substructure
            ),
        ));
    }
    let centroid = |nodes: &[(u64, [f64; 3])]| {
        let n = nodes.len() as f64;
        [0, 1, 2].map(|a| nodes.iter().map(|p| p.1[a]).sum::<f64>() / n)
    };
    let carriage = VirtualPoint::new(
        &format!("{} (carriage)", c.name),
        labels.carriage(k),
        centroid(&patch),
        kind,
        &patch,
        None,
    )
    .map_err(|e| problem(file, format!("{path}.carriage.region"), e.to_string()))?;
    // Track nodes in the window, tested in the carriage frame.
    let (fc, ft) = (frames[cs], frames[ts]);
    let window: Vec<(u64, [f64; 3])> = subs[ts]
        .solid_nodes
        .iter()
        .copied()
        .filter(|n| in_region(&c.track.region, n.1) && in_region(&c.window, fc.inverse_apply(ft.apply(n.1))))
        .collect();
    let pose_text = pose_text(pose);
    if window.is_empty() {
        return Err(problem(
            file,
            format!("{path}.window"),
            format!(
                "contact `{}`: the window holds no track node at pose {pose_text}",
                c.name
            ),
        ));
    }
    let wc = [0, 1, 2].map(|a| 0.5 * (c.window.min[a] + c.window.max[a]));
    let centre = ft.inverse_apply(fc.apply(wc));
    let track = VirtualPoint::new(
        &format!("{} (track window)", c.name),
        labels.track(k),
        centre,
        kind,
        &window,
        None,
    )
    .map_err(|e| problem(file, format!("{path}.window"), format!("at pose {pose_text}: {e}")))?;
    Ok(ContactPoints { carriage, track })
}

/// The core joint of a contact with its axes in the machine frame.
pub fn joint_in_machine_frame(c: &crate::schema::ContactSpec, carriage: &Frame) -> Result<Joint> {
    let q = c.joint.frame.unwrap_or(Frame::IDENTITY.r);
    let mut rows = [[0.0; 3]; 3];
    for i in 0..3 {
        for a in 0..3 {
            rows[i][a] = (0..3).map(|b| carriage.r[a][b] * q[i][b]).sum();
        }
    }
    let laws = c
        .joint
        .directions
        .iter()
        .map(|d| match d {
            DirectionLaw::Keyword(k) if k == "rigid" => JointDirection::Rigid,
            DirectionLaw::Keyword(_) => JointDirection::Free,
            DirectionLaw::Flexible {
                stiffness,
                damping,
                damping_ratio,
                reference_mass,
            } => match (damping, damping_ratio) {
                (Some(cc), _) => JointDirection::flexible(*stiffness, *cc),
                (None, Some(z)) => JointDirection::with_damping_ratio(
                    *stiffness,
                    *z,
                    reference_mass.unwrap_or(rcsa_core::joint::DEFAULT_REFERENCE_MASS),
                ),
                (None, None) => JointDirection::flexible(*stiffness, 0.0),
            },
        })
        .collect();
    Ok(Joint::new(&c.name, rows, laws)?)
}

/// Rotates the translation (and rotation) rows of every point of `model` from the body frame
/// to the machine frame.
pub(crate) fn rotate_rows(model: &ModalModel, r: &[[f64; 3]; 3]) -> Result<ModalModel> {
    let dofs = model.dofs();
    let s = model.shapes();
    let mut out = Mat::<f64>::from_fn(s.nrows(), s.ncols(), |i, j| s[(i, j)]);
    for (i, d) in dofs.iter().enumerate() {
        let base = if d.dir.is_rotation() { 3 } else { 0 };
        let k = d.dir.index() - base;
        for col in 0..s.ncols() {
            let mut acc = 0.0;
            for b in 0..3 {
                let label = Dof::new(d.point, Direction::from_index(base + b).expect("index < 6"));
                let Some(row) = dofs.position(&label) else { continue };
                acc += r[k][b] * s[(row, col)];
            }
            out[(i, col)] = acc;
        }
    }
    let mut rotated = ModalModel::new(
        model.name(),
        dofs.clone(),
        out,
        model.omega().to_vec(),
        model.zeta().to_vec(),
        model.modal_mass().to_vec(),
    )?;
    if let Some(res) = model.residual() {
        // R' = Q R Qᵀ with Q the row rotation; rebuilt from the rotated identity.
        let n = res.nrows();
        let q = Mat::<f64>::from_fn(n, n, |i, j| {
            let (di, dj) = (dofs.get(i), dofs.get(j));
            if di.point != dj.point || di.dir.is_rotation() != dj.dir.is_rotation() {
                return 0.0;
            }
            let base = if di.dir.is_rotation() { 3 } else { 0 };
            r[di.dir.index() - base][dj.dir.index() - base]
        });
        rotated = rotated.with_residual(&q * res * q.transpose())?;
    }
    Ok(rotated)
}

/// A named point resolved to a node, or to a virtual point of a node patch.
#[derive(Debug, Clone)]
pub struct NamedPoint {
    /// Substructure index.
    pub substructure: usize,
    /// Node id in that substructure (for a patch point: the patch node nearest its centre).
    pub node: u64,
    /// Its x, y, z labels in coupled results (unique across the machine).
    pub labels: [Dof; 3],
    /// For a patch point: the patch, whose virtual point (id = the labels' point) is the output.
    pub patch: Option<NamedPatch>,
}

/// The node patch of a named patch point, in the substructure's body frame.
#[derive(Debug, Clone)]
pub struct NamedPatch {
    /// Patch nodes (id, body-frame coordinates).
    pub nodes: Vec<(u64, [f64; 3])>,
    /// Reference point (body frame).
    pub centre: [f64; 3],
    /// 3 or 6 virtual-point DOFs; outputs are always the translations.
    pub kind: PointKind,
}

impl NamedPoint {
    /// The patch point's virtual point with its nodes mapped by `to_frame` (identity for the
    /// body frame); `None` for node points.
    pub fn virtual_point(&self, name: &str, to_frame: impl Fn([f64; 3]) -> [f64; 3]) -> Option<Result<VirtualPoint>> {
        let patch = self.patch.as_ref()?;
        let nodes: Vec<(u64, [f64; 3])> = patch.nodes.iter().map(|&(id, x)| (id, to_frame(x))).collect();
        Some(
            VirtualPoint::new(
                name,
                self.labels[0].point,
                to_frame(patch.centre),
                patch.kind,
                &nodes,
                None,
            )
            .map_err(MachineError::from),
        )
    }
}

/// Resolves every named point to a node (by id, or the nearest node within the tolerance).
pub fn named_points(m: &Machine, subs: &[Substructure], file: &str) -> Result<Vec<NamedPoint>> {
    crate::build::check_built(m, subs, file)?;
    let f = &m.file;
    let sub_index = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
    let labels = PointLabels::new(subs, f.contacts.len(), f.points.len(), file)?;
    let mut out = Vec::new();
    for (i, p) in f.points.iter().enumerate() {
        let s = sub_index(&p.substructure);
        let node = match (&p.node, &p.near) {
            (Some(id), _) => subs[s].nodes.iter().find(|n| n.0 == *id).map(|n| n.0).ok_or_else(|| {
                problem(
                    file,
                    format!("points[{i}].node"),
                    format!("point `{}`: `{}` has no node {id}", p.name, p.substructure),
                )
            })?,
            (None, Some(near)) => {
                let d = |x: [f64; 3]| {
                    ((x[0] - near.at[0]).powi(2) + (x[1] - near.at[1]).powi(2) + (x[2] - near.at[2]).powi(2)).sqrt()
                };
                let best = subs[s]
                    .nodes
                    .iter()
                    .min_by(|a, b| d(a.1).total_cmp(&d(b.1)))
                    .expect("a model has nodes");
                if d(best.1) > near.tolerance {
                    return Err(problem(
                        file,
                        format!("points[{i}].near"),
                        format!(
                            "point `{}`: the nearest node of `{}` is {:.4} m from {:?}, beyond the tolerance {} m",
                            p.name,
                            p.substructure,
                            d(best.1),
                            near.at,
                            near.tolerance
                        ),
                    ));
                }
                best.0
            }
            _ => {
                let spec = p.patch.as_ref().expect("validated: exactly one of node, near, patch");
                let nodes: Vec<(u64, [f64; 3])> = subs[s]
                    .nodes
                    .iter()
                    .copied()
                    .filter(|n| in_region(&spec.region, n.1))
                    .collect();
                if nodes.is_empty() {
                    return Err(problem(
                        file,
                        format!("points[{i}].patch.region"),
                        format!(
                            "point `{}`: no node of `{}` lies in the patch region",
                            p.name, p.substructure
                        ),
                    ));
                }
                let n = nodes.len() as f64;
                let centre = spec
                    .centre
                    .unwrap_or_else(|| [0, 1, 2].map(|a| nodes.iter().map(|x| x.1[a]).sum::<f64>() / n));
                let kind = if spec.dofs == 6 {
                    PointKind::Rigid
                } else {
                    PointKind::Translational
                };
                let dist = |x: [f64; 3]| (0..3).map(|a| (x[a] - centre[a]).powi(2)).sum::<f64>();
                let nearest = nodes
                    .iter()
                    .min_by(|a, b| dist(a.1).total_cmp(&dist(b.1)))
                    .expect("non-empty")
                    .0;
                let point = NamedPoint {
                    substructure: s,
                    node: nearest,
                    labels: Direction::TRANSLATIONS.map(|d| Dof::new(labels.named(i), d)),
                    patch: Some(NamedPatch { nodes, centre, kind }),
                };
                // A rank-deficient patch (too few or collinear nodes for its DOFs) is an input error.
                point
                    .virtual_point(&p.name, |x| x)
                    .expect("a patch point")
                    .map_err(|e| problem(file, format!("points[{i}].patch"), format!("point `{}`: {e}", p.name)))?;
                out.push(point);
                continue;
            }
        };
        out.push(NamedPoint {
            substructure: s,
            node,
            labels: Direction::TRANSLATIONS.map(|d| Dof::new(labels.named(i), d)),
            patch: None,
        });
    }
    Ok(out)
}

/// The coupled receptance of the whole machine at one pose, at every named point's translations
/// (machine frame), all contacts coupled in one stage.
#[derive(Debug, Clone)]
pub struct PoseResult {
    /// Coupled receptance; DOF labels are named-point ids (see [`PoseResult::point_dofs`]).
    pub coupled: CoupledFrf,
    /// For each named point, its x, y, z labels in `coupled`.
    pub point_dofs: Vec<[Dof; 3]>,
    /// For each named point, its substructure index and node id.
    pub point_nodes: Vec<(usize, u64)>,
    /// The contact points used at this pose.
    pub contacts: Vec<ContactPoints>,
}

/// Everything a pose contributes before coupling: each substructure's modal model projected
/// onto its contact points and named points (machine frame, unique labels), the contact pairs
/// and the output DOFs.
#[derive(Debug, Clone)]
pub struct PoseModels {
    /// Projected modal model of each substructure.
    pub projected: Vec<ModalModel>,
    /// Contact pairs between the projected models.
    pub pairs: Vec<ContactPair>,
    /// The named points' DOFs, as coupling outputs.
    pub outputs: Vec<OutputRef>,
    /// For each named point, its x, y, z labels.
    pub point_dofs: Vec<[Dof; 3]>,
    /// For each named point, its substructure index and node id.
    pub point_nodes: Vec<(usize, u64)>,
    /// The contact points used at this pose.
    pub contacts: Vec<ContactPoints>,
}

/// The projected models, pairs and outputs of a pose.
pub fn pose_models(m: &Machine, subs: &[Substructure], pose: &Pose, file: &str) -> Result<PoseModels> {
    crate::build::check_built(m, subs, file)?;
    let f = &m.file;
    if let Some(i) = subs.iter().position(|s| s.frf.is_some()) {
        return Err(problem(
            file,
            format!("substructures[{i}].frf"),
            format!(
                "`{}` is known by FRFs only and has no modes for the one-shot modal assembly; the staged \
                 coupling (`rcsa run`, `couple_staged`) couples it",
                subs[i].name
            ),
        ));
    }
    let frames = body_frames(m, pose, file)?;
    let points = contact_points(m, subs, &frames, pose, file)?;
    let point_labels = PointLabels::new(subs, f.contacts.len(), f.points.len(), file)?;
    let sub_index = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
    // Named points: the node (or nearest node) DOFs, relabelled to the point's unique id.
    let named = named_points(m, subs, file)?;
    let mut keep: Vec<Vec<(Dof, Dof)>> = vec![Vec::new(); subs.len()];
    let mut point_dofs = Vec::new();
    let mut point_nodes = Vec::new();
    // Patch points are virtual points (body frame, like the contact points here).
    let mut named_vps: Vec<(usize, VirtualPoint)> = Vec::new();
    for (i, np) in named.iter().enumerate() {
        match np.virtual_point(&f.points[i].name, |x| x) {
            Some(vp) => named_vps.push((np.substructure, vp?)),
            None => {
                for (k, d) in Direction::TRANSLATIONS.iter().enumerate() {
                    keep[np.substructure].push((Dof::new(np.node, *d), np.labels[k]));
                }
            }
        }
        point_dofs.push(np.labels);
        point_nodes.push((np.substructure, np.node));
    }
    // Project every substructure onto its contact points and kept DOFs, in the machine frame.
    let mut vps: Vec<Vec<&VirtualPoint>> = vec![Vec::new(); subs.len()];
    for (s, vp) in &named_vps {
        vps[*s].push(vp);
    }
    let points_ref = &points;
    for (k, c) in f.contacts.iter().enumerate() {
        vps[sub_index(&c.carriage.substructure)].push(&points_ref[k].carriage);
        vps[sub_index(&c.track.substructure)].push(&points_ref[k].track);
    }
    let mut projected = Vec::with_capacity(subs.len());
    for (s, sub) in subs.iter().enumerate() {
        let node_dofs: Vec<Dof> = keep[s].iter().map(|k| k.0).collect();
        let p = sub.modal.project(&vps[s], &node_dofs)?;
        // Relabel kept node DOFs to their point ids (node ids repeat across substructures).
        let labels: Vec<Dof> = p
            .dofs()
            .iter()
            .enumerate()
            .map(|(i, d)| {
                if i < p.dofs().len() - node_dofs.len() {
                    *d
                } else {
                    keep[s][i - (p.dofs().len() - node_dofs.len())].1
                }
            })
            .collect();
        let relabelled = p.relabelled(DofSet::new(labels, &sub.name)?)?;
        projected.push(rotate_rows(&relabelled, &frames[s].r)?);
    }
    let pairs: Vec<ContactPair> = f
        .contacts
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let (cs, ts) = (sub_index(&c.carriage.substructure), sub_index(&c.track.substructure));
            Ok(ContactPair {
                name: c.name.clone(),
                a: PointRef {
                    component: ts,
                    point: point_labels.track(k),
                },
                b: PointRef {
                    component: cs,
                    point: point_labels.carriage(k),
                },
                joint: joint_in_machine_frame(c, &frames[cs])?,
            })
        })
        .collect::<Result<_>>()?;
    let outputs: Vec<OutputRef> = named
        .iter()
        .flat_map(|np| {
            np.labels.iter().map(move |&dof| OutputRef {
                component: np.substructure,
                dof,
            })
        })
        .collect();
    Ok(PoseModels {
        projected,
        pairs,
        outputs,
        point_dofs,
        point_nodes,
        contacts: points,
    })
}

/// Couples all contacts at `pose` in one stage.
pub fn couple_at_pose(
    m: &Machine,
    subs: &[Substructure],
    pose: &Pose,
    grid: &FrequencyGrid,
    file: &str,
) -> Result<PoseResult> {
    let PoseModels {
        projected,
        pairs,
        outputs,
        point_dofs,
        point_nodes,
        contacts,
    } = pose_models(m, subs, pose, file)?;
    let mut frfs = Vec::with_capacity(projected.len());
    let sets: Vec<&DofSet> = projected.iter().map(|p| p.dofs()).collect();
    let plan = CouplingPlan::new(&sets, &pairs, &outputs)?;
    for (s, p) in projected.iter().enumerate() {
        frfs.push(p.receptance(grid, plan.required_dofs(s))?);
    }
    let refs: Vec<&FrfArray> = frfs.iter().collect();
    let coupled = plan.couple(&refs, &CouplingOptions::default())?;
    Ok(PoseResult {
        coupled,
        point_dofs,
        point_nodes,
        contacts,
    })
}

/// The pose with every axis at fraction `t` of its range (0 = minimum, 1 = maximum).
pub fn pose_at(m: &Machine, t: f64) -> Pose {
    m.file
        .axes
        .iter()
        .map(|a| {
            let r = a.range().expect("validated");
            (a.name.clone(), r[0] + t * (r[1] - r[0]))
        })
        .collect()
}

/// The most poses [`check_windows`] evaluates for one contact.
const WINDOW_CHECK_POSES: usize = 2000;

/// Checks every contact's window over its axes' whole ranges: on a grid over the axes on the
/// kinematic path of the contact's two bodies (linear axes at 9 values, rotary axes every 5°,
/// ends included; others at their middle), the window must hold track nodes that form a
/// non-degenerate patch. Returns every problem, naming the contact and the pose.
pub fn check_windows(m: &Machine, subs: &[Substructure], file: &str) -> Result<()> {
    crate::build::check_built(m, subs, file)?;
    let f = &m.file;
    let labels = PointLabels::new(subs, f.contacts.len(), f.points.len(), file)?;
    let mid = pose_at(m, 0.5);
    let sub_index = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
    let path_axes = |mut s: usize| {
        let mut v = Vec::new();
        loop {
            if let Some(a) = m.axis_of[s] {
                v.push(a);
            }
            match m.parent[s] {
                Some(p) => s = p,
                None => return v,
            }
        }
    };
    let mut problems = Vec::new();
    for (k, c) in f.contacts.iter().enumerate() {
        let mut axes = path_axes(sub_index(&c.carriage.substructure));
        axes.extend(path_axes(sub_index(&c.track.substructure)));
        axes.sort_unstable();
        axes.dedup();
        // A grid over the contact's axes (1–3 in practice): linear axes at 9 values, rotary ones
        // every 5° or finer, both ends included, so that a window that loses its nodes part of
        // the way round (a box over a bearing ring at 30–45°) or only past the middle is found;
        // thinned evenly where the grid would pass WINDOW_CHECK_POSES.
        let ranges: Vec<(usize, [f64; 2], usize)> = axes
            .iter()
            .map(|&a| {
                let ax = &f.axes[a];
                let r = ax.range().expect("validated");
                let count = match ax.rotary {
                    Some(_) => ((r[1] - r[0]).abs() / 5.0).ceil() as usize + 1,
                    None => 9,
                };
                (a, r, count.clamp(1, 145))
            })
            .collect();
        let mut counts: Vec<usize> = ranges.iter().map(|r| r.2).collect();
        while counts.iter().product::<usize>() > WINDOW_CHECK_POSES {
            let widest = (0..counts.len()).max_by_key(|&i| counts[i]).unwrap_or(0);
            counts[widest] = counts[widest].div_ceil(2).max(3);
            if counts.iter().all(|&c| c <= 3) {
                break;
            }
        }
        let mut poses = vec![mid.clone()];
        for (&(a, r, _), &count) in ranges.iter().zip(&counts) {
            let ax = &f.axes[a];
            poses = poses
                .into_iter()
                .flat_map(|p| {
                    (0..count).map(move |i| {
                        let t = if count == 1 { 0.5 } else { i as f64 / (count - 1) as f64 };
                        let mut q = p.clone();
                        q.insert(ax.name.clone(), r[0] + t * (r[1] - r[0]));
                        q
                    })
                })
                .collect();
        }
        // Report the first three failing poses of a contact and count the rest.
        let mut failing = Vec::new();
        for pose in &poses {
            let frames = body_frames(m, pose, file)?;
            if let Err(MachineError::Invalid(ps)) = contact_point_pair(m, subs, &frames, pose, file, &labels, k) {
                for p in ps.into_iter().filter(|p| p.path.starts_with(&format!("contacts[{k}]"))) {
                    if !failing.contains(&p) {
                        failing.push(p);
                    }
                }
            }
        }
        let extra = failing.len().saturating_sub(3);
        failing.truncate(3);
        if extra > 0 {
            if let Some(last) = failing.last_mut() {
                last.message.push_str(&format!(" (and {extra} more poses)"));
            }
        }
        problems.extend(failing);
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(MachineError::Invalid(problems))
    }
}
