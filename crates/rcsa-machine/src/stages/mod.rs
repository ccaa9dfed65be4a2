//! Staged coupling at a pose, with a cache of stage results keyed by the values of the axes each
//! stage depends on, so a sweep recomputes only what its axes change. Each stage also reports its
//! interface system's worst-conditioned line ([`StageCondition`]), cached with its result.
//!
//! All virtual points are built in the machine frame, and mode shapes are rotated into it, so
//! results of different stages share one frame. A contact coupled after its track substructure
//! has already been merged keeps that track's candidate nodes (position-invariant nodal DOFs) in
//! the earlier result; its window is projected from them when the contact is coupled. That keeps
//! earlier results valid for every position of later axes (projection is linear, hence exact).
//!
//! That projection is itself cached: it depends only on the input stage's result and on which
//! track nodes the windows hold, not on where exactly the window centre lies. A translational
//! point's fit does not involve its centre at all, and a rigid point's fit about one centre maps
//! to any other by the 6 × 6 rigid transfer, so the cache stores the projection about the
//! centroid of the window nodes and each pose's joints see it at their own window centre
//! through a [`PointMap`] of the coupling.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rcsa_core::{
    rigid_transfer, Channel, Component, ContactPair, CouplingOptions, CouplingPlan, Direction, Dof, DofSet,
    FrequencyGrid, FrfArray, ModalFactors, ModalModel, OutputRef, PointKind, PointMap, PointRef, Projection,
    VirtualPoint,
};

use crate::build::{in_region, MeasuredFrf, Substructure};
use crate::error::Result;
use crate::labels::PointLabels;
use crate::plan::Plan;
use crate::pose::{
    body_frames, carriage_patch, joint_in_machine_frame, named_points, problem, rotate_rows, track_candidates, Frame,
    NamedPoint, Pose,
};
use crate::resolved::{ContactId, SubId};
use crate::validate::Machine;
use crate::Model;

mod cache;

use cache::*;
pub use cache::{StageCache, StageCondition, FACTOR_COMPRESSION};

/// Whether a receptance is symmetric (Y = Yᵀ): a modal substructure's, and any coupling or
/// projection of symmetric ones, are; measured ones are not assumed to be. The coupling reads
/// only the upper triangle of a symmetric one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Symmetry {
    Symmetric,
    General,
}

/// One input of a stage: receptances (an earlier stage's, or a measured substructure's), or a
/// modal substructure's model at the stage's points, synthesised by the coupling itself.
enum Input {
    Receptance(Arc<FrfArray>, Symmetry),
    Modal(SubId, Box<ModalModel>),
}

impl Input {
    fn dofs(&self) -> &DofSet {
        match self {
            Input::Receptance(frf, _) => frf.outputs(),
            Input::Modal(_, model) => model.dofs(),
        }
    }

    fn symmetry(&self) -> Symmetry {
        match self {
            Input::Receptance(_, symmetry) => *symmetry,
            Input::Modal(..) => Symmetry::Symmetric,
        }
    }
}

/// Where a stage's input comes from: an earlier stage's result (holding these substructures),
/// or one substructure by itself.
enum Origin {
    Stage(usize, Vec<SubId>),
    Raw(SubId),
}

impl Origin {
    fn holds(&self, s: SubId) -> bool {
        match self {
            Origin::Stage(_, members) => members.contains(&s),
            Origin::Raw(r) => *r == s,
        }
    }
}

/// Which stage couples each contact and whether its track is carried as nodal DOFs (coupled
/// after its track was merged), by [`ContactId`] index.
#[derive(Clone)]
struct Layout {
    stage_of: Vec<usize>,
    nodal_track: Vec<bool>,
}

