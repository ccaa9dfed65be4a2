//! Kinematics and one-shot coupling at a pose: body frames from axis values, the track nodes in
//! each contact window, virtual points on both sides, and the coupled receptance at the outputs.

use std::collections::BTreeMap;

use faer::Mat;
use rcsa_core::{
    ContactPair, CoupledFrf, CouplingOptions, CouplingPlan, Direction, Dof, DofSet, FrequencyGrid, FrfArray, Joint,
    ModalModel, OutputRef, PointKind, PointRef, VirtualPoint,
};

use crate::build::{in_region, Substructure};
use crate::error::{MachineError, Problem, Result};
use crate::labels::PointLabels;
use crate::resolved::{AxisId, ContactId, Motion, NamedId, PointSource, SubId};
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

/// Body frames of all substructures at `pose`, by [`SubId`] index.
pub fn body_frames(m: &Machine, pose: &Pose) -> Result<Vec<Frame>> {
    let mut frames: Vec<Option<Frame>> = vec![None; m.substructure_ids().len()];
    for s in m.substructure_ids() {
        body_frame(m, pose, s, &mut frames)?;
    }
    Ok(frames.into_iter().map(|f| f.unwrap_or(Frame::IDENTITY)).collect())
}

/// Substructure `s`'s frame at `pose`, its parents' first (kept in `frames`).
fn body_frame(m: &Machine, pose: &Pose, s: SubId, frames: &mut [Option<Frame>]) -> Result<Frame> {
    if let Some(fr) = frames[s.index()] {
        return Ok(fr);
    }
    let place = m.placement(s);
    let parent = match place.parent {
        Some(p) => body_frame(m, pose, p, frames)?,
        None => Frame::IDENTITY,
    };
    let mut local = Frame {
        t: place.offset,
        ..Frame::IDENTITY
    };
    if let Some(a) = place.axis {
        let v = *pose.get(m.axis_name(a)).ok_or_else(|| {
            problem(
                m.source(),
                "positions".into(),
                format!("the pose gives no value for axis `{}`", m.axis_name(a)),
            )
        })?;
        let motion = match m.axis(a).motion {
            Motion::Linear { direction: d } => Frame {
                t: d.map(|x| v * x),
                ..Frame::IDENTITY
            },
            Motion::Rotary { point, direction } => Frame::rotation_about(point, direction, v.to_radians()),
        };
        local = motion.then(&local);
    }
    let fr = parent.then(&local);
    frames[s.index()] = Some(fr);
    Ok(fr)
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
pub fn contact_points(m: &Machine, subs: &[Substructure], frames: &[Frame], pose: &Pose) -> Result<Vec<ContactPoints>> {
    crate::build::check_built(m, subs)?;
    if frames.len() != subs.len() {
        return Err(problem(
            m.source(),
            "substructures".into(),
            format!(
                "{} body frames given for the machine's {} substructures (`body_frames`)",
                frames.len(),
                subs.len()
            ),
        ));
    }
    let labels = PointLabels::new(m, subs)?;
    m.contact_ids()
        .map(|k| contact_point_pair(m, subs, frames, pose, &labels, k))
        .collect()
}

/// The solid nodes of contact k's carriage patch (body frame), or the error that names the
/// region when it holds none.
pub(crate) fn carriage_patch(m: &Machine, subs: &[Substructure], k: ContactId) -> Result<Vec<(u64, [f64; 3])>> {
    let c = m.contact_spec(k);
    let patch: Vec<(u64, [f64; 3])> = subs[m.contact(k).carriage.index()]
        .solid_nodes
        .iter()
        .copied()
        .filter(|n| in_region(&c.carriage.region, n.1))
        .collect();
    if patch.is_empty() {
        return Err(problem(
            m.source(),
            format!("contacts[{k}].carriage.region"),
            format!(
                "contact `{}`: no node of `{}` lies in the carriage region (contacts use the nodes of solid elements; beam nodes carry no patch: reach a beam through a link to a solid, or put the region on a solid)",
                c.name, c.carriage.substructure
            ),
        ));
    }
    Ok(patch)
}

/// Every solid node of contact k's track region (body frame), in a fixed order: the nodes its
/// window may hold.
pub(crate) fn track_candidates(m: &Machine, subs: &[Substructure], k: ContactId) -> Vec<(u64, [f64; 3])> {
    let region = &m.contact_spec(k).track.region;
    subs[m.contact(k).track.index()]
        .solid_nodes
        .iter()
        .copied()
        .filter(|n| in_region(region, n.1))
        .collect()
}

/// Contact k's two virtual points at a pose, as [`contact_points`] (checked arguments).
fn contact_point_pair(
    m: &Machine,
    subs: &[Substructure],
    frames: &[Frame],
    pose: &Pose,
    labels: &PointLabels,
    k: ContactId,
) -> Result<ContactPoints> {
    let file = m.source();
    let c = m.contact_spec(k);
    let path = format!("contacts[{k}]");
    let kind = m.contact(k).dofs.kind();
    let patch = carriage_patch(m, subs, k)?;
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
    let (fc, ft) = (
        frames[m.contact(k).carriage.index()],
        frames[m.contact(k).track.index()],
    );
    let window: Vec<(u64, [f64; 3])> = track_candidates(m, subs, k)
        .into_iter()
        .filter(|n| in_region(&c.window, fc.inverse_apply(ft.apply(n.1))))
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

/// Contact `k`'s joint with its axes in the machine frame (`carriage`: the carriage body's
/// frame at the pose).
pub fn joint_in_machine_frame(m: &Machine, k: ContactId, carriage: &Frame) -> Result<Joint> {
    let c = m.contact(k);
    let q = c.joint_frame;
    let mut rows = [[0.0; 3]; 3];
    for i in 0..3 {
        for a in 0..3 {
            rows[i][a] = (0..3).map(|b| carriage.r[a][b] * q[i][b]).sum();
        }
    }
    Ok(Joint::new(&m.contact_spec(k).name, rows, c.laws.clone())?)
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
    /// The substructure it belongs to.
    pub substructure: SubId,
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

/// Resolves every named point to a node (by id, or the nearest node within the tolerance), or
/// to the virtual point of its patch.
pub fn named_points(m: &Machine, subs: &[Substructure]) -> Result<Vec<NamedPoint>> {
    crate::build::check_built(m, subs)?;
    let labels = PointLabels::new(m, subs)?;
    m.named_ids()
        .map(|i| named_point(m, &subs[m.named(i).sub.index()], &labels, i))
        .collect()
}

/// Named point `i` of `m`, on its built substructure `sub`.
fn named_point(m: &Machine, sub: &Substructure, labels: &PointLabels, i: NamedId) -> Result<NamedPoint> {
    let (file, name, np) = (m.source(), m.named_name(i), m.named(i));
    let sub_name = &m.substructure(np.sub).name;
    let point = |node: u64, patch: Option<NamedPatch>| NamedPoint {
        substructure: np.sub,
        node,
        labels: Direction::TRANSLATIONS.map(|d| Dof::new(labels.named(i), d)),
        patch,
    };
    let distance = |x: [f64; 3], y: [f64; 3]| (0..3).map(|a| (x[a] - y[a]).powi(2)).sum::<f64>().sqrt();
    let nearest = |nodes: &[(u64, [f64; 3])], at: [f64; 3]| {
        nodes
            .iter()
            .copied()
            .min_by(|a, b| distance(a.1, at).total_cmp(&distance(b.1, at)))
    };
    match &np.source {
        PointSource::Node(id) => match sub.nodes.iter().find(|n| n.0 == *id) {
            Some(n) => Ok(point(n.0, None)),
            None => Err(problem(
                file,
                format!("points[{i}].node"),
                format!("point `{name}`: `{sub_name}` has no node {id}"),
            )),
        },
        PointSource::Near { at, tolerance } => match nearest(&sub.nodes, *at) {
            Some(best) if distance(best.1, *at) <= *tolerance => Ok(point(best.0, None)),
            best => Err(problem(
                file,
                format!("points[{i}].near"),
                match best {
                    Some(best) => format!(
                        "point `{name}`: the nearest node of `{sub_name}` is {:.4} m from {at:?}, beyond the tolerance {tolerance} m",
                        distance(best.1, *at)
                    ),
                    None => format!("point `{name}`: `{sub_name}` has no nodes"),
                },
            )),
        },
        PointSource::Patch { region, centre, dofs } => {
            let nodes: Vec<(u64, [f64; 3])> = sub.nodes.iter().copied().filter(|n| in_region(region, n.1)).collect();
            let n = nodes.len() as f64;
            let centre = centre.unwrap_or_else(|| [0, 1, 2].map(|a| nodes.iter().map(|x| x.1[a]).sum::<f64>() / n));
            let Some(node) = nearest(&nodes, centre) else {
                return Err(problem(
                    file,
                    format!("points[{i}].patch.region"),
                    format!("point `{name}`: no node of `{sub_name}` lies in the patch region"),
                ));
            };
            let kind = dofs.kind();
            let p = point(node.0, Some(NamedPatch { nodes, centre, kind }));
            // A rank-deficient patch (too few or collinear nodes for its DOFs) is an input error.
            if let Some(Err(e)) = p.virtual_point(name, |x| x) {
                return Err(problem(file, format!("points[{i}].patch"), format!("point `{name}`: {e}")));
            }
            Ok(p)
        }
    }
}

/// The coupled receptance of the whole machine at one pose, at every named point's translations
/// (machine frame), all contacts coupled in one stage.
#[derive(Debug, Clone)]
pub struct PoseResult {
    /// Coupled receptance; DOF labels are named-point ids (see [`PoseResult::point_dofs`]).
    pub coupled: CoupledFrf,
    /// For each named point, its x, y, z labels in `coupled`.
    pub point_dofs: Vec<[Dof; 3]>,
    /// For each named point, its substructure and node id.
    pub point_nodes: Vec<(SubId, u64)>,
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
    /// For each named point, its substructure and node id.
    pub point_nodes: Vec<(SubId, u64)>,
    /// The contact points used at this pose.
    pub contacts: Vec<ContactPoints>,
}

/// The projected models, pairs and outputs of a pose.
pub fn pose_models(m: &Machine, subs: &[Substructure], pose: &Pose) -> Result<PoseModels> {
    crate::build::check_built(m, subs)?;
    if let Some(i) = subs.iter().position(|s| s.frf.is_some()) {
        return Err(problem(
            m.source(),
            format!("substructures[{i}].frf"),
            format!(
                "`{}` is known by FRFs only and has no modes for the one-shot modal assembly; the staged \
                 coupling (`rcsa run`, `couple_staged`) couples it",
                subs[i].name
            ),
        ));
    }
    let frames = body_frames(m, pose)?;
    let points = contact_points(m, subs, &frames, pose)?;
    let point_labels = PointLabels::new(m, subs)?;
    // Named points: the node (or nearest node) DOFs, relabelled to the point's unique id.
    let named = named_points(m, subs)?;
    let mut keep: Vec<Vec<(Dof, Dof)>> = vec![Vec::new(); subs.len()];
    let mut point_dofs = Vec::new();
    let mut point_nodes = Vec::new();
    // Patch points are virtual points (body frame, like the contact points here).
    let mut named_vps: Vec<(SubId, VirtualPoint)> = Vec::new();
    for (i, np) in m.named_ids().zip(&named) {
        match np.virtual_point(m.named_name(i), |x| x) {
            Some(vp) => named_vps.push((np.substructure, vp?)),
            None => {
                for (k, d) in Direction::TRANSLATIONS.iter().enumerate() {
                    keep[np.substructure.index()].push((Dof::new(np.node, *d), np.labels[k]));
                }
            }
        }
        point_dofs.push(np.labels);
        point_nodes.push((np.substructure, np.node));
    }
    // Project every substructure onto its contact points and kept DOFs, in the machine frame.
    let mut vps: Vec<Vec<&VirtualPoint>> = vec![Vec::new(); subs.len()];
    for (s, vp) in &named_vps {
        vps[s.index()].push(vp);
    }
    for (k, p) in m.contact_ids().zip(&points) {
        vps[m.contact(k).carriage.index()].push(&p.carriage);
        vps[m.contact(k).track.index()].push(&p.track);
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
    let pairs: Vec<ContactPair> = m
        .contact_ids()
        .map(|k| {
            let (cs, ts) = (m.contact(k).carriage.index(), m.contact(k).track.index());
            Ok(ContactPair {
                name: m.contact_spec(k).name.clone(),
                a: PointRef {
                    component: ts,
                    point: point_labels.track(k),
                },
                b: PointRef {
                    component: cs,
                    point: point_labels.carriage(k),
                },
                joint: joint_in_machine_frame(m, k, &frames[cs])?,
            })
        })
        .collect::<Result<_>>()?;
    let outputs: Vec<OutputRef> = named
        .iter()
        .flat_map(|np| {
            np.labels.iter().map(move |&dof| OutputRef {
                component: np.substructure.index(),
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
pub fn couple_at_pose(m: &Machine, subs: &[Substructure], pose: &Pose, grid: &FrequencyGrid) -> Result<PoseResult> {
    let PoseModels {
        projected,
        pairs,
        outputs,
        point_dofs,
        point_nodes,
        contacts,
    } = pose_models(m, subs, pose)?;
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
    m.axis_ids()
        .map(|a| {
            let r = m.axis(a).range;
            (m.axis_name(a).to_string(), r[0] + t * (r[1] - r[0]))
        })
        .collect()
}

/// The most poses [`check_windows`] evaluates for one contact.
const WINDOW_CHECK_POSES: usize = 2000;

/// Checks every contact's window over its axes' whole ranges: on a grid over the axes on the
/// kinematic path of the contact's two bodies (linear axes at 9 values, rotary axes every 5°,
/// ends included; others at their middle), the window must hold track nodes that form a
/// non-degenerate patch. Returns every problem, naming the contact and the pose.
pub fn check_windows(m: &Machine, subs: &[Substructure]) -> Result<()> {
    crate::build::check_built(m, subs)?;
    let labels = PointLabels::new(m, subs)?;
    let mid = pose_at(m, 0.5);
    let path_axes = |s: SubId| {
        std::iter::successors(Some(m.placement(s)), |p| p.parent.map(|q| m.placement(q))).filter_map(|p| p.axis)
    };
    let mut problems = Vec::new();
    for k in m.contact_ids() {
        let c = m.contact(k);
        let axes: std::collections::BTreeSet<AxisId> = path_axes(c.carriage).chain(path_axes(c.track)).collect();
        // A grid over the contact's axes (1–3 in practice): linear axes at 9 values, rotary ones
        // every 5° or finer, both ends included, so that a window that loses its nodes part of
        // the way round (a box over a bearing ring at 30–45°) or only past the middle is found;
        // thinned evenly where the grid would pass WINDOW_CHECK_POSES.
        let ranges: Vec<(AxisId, [f64; 2], usize)> = axes
            .iter()
            .map(|&a| {
                let r = m.axis(a).range;
                let count = match m.axis(a).motion {
                    Motion::Rotary { .. } => ((r[1] - r[0]).abs() / 5.0).ceil() as usize + 1,
                    Motion::Linear { .. } => 9,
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
            let name = m.axis_name(a);
            poses = poses
                .into_iter()
                .flat_map(|p| {
                    (0..count).map(move |i| {
                        let t = if count == 1 { 0.5 } else { i as f64 / (count - 1) as f64 };
                        let mut q = p.clone();
                        q.insert(name.to_string(), r[0] + t * (r[1] - r[0]));
                        q
                    })
                })
                .collect();
        }
        // Report the first three failing poses of a contact and count the rest.
        let mut failing = Vec::new();
        for pose in &poses {
            let frames = body_frames(m, pose)?;
            if let Err(MachineError::Invalid(ps)) = contact_point_pair(m, subs, &frames, pose, &labels, k) {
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