impl Layout {
    fn new(m: &Machine, plan: &Plan) -> Self {
        let mut stage_of = vec![0; m.contact_ids().len()];
        for (i, st) in plan.stages.iter().enumerate() {
            for &k in &st.contacts {
                stage_of[k.index()] = i;
            }
        }
        let first_stage = |s: SubId| plan.stages.iter().position(|st| st.members.contains(&s)).unwrap_or(0);
        let nodal_track = m
            .contact_ids()
            .map(|k| stage_of[k.index()] > first_stage(m.contact(k).track))
            .collect();
        Self { stage_of, nodal_track }
    }
}

/// Labels of a projection onto virtual points followed by kept nodal DOFs: the points' own
/// labels, then each kept DOF under the label later stages know it by.
fn kept_labels(projected: &DofSet, kept: &[(Dof, Dof)], name: &str) -> Result<DofSet> {
    let nvp = projected.len() - kept.len();
    let labels = projected
        .iter()
        .enumerate()
        .map(|(i, d)| if i < nvp { *d } else { kept[i - nvp].1 })
        .collect();
    Ok(DofSet::new(labels, name)?)
}

struct Ctx<'a> {
    m: &'a Machine,
    subs: &'a [Substructure],
    plan: &'a Plan,
    pose: &'a Pose,
    grid: &'a FrequencyGrid,
    frames: Vec<Frame>,
    named: Vec<NamedPoint>,
    layout: Layout,
    reachable: Option<&'a [Option<BTreeSet<u64>>]>,
    /// The coupled points' labels.
    labels: PointLabels,
}

impl Ctx<'_> {
    fn kind(&self, k: ContactId) -> PointKind {
        self.m.contact(k).dofs.kind()
    }

    fn file(&self) -> &str {
        self.m.source()
    }

    fn frame(&self, s: SubId) -> Frame {
        self.frames[s.index()]
    }

    /// Whether contact k's track is carried as nodal DOFs (coupled after its track was merged).
    fn nodal_track(&self, k: ContactId) -> bool {
        self.layout.nodal_track[k.index()]
    }

    fn to_machine(&self, s: SubId, nodes: &[(u64, [f64; 3])]) -> Vec<(u64, [f64; 3])> {
        nodes.iter().map(|&(id, x)| (id, self.frame(s).apply(x))).collect()
    }

    fn carriage_vp(&self, k: ContactId) -> Result<VirtualPoint> {
        let c = self.m.contact_spec(k);
        let patch = carriage_patch(self.m, self.subs, k)?;
        let nodes = self.to_machine(self.m.contact(k).carriage, &patch);
        let n = nodes.len() as f64;
        let centre = [0, 1, 2].map(|a| nodes.iter().map(|p| p.1[a]).sum::<f64>() / n);
        VirtualPoint::new(
            &format!("{} (carriage)", c.name),
            self.labels.carriage(k),
            centre,
            self.kind(k),
            &nodes,
            None,
        )
        .map_err(|e| problem(self.file(), format!("contacts[{k}].carriage.region"), e.to_string()))
    }

    /// Candidate track nodes (body frame), in a fixed order: those the cache's poses reach, or
    /// every node of the track region.
    fn track_candidates(&self, k: ContactId) -> Vec<(u64, [f64; 3])> {
        let reach = self.reachable.and_then(|r| r[k.index()].as_ref());
        let mut nodes = track_candidates(self.m, self.subs, k);
        nodes.retain(|n| reach.is_none_or(|r| r.contains(&n.0)));
        nodes
    }

    fn pose_text(&self) -> String {
        crate::pose::pose_text(self.pose)
    }

    /// The track nodes in contact k's window (machine frame; ids are the track's own, or the
    /// kept labels when nodal) and the window centre in the machine frame.
    fn track_window(&self, k: ContactId) -> Result<Window> {
        let c = self.m.contact_spec(k);
        let (fc, ft) = (
            self.frame(self.m.contact(k).carriage),
            self.frame(self.m.contact(k).track),
        );
        let mut window = Vec::new();
        for &(id, x) in &self.track_candidates(k) {
            if in_region(&c.window, fc.inverse_apply(ft.apply(x))) {
                window.push((self.window_label(k, id), ft.apply(x)));
            }
        }
        if window.is_empty() {
            return Err(problem(
                self.file(),
                format!("contacts[{k}].window"),
                format!(
                    "contact `{}`: the window holds no track node at pose {}",
                    c.name,
                    self.pose_text()
                ),
            ));
        }
        let wc = [0, 1, 2].map(|a| 0.5 * (c.window.min[a] + c.window.max[a]));
        Ok((window, fc.apply(wc)))
    }

    /// Track node `id` of contact k as its window holds it: under its track-node label when the
    /// track is carried as nodal DOFs, else under the track's own node id.
    fn window_label(&self, k: ContactId, id: u64) -> u64 {
        if self.nodal_track(k) {
            self.labels.track_node(self.m.contact(k).track, id)
        } else {
            id
        }
    }

    /// The nodes of `window` (a track window of contact k) placed by the track frame `frame`
    /// from their body coordinates, in the window's order.
    fn window_nodes_in(&self, k: ContactId, window: &[(u64, [f64; 3])], frame: Frame) -> Vec<(u64, [f64; 3])> {
        let held: BTreeSet<u64> = window.iter().map(|n| n.0).collect();
        self.track_candidates(k)
            .into_iter()
            .map(|(id, x)| (self.window_label(k, id), x))
            .filter(|n| held.contains(&n.0))
            .map(|(label, x)| (label, frame.apply(x)))
            .collect()
    }

    /// The window point of contact k about `centre`.
    fn window_vp(&self, k: ContactId, window: &[(u64, [f64; 3])], centre: [f64; 3]) -> Result<VirtualPoint> {
        let c = self.m.contact_spec(k);
        VirtualPoint::new(
            &format!("{} (track window)", c.name),
            self.labels.track(k),
            centre,
            self.kind(k),
            window,
            None,
        )
        .map_err(|e| {
            problem(
                self.file(),
                format!("contacts[{k}].window"),
                format!("at pose {}: {e}", self.pose_text()),
            )
        })
    }

    /// The track window point about the window centre.
    fn track_vp(&self, k: ContactId) -> Result<VirtualPoint> {
        let (window, centre) = self.track_window(k)?;
        self.window_vp(k, &window, centre)
    }

    /// Substructure s at everything later stages and outputs need, machine frame: its modal
    /// model projected onto the points (the paper's eqs. 3–6 at this pose), or its measured
    /// receptances projected.
    fn raw(&self, s: SubId) -> Result<Input> {
        let mut nodes: Vec<u64> = Vec::new();
        let push = |id: u64, nodes: &mut Vec<u64>| {
            if !nodes.contains(&id) {
                nodes.push(id);
            }
        };
        let mut vps = Vec::new();
        let mut kept: Vec<(Dof, Dof)> = Vec::new();
        for k in self.m.contact_ids() {
            if self.m.contact(k).carriage == s {
                let vp = self.carriage_vp(k)?;
                vp.nodes().iter().for_each(|&n| push(n, &mut nodes));
                vps.push(vp);
            }
            if self.m.contact(k).track == s {
                if self.nodal_track(k) {
                    for &(id, _) in &self.track_candidates(k) {
                        push(id, &mut nodes);
                        for d in Direction::TRANSLATIONS {
                            let pair = (Dof::new(id, d), Dof::new(self.labels.track_node(s, id), d));
                            if !kept.contains(&pair) {
                                kept.push(pair);
                            }
                        }
                    }
                } else {
                    let vp = self.track_vp(k)?;
                    vp.nodes().iter().for_each(|&n| push(n, &mut nodes));
                    vps.push(vp);
                }
            }
        }
        for (i, np) in self
            .m
            .named_ids()
            .zip(&self.named)
            .filter(|(_, np)| np.substructure == s)
        {
            // Patch points become machine-frame virtual points, node points kept node DOFs.
            match np.virtual_point(self.m.named_name(i), |x| self.frame(s).apply(x)) {
                Some(vp) => {
                    let vp = vp?;
                    vp.nodes().iter().for_each(|&n| push(n, &mut nodes));
                    vps.push(vp);
                }
                None => {
                    push(np.node, &mut nodes);
                    for (i, d) in Direction::TRANSLATIONS.iter().enumerate() {
                        kept.push((Dof::new(np.node, *d), np.labels[i]));
                    }
                }
            }
        }
        let sub = &self.subs[s.index()];
        if let Some(measured) = &sub.frf {
            let frf = self.raw_from_frf(s, measured, &vps, &kept)?;
            return Ok(Input::Receptance(Arc::new(frf), Symmetry::General));
        }
        let dofs: Vec<Dof> = nodes
            .iter()
            .flat_map(|&n| Dof::of_point(n, &Direction::TRANSLATIONS))
            .collect();
        let refs: Vec<&VirtualPoint> = vps.iter().collect();
        let model = rotate_rows(&sub.modal.restricted(&dofs)?, &self.frame(s).r)?;
        let keep_nodes: Vec<Dof> = kept.iter().map(|k| k.0).collect();
        let p = model.project(&refs, &keep_nodes)?;
        Ok(Input::Modal(
            s,
            Box::new(p.relabelled(kept_labels(p.dofs(), &kept, &sub.name)?)?),
        ))
    }

    /// [`Ctx::raw`] for a substructure known by FRFs: the needed nodal block of its matrix on
    /// the run's grid, projected two-sided. The data keep the file's axes: each point is fitted
    /// to the translations the file has at its nodes (any of ux, uy, uz), along their
    /// machine-frame directions, and kept node DOFs are turned row by row.
    fn raw_from_frf(
        &self,
        s: SubId,
        data: &MeasuredFrf,
        vps: &[VirtualPoint],
        kept: &[(Dof, Dof)],
    ) -> Result<FrfArray> {
        let name = &self.subs[s.index()].name;
        let at = format!("substructures[{s}].frf");
        let set = data.receptance.outputs();
        let body = self.frame(s).r;
        // Machine axes ← file axes.
        let r: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| body[i][k] * data.axes[k][j]).sum()));
        let no_frf = |what: String| {
            problem(
                self.file(),
                at.clone(),
                format!("substructure `{name}`: {} has no FRF at {what}", data.source),
            )
        };
        let mut dofs: Vec<Dof> = Vec::new();
        let mut listed = HashSet::new();
        let mut fitted = Vec::with_capacity(vps.len());
        for vp in vps {
            let mut channels = Vec::new();
            // Each node once, at its first channel (the order of `vp.nodes()`).
            let mut seen = HashSet::new();
            for c in vp.channels() {
                let (node, position) = (c.dof.point, c.position);
                if !seen.insert(node) {
                    continue;
                }
                let before = channels.len();
                for (a, &dir) in Direction::TRANSLATIONS.iter().enumerate() {
                    let dof = Dof::new(node, dir);
                    if set.position(&dof).is_some() {
                        channels.push(Channel {
                            dof,
                            position,
                            direction: [r[0][a], r[1][a], r[2][a]],
                        });
                    }
                }
                if channels.len() == before {
                    return Err(no_frf(format!(
                        "node {node} (none of ux, uy, uz), which `{}` uses",
                        vp.name()
                    )));
                }
            }
            let fit = VirtualPoint::from_channels(vp.name(), vp.id(), vp.centre(), vp.kind(), &channels, None)
                .map_err(|e| problem(self.file(), at.clone(), format!("substructure `{name}`: {e}")))?;
            dofs.extend(channels.iter().map(|c| c.dof).filter(|&d| listed.insert(d)));
            fitted.push(fit);
        }
        // A kept DOF in turned axes combines its node's translations along its row of r.
        for (d, _) in kept {
            for (n, _) in Projection::turned_sources(*d, &r) {
                if set.position(&n).is_none() {
                    return Err(no_frf(format!(
                        "{n}; a node point or nodal track needs its ux, uy and uz"
                    )));
                }
                if listed.insert(n) {
                    dofs.push(n);
                }
            }
        }
        let index: Vec<usize> = dofs.iter().filter_map(|d| set.position(d)).collect();
        let n = set.len();
        for (a, &i) in index.iter().enumerate() {
            for (b, &j) in index.iter().enumerate() {
                if !data.measured[i * n + j] {
                    return Err(problem(
                        self.file(),
                        at.clone(),
                        format!(
                            "substructure `{name}`: {} has no FRF between {} and {} (nor its reciprocal); \
                             measure it or add `cross_estimate`",
                            data.source, dofs[a], dofs[b]
                        ),
                    ));
                }
            }
        }
        let block = data.receptance.select(&dofs, &dofs)?;
        // UFF 58 writes abscissae with 6 significant digits (E13.5), so a file made on the run's
        // grid reads back within 1e-5 of it: that is the same grid, and the data are used as is.
        let same_grid = block.grid().len() == self.grid.len()
            && block
                .grid()
                .hz()
                .iter()
                .zip(self.grid.hz())
                .all(|(a, b)| (a - b).abs() <= 1e-5 * b.abs().max(1.0));
        let on_grid = if same_grid {
            FrfArray::from_data(
                self.grid.clone(),
                block.outputs().clone(),
                block.inputs().clone(),
                block.data().to_vec(),
            )?
        } else if data.interpolate {
            block.interpolated(self.grid).map_err(|e| {
                problem(
                    self.file(),
                    format!("{at}.interpolate"),
                    format!("substructure `{name}`: {e}"),
                )
            })?
        } else {
            let (g, d) = (self.grid.hz(), block.grid().hz());
            return Err(problem(
                self.file(),
                at,
                format!(
                    "substructure `{name}`: {} has {} lines from {} to {} Hz but the run uses {} lines from {} to \
                     {} Hz; set `interpolate: true` to interpolate the data",
                    data.source,
                    d.len(),
                    d[0],
                    d[d.len() - 1],
                    g.len(),
                    g[0],
                    g[g.len() - 1]
                ),
            ));
        };
        let keep_nodes: Vec<Dof> = kept.iter().map(|k| k.0).collect();
        let refs: Vec<&VirtualPoint> = fitted.iter().collect();
        let p = Projection::turned(on_grid.outputs(), &refs, &keep_nodes, &r)?;
        let projected = p.apply_frf(&on_grid)?;
        let labels = kept_labels(p.dofs(), kept, name)?;
        Ok(FrfArray::from_data(
            projected.grid().clone(),
            labels.clone(),
            labels,
            projected.data().to_vec(),
        )?)
    }

    fn key(&self, i: usize) -> Vec<u64> {
        self.plan.stages[i]
            .depends_on
            .iter()
            .map(|a| self.pose.get(a).copied().unwrap_or(f64::NAN).to_bits())
            .collect()
    }

    /// Stage `i`'s result and the conditioning of it and every stage it was built from.
    fn stage(&self, i: usize, cache: &StageCache) -> Result<StageResult> {
        if i + 1 == self.plan.stages.len() {
            cache.misses.fetch_add(1, Ordering::Relaxed);
            return self.compute_stage(i, cache);
        }
        let slot = {
            let mut map = cache.map.lock().unwrap_or_else(|e| e.into_inner());
            map.entry((i, self.key(i))).or_default().clone()
        };
        let mut guard = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(hit) = guard.as_ref() {
            cache.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(hit.clone());
        }
        cache.misses.fetch_add(1, Ordering::Relaxed);
        let pose = self.canonical_pose(i);
        let result = self.at_pose(&pose)?.compute_stage(i, cache)?;
        *guard = Some(result.clone());
        Ok(result)
    }

    /// This pose with every axis that stage `i`'s key leaves out at the lower end of its range.
    /// A cached value computed there has the same bits whichever pose of a sweep, and so
    /// whichever thread, meets its key first: the axes outside the key move the stage's bodies
    /// together, which changes no receptance, but the machine-frame coordinates it is computed
    /// from, and so its round-off.
    fn canonical_pose(&self, i: usize) -> Pose {
        let keep = &self.plan.stages[i].depends_on;
        self.m
            .axis_ids()
            .map(|a| {
                let name = self.m.axis_name(a);
                let v = match keep.iter().any(|k| k == name) {
                    true => self.pose.get(name).copied().unwrap_or(f64::NAN),
                    false => self.m.axis(a).range[0],
                };
                (name.to_string(), v)
            })
            .collect()
    }

    /// The same context at another pose.
    fn at_pose<'p>(&'p self, pose: &'p Pose) -> Result<Ctx<'p>> {
        Ok(Ctx {
            pose,
            frames: body_frames(self.m, pose)?,
            named: self.named.clone(),
            layout: self.layout.clone(),
            labels: self.labels.clone(),
            ..*self
        })
    }

    fn compute_stage(&self, i: usize, cache: &StageCache) -> Result<StageResult> {
        let stage = &self.plan.stages[i];
        // Inputs: the latest earlier stage containing each substructure, or the raw substructure.
        let mut inputs: Vec<Origin> = Vec::new();
        for &s in &stage.members {
            match (0..i).rev().find(|&j| self.plan.stages[j].members.contains(&s)) {
                Some(j) => match inputs.iter_mut().find(|e| matches!(e, Origin::Stage(k, _) if *k == j)) {
                    Some(Origin::Stage(_, members)) => members.push(s),
                    _ => inputs.push(Origin::Stage(j, vec![s])),
                },
                None => inputs.push(Origin::Raw(s)),
            }
        }
        let mut frfs: Vec<Input> = Vec::new();
        let mut conditions: Vec<StageCondition> = Vec::new();
        for origin in &inputs {
            let input = match *origin {
                Origin::Stage(j, _) => {
                    let upstream = self.stage(j, cache)?;
                    merge_conditions(&mut conditions, &upstream.conditions);
                    Input::Receptance(upstream.frf, upstream.symmetry)
                }
                Origin::Raw(s) => self.raw(s)?,
            };
            frfs.push(input);
        }
        // Every substructure of the stage is held by exactly one input (the loop above); a
        // component past the inputs would be refused by the coupling plan.
        let component_of = |s: SubId| inputs.iter().position(|e| e.holds(s)).unwrap_or(inputs.len());
        // Project kept track nodes onto this stage's windows; drop the nodal DOFs no later
        // stage needs.
        let later_nodes: BTreeSet<u64> = self
            .m
            .contact_ids()
            .filter(|&k| self.layout.stage_of[k.index()] > i && self.nodal_track(k))
            .flat_map(|k| self.track_candidates(k).into_iter().map(move |(id, _)| (k, id)))
            .map(|(k, id)| self.labels.track_node(self.m.contact(k).track, id))
            .collect();
        let mut maps: Vec<PointMap> = Vec::new();
        for c in 0..frfs.len() {
            let ks: Vec<ContactId> = stage
                .contacts
                .iter()
                .copied()
                .filter(|&k| self.nodal_track(k) && component_of(self.m.contact(k).track) == c)
                .collect();
            let Origin::Stage(j, _) = inputs[c] else { continue };
            if ks.is_empty() {
                continue;
            }
            let Input::Receptance(input, symmetry) = &frfs[c] else {
                unreachable!("an earlier stage's input is receptances")
            };
            let (input, symmetry) = (input.clone(), *symmetry);
            let windows: Vec<Window> = ks.iter().map(|&k| self.track_window(k)).collect::<Result<_>>()?;
            let centroid =
                |w: &[(u64, [f64; 3])]| [0, 1, 2].map(|a| w.iter().map(|n| n.1[a]).sum::<f64>() / w.len() as f64);
            let centroids: Vec<[f64; 3]> = windows.iter().map(|(w, _)| centroid(w)).collect();
            let project = || -> Result<FrfArray> {
                // The window nodes where input stage j's key puts them (its other axes at
                // their canonical values), so that the projection has the same bits at every
                // pose that shares the key, whichever of them computes it.
                let canonical = self.canonical_pose(j);
                let frames = body_frames(self.m, &canonical)?;
                let vps: Vec<VirtualPoint> = ks
                    .iter()
                    .zip(&windows)
                    .map(|(&k, (w, _))| {
                        let nodes = self.window_nodes_in(k, w, frames[self.m.contact(k).track.index()]);
                        self.window_vp(k, &nodes, centroid(&nodes))
                    })
                    .collect::<Result<_>>()?;
                let keep: Vec<Dof> = input
                    .outputs()
                    .iter()
                    .copied()
                    .filter(|d| !self.labels.is_track_node(d.point) || later_nodes.contains(&d.point))
                    .collect();
                let refs: Vec<&VirtualPoint> = vps.iter().collect();
                Ok(Projection::new(input.outputs(), &refs, &keep)?.apply_frf(&input)?)
            };
            // An earlier stage's windows are fixed by its own key, so its result cache already
            // covers them; only the last stage (never stored) revisits a projection.
            let projected = if i + 1 == self.plan.stages.len() {
                let windows_held = ks
                    .iter()
                    .zip(&windows)
                    .map(|(&k, (w, _))| (k, w.iter().map(|n| n.0).collect()))
                    .collect();
                cache.projection((i, j, self.key(j), windows_held), project)?
            } else {
                Arc::new(project()?)
            };
            // Rigid windows were projected about their centroids; the joints see the motion
            // at the window centre through the 6 × 6 transfer (no copy of the receptances).
            for (w, &k) in ks.iter().enumerate() {
                if self.kind(k) == PointKind::Rigid {
                    maps.push(PointMap {
                        point: PointRef {
                            component: c,
                            point: self.labels.track(k),
                        },
                        map: rigid_transfer(centroids[w], windows[w].1),
                    });
                }
            }
            frfs[c] = Input::Receptance(projected, symmetry);
        }
        let pairs: Vec<ContactPair> = stage
            .contacts
            .iter()
            .map(|&k| {
                let c = self.m.contact(k);
                Ok(ContactPair {
                    name: self.m.contact_spec(k).name.clone(),
                    a: PointRef {
                        component: component_of(c.track),
                        point: self.labels.track(k),
                    },
                    b: PointRef {
                        component: component_of(c.carriage),
                        point: self.labels.carriage(k),
                    },
                    joint: joint_in_machine_frame(
                        self.m,
                        k,
                        &Frame {
                            t: [0.0; 3],
                            ..self.frame(c.carriage)
                        },
                    )?,
                })
            })
            .collect::<Result<_>>()?;
        // Keep everything except the DOFs of the points this stage consumes.
        let consumed: BTreeSet<u64> = stage
            .contacts
            .iter()
            .flat_map(|&k| [self.labels.carriage(k), self.labels.track(k)])
            .collect();
        let outputs: Vec<OutputRef> = frfs
            .iter()
            .enumerate()
            .flat_map(|(c, input)| {
                input
                    .dofs()
                    .iter()
                    .filter(|d| !consumed.contains(&d.point))
                    .map(move |&dof| OutputRef { component: c, dof })
                    .collect::<Vec<_>>()
            })
            .collect();
        let sets: Vec<&DofSet> = frfs.iter().map(Input::dofs).collect();
        let plan = CouplingPlan::with_point_maps(&sets, &pairs, &outputs, &maps)?;
        let factors: Vec<Option<Arc<ModalFactors>>> = frfs
            .iter()
            .map(|input| match input {
                Input::Modal(s, model) => cache.modal_factors(*s, model, self.grid).map(Some),
                Input::Receptance(..) => Ok(None),
            })
            .collect::<Result<_>>()?;
        let components: Vec<Component<'_>> = frfs
            .iter()
            .zip(&factors)
            .map(|(input, factors)| match (input, factors) {
                (Input::Modal(_, model), Some(factors)) => Component::Modal { model, factors },
                (Input::Receptance(frf, Symmetry::Symmetric), _) => Component::Symmetric(frf),
                (Input::Receptance(frf, _), _) => Component::Tabulated(frf),
                (Input::Modal(..), None) => unreachable!("factors of every modal input"),
            })
            .collect();
        let coupled = plan.couple_components(self.grid, &components, &cache.options)?;
        // Symmetric inputs through (complex-symmetric) joints give a symmetric result.
        let symmetry = match frfs.iter().all(|input| input.symmetry() == Symmetry::Symmetric) {
            true => Symmetry::Symmetric,
            false => Symmetry::General,
        };
        // The first line of the smallest estimate; `couple` has refused NaN and singular lines.
        let (worst, rcond) =
            coupled.rcond.iter().enumerate().fold(
                (0, f64::INFINITY),
                |best, (l, &r)| if r < best.1 { (l, r) } else { best },
            );
        merge_conditions(
            &mut conditions,
            &[StageCondition {
                stage: i,
                rcond,
                hz: self.grid.hz()[worst],
            }],
        );
        Ok(StageResult {
            frf: Arc::new(coupled.receptance),
            symmetry,
            conditions,
        })
    }
}

/// The outcome of coupling a pose stage by stage.
#[derive(Debug, Clone)]
pub struct StagedCoupling {
    /// The coupled receptance at every named point's x, y, z (labels as in
    /// [`crate::pose::NamedPoint::labels`]).
    pub receptance: FrfArray,
    /// The named points, in the description's order.
    pub named: Vec<NamedPoint>,
    /// One entry per stage of the plan, in stage order: how well conditioned its interface
    /// system was at this pose (a cached stage reports its own evaluation's figures).
    pub conditions: Vec<StageCondition>,
}

impl StagedCoupling {
    /// The worst-conditioned stage (smallest reciprocal condition estimate; the first of equals).
    pub fn worst_condition(&self) -> Option<StageCondition> {
        self.conditions
            .iter()
            .copied()
            .min_by(|a, b| a.rcond.total_cmp(&b.rcond))
    }
}

impl Model {
    /// Couples the machine at `pose` stage by stage with `cache`: the receptance at every named
    /// point's x, y, z (labels as in [`crate::pose::NamedPoint::labels`]) and each stage's
    /// conditioning. A cache made for some poses ([`StageCache::for_model`]) is valid for those
    /// poses only; `StageCache::default()` for any.
    pub fn couple(&self, pose: &Pose, cache: &StageCache) -> Result<StagedCoupling> {
        let (m, subs, plan) = (self.machine(), self.substructures(), self.plan());
        let ctx = Ctx {
            m,
            subs,
            plan,
            pose,
            grid: self.grid(),
            frames: body_frames(m, pose)?,
            named: named_points(m, subs)?,
            layout: Layout::new(m, plan),
            reachable: cache.reachable.as_deref(),
            labels: PointLabels::new(m, subs)?,
        };
        let last = plan.stages.len() - 1;
        let StageResult {
            frf: all, conditions, ..
        } = ctx.stage(last, cache)?;
        let labels: Vec<Dof> = ctx.named.iter().flat_map(|np| np.labels).collect();
        // The last stage is never cached, so its result is usually ours alone and, when it holds
        // exactly the named DOFs in order, needs no copy.
        let exact = |a: &FrfArray| a.outputs().as_slice() == labels.as_slice() && a.inputs() == a.outputs();
        let receptance = match Arc::try_unwrap(all) {
            Ok(a) if exact(&a) => a,
            Ok(a) => a.select(&labels, &labels)?,
            Err(shared) => shared.select(&labels, &labels)?,
        };
        Ok(StagedCoupling {
            receptance,
            named: ctx.named,
            conditions,
        })
    }
}
