//! Staged coupling at a pose, with a cache of stage results keyed by the values of the axes each
//! stage depends on, so a sweep recomputes only what its axes change.
//!
//! All virtual points are built in the machine frame, and mode shapes are rotated into it, so
//! results of different stages share one frame. A contact coupled after its track substructure
//! has already been merged keeps that track's candidate nodes (position-invariant nodal DOFs) in
//! the earlier result; its window is projected from them when the contact is coupled. That keeps
//! earlier results valid for every position of later axes (projection is linear, hence exact).

use std::collections::{BTreeSet, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rcsa_core::{
    ContactPair, CouplingOptions, CouplingPlan, Direction, Dof, DofSet, FrequencyGrid, FrfArray, ModalModel, OutputRef,
    PointKind, PointRef, Projection, VirtualPoint,
};

use crate::build::{in_region, Substructure};
use crate::error::Result;
use crate::plan::Plan;
use crate::pose::{
    body_frames, contact_point_id, joint_in_machine_frame, named_points, problem, rotate_rows, Frame, NamedPoint, Pose,
};
use crate::validate::Machine;

/// A stage index and the bit patterns of the values of the axes it depends on.
type StageKey = (usize, Vec<u64>);
/// A cached stage result, filled once.
type Slot = Arc<Mutex<Option<Arc<FrfArray>>>>;

/// Stage results kept across poses, shared between threads of a sweep. The last stage (which
/// depends on every axis that changes anything) is never stored, so memory grows with the number
/// of distinct values of the earlier stages' axes, not with the number of poses.
#[derive(Debug, Default)]
pub struct StageCache {
    /// One slot per key; a slot's own lock makes other threads wait for a result being computed
    /// instead of computing it again. Stages only wait on lower-numbered stages, so locks are
    /// always taken in decreasing stage order and cannot deadlock.
    map: Mutex<HashMap<StageKey, Slot>>,
    hits: AtomicUsize,
    misses: AtomicUsize,
}

impl StageCache {
    /// Stage evaluations answered from the cache.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::Relaxed)
    }

    /// Stage evaluations computed.
    pub fn misses(&self) -> usize {
        self.misses.load(Ordering::Relaxed)
    }

    /// Number of stored stage results.
    pub fn len(&self) -> usize {
        self.map.lock().map_or(0, |m| {
            m.values().filter(|v| v.lock().is_ok_and(|x| x.is_some())).count()
        })
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Label of track node `node` of substructure `s`, kept as nodal DOFs between stages (shared
/// by every contact whose track contains the node).
fn track_label(s: usize, node: u64) -> u64 {
    10_000_000 + 1_000_000 * s as u64 + node
}

struct Ctx<'a> {
    m: &'a Machine,
    subs: &'a [Substructure],
    plan: &'a Plan,
    pose: &'a Pose,
    grid: &'a FrequencyGrid,
    file: &'a str,
    frames: Vec<Frame>,
    named: Vec<NamedPoint>,
    stage_of: Vec<usize>,
    /// Whether contact k's track is carried as nodal DOFs (coupled after its track was merged).
    nodal_track: Vec<bool>,
    carriage_sub: Vec<usize>,
    track_sub: Vec<usize>,
}

impl Ctx<'_> {
    fn kind(&self, k: usize) -> PointKind {
        if self.m.file.contacts[k].dofs == 6 {
            PointKind::Rigid
        } else {
            PointKind::Translational
        }
    }

    fn to_machine(&self, s: usize, nodes: &[(u64, [f64; 3])]) -> Vec<(u64, [f64; 3])> {
        nodes.iter().map(|&(id, x)| (id, self.frames[s].apply(x))).collect()
    }

    fn carriage_vp(&self, k: usize) -> Result<VirtualPoint> {
        let c = &self.m.file.contacts[k];
        let s = self.carriage_sub[k];
        let patch: Vec<_> = self.subs[s]
            .solid_nodes
            .iter()
            .copied()
            .filter(|n| in_region(&c.carriage.region, n.1))
            .collect();
        if patch.is_empty() {
            return Err(problem(
                self.file,
                format!("contacts[{k}].carriage.region"),
                format!("contact `{}`: no carriage node in the region", c.name),
            ));
        }
        let nodes = self.to_machine(s, &patch);
        let n = nodes.len() as f64;
        let centre = [0, 1, 2].map(|a| nodes.iter().map(|p| p.1[a]).sum::<f64>() / n);
        VirtualPoint::new(
            &format!("{} (carriage)", c.name),
            contact_point_id(k),
            centre,
            self.kind(k),
            &nodes,
            None,
        )
        .map_err(|e| problem(self.file, format!("contacts[{k}].carriage.region"), e.to_string()))
    }

    /// Candidate track nodes (body frame), in a fixed order.
    fn track_candidates(&self, k: usize) -> Vec<(u64, [f64; 3])> {
        let c = &self.m.file.contacts[k];
        self.subs[self.track_sub[k]]
            .solid_nodes
            .iter()
            .copied()
            .filter(|n| in_region(&c.track.region, n.1))
            .collect()
    }

    /// The track window point; node ids are the track's own, or the kept labels when nodal.
    fn track_vp(&self, k: usize) -> Result<VirtualPoint> {
        let c = &self.m.file.contacts[k];
        let (cs, ts) = (self.carriage_sub[k], self.track_sub[k]);
        let (fc, ft) = (self.frames[cs], self.frames[ts]);
        let mut window = Vec::new();
        for &(id, x) in &self.track_candidates(k) {
            if in_region(&c.window, fc.inverse_apply(ft.apply(x))) {
                window.push((if self.nodal_track[k] { track_label(ts, id) } else { id }, ft.apply(x)));
            }
        }
        let pose_text = self
            .pose
            .iter()
            .map(|(a, v)| format!("{a} = {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        if window.is_empty() {
            return Err(problem(
                self.file,
                format!("contacts[{k}].window"),
                format!(
                    "contact `{}`: the window holds no track node at pose {pose_text}",
                    c.name
                ),
            ));
        }
        let wc = [0, 1, 2].map(|a| 0.5 * (c.window.min[a] + c.window.max[a]));
        VirtualPoint::new(
            &format!("{} (track window)", c.name),
            contact_point_id(k) + 1,
            fc.apply(wc),
            self.kind(k),
            &window,
            None,
        )
        .map_err(|e| {
            problem(
                self.file,
                format!("contacts[{k}].window"),
                format!("at pose {pose_text}: {e}"),
            )
        })
    }

    /// Substructure s's receptance at everything later stages and outputs need, machine frame.
    fn raw(&self, s: usize) -> Result<FrfArray> {
        let f = &self.m.file;
        let mut nodes: Vec<u64> = Vec::new();
        let push = |id: u64, nodes: &mut Vec<u64>| {
            if !nodes.contains(&id) {
                nodes.push(id);
            }
        };
        let mut vps = Vec::new();
        let mut kept: Vec<(Dof, Dof)> = Vec::new();
        for k in 0..f.contacts.len() {
            if self.carriage_sub[k] == s {
                let vp = self.carriage_vp(k)?;
                vp.nodes().iter().for_each(|&n| push(n, &mut nodes));
                vps.push(vp);
            }
            if self.track_sub[k] == s {
                if self.nodal_track[k] {
                    for &(id, _) in &self.track_candidates(k) {
                        push(id, &mut nodes);
                        for d in Direction::TRANSLATIONS {
                            let pair = (Dof::new(id, d), Dof::new(track_label(s, id), d));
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
        for (i, np) in self.named.iter().enumerate().filter(|(_, np)| np.substructure == s) {
            // Patch points become machine-frame virtual points, node points kept node DOFs.
            match np.virtual_point(&f.points[i].name, |x| self.frames[s].apply(x)) {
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
        let dofs: Vec<Dof> = nodes
            .iter()
            .flat_map(|&n| Dof::of_point(n, &Direction::TRANSLATIONS))
            .collect();
        let model = rotate_rows(&self.subs[s].modal.restricted(&dofs)?, &self.frames[s].r)?;
        let refs: Vec<&VirtualPoint> = vps.iter().collect();
        let keep_nodes: Vec<Dof> = kept.iter().map(|k| k.0).collect();
        let p = model.project(&refs, &keep_nodes)?;
        let nvp = p.dofs().len() - kept.len();
        let labels: Vec<Dof> = p
            .dofs()
            .iter()
            .enumerate()
            .map(|(i, d)| if i < nvp { *d } else { kept[i - nvp].1 })
            .collect();
        let relabelled = ModalModel::new(
            p.name(),
            DofSet::new(labels, &self.subs[s].name)?,
            p.shapes().to_owned(),
            p.omega().to_vec(),
            p.zeta().to_vec(),
            p.modal_mass().to_vec(),
        )?;
        Ok(relabelled.receptance(self.grid, relabelled.dofs().as_slice())?)
    }

    fn key(&self, i: usize) -> Vec<u64> {
        self.plan.stages[i]
            .depends_on
            .iter()
            .map(|a| self.pose.get(a).copied().unwrap_or(f64::NAN).to_bits())
            .collect()
    }

    fn stage(&self, i: usize, cache: &StageCache) -> Result<Arc<FrfArray>> {
        let key = (i, self.key(i));
        if i + 1 == self.plan.stages.len() {
            cache.misses.fetch_add(1, Ordering::Relaxed);
            return self.compute_stage(i, cache).map(Arc::new);
        }
        let slot = {
            let mut map = cache.map.lock().unwrap_or_else(|e| e.into_inner());
            map.entry(key).or_default().clone()
        };
        let mut guard = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(hit) = guard.as_ref() {
            cache.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(hit.clone());
        }
        cache.misses.fetch_add(1, Ordering::Relaxed);
        let result = Arc::new(self.compute_stage(i, cache)?);
        *guard = Some(result.clone());
        Ok(result)
    }

    fn compute_stage(&self, i: usize, cache: &StageCache) -> Result<FrfArray> {
        let f = &self.m.file;
        let stage = &self.plan.stages[i];
        let sub_index = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
        // Inputs: the latest earlier stage containing each substructure, or the raw substructure.
        let mut inputs: Vec<(Option<usize>, BTreeSet<usize>)> = Vec::new();
        for name in &stage.substructures {
            let s = sub_index(name);
            let prev = (0..i).rev().find(|&j| self.plan.stages[j].substructures.contains(name));
            if let Some(entry) = inputs
                .iter_mut()
                .find(|e| e.0 == prev && (prev.is_some() || e.1.contains(&s)))
            {
                entry.1.insert(s);
            } else {
                inputs.push((prev, BTreeSet::from([s])));
            }
        }
        let mut frfs: Vec<Arc<FrfArray>> = Vec::new();
        for (prev, members) in &inputs {
            let frf = match prev {
                Some(j) => self.stage(*j, cache)?,
                None => Arc::new(self.raw(*members.iter().next().expect("one member"))?),
            };
            frfs.push(frf);
        }
        let component_of = |s: usize| {
            inputs
                .iter()
                .position(|e| e.1.contains(&s))
                .expect("member of an input")
        };
        // Project kept track nodes onto this stage's windows; drop the nodal DOFs no later
        // stage needs.
        let later_nodes: BTreeSet<u64> = (0..f.contacts.len())
            .filter(|&k| self.stage_of[k] > i && self.nodal_track[k])
            .flat_map(|k| self.track_candidates(k).into_iter().map(move |(id, _)| (k, id)))
            .map(|(k, id)| track_label(self.track_sub[k], id))
            .collect();
        for c in 0..frfs.len() {
            let vps: Vec<VirtualPoint> = stage
                .contacts
                .iter()
                .filter(|&&k| self.nodal_track[k] && component_of(self.track_sub[k]) == c)
                .map(|&k| self.track_vp(k))
                .collect::<Result<_>>()?;
            if vps.is_empty() {
                continue;
            }
            let keep: Vec<Dof> = frfs[c]
                .outputs()
                .iter()
                .copied()
                .filter(|d| d.point < 10_000_000 || later_nodes.contains(&d.point))
                .collect();
            let refs: Vec<&VirtualPoint> = vps.iter().collect();
            let proj = Projection::new(frfs[c].outputs(), &refs, &keep)?;
            frfs[c] = Arc::new(proj.apply_frf(&frfs[c])?);
        }
        let pairs: Vec<ContactPair> = stage
            .contacts
            .iter()
            .map(|&k| {
                let c = &f.contacts[k];
                Ok(ContactPair {
                    name: c.name.clone(),
                    a: PointRef {
                        component: component_of(self.track_sub[k]),
                        point: contact_point_id(k) + 1,
                    },
                    b: PointRef {
                        component: component_of(self.carriage_sub[k]),
                        point: contact_point_id(k),
                    },
                    joint: joint_in_machine_frame(
                        c,
                        &Frame {
                            t: [0.0; 3],
                            ..self.frames[self.carriage_sub[k]]
                        },
                    )?,
                })
            })
            .collect::<Result<_>>()?;
        // Keep everything except the DOFs of the points this stage consumes.
        let consumed: BTreeSet<u64> = stage
            .contacts
            .iter()
            .flat_map(|&k| [contact_point_id(k), contact_point_id(k) + 1])
            .collect();
        let outputs: Vec<OutputRef> = frfs
            .iter()
            .enumerate()
            .flat_map(|(c, frf)| {
                frf.outputs()
                    .iter()
                    .filter(|d| !consumed.contains(&d.point))
                    .map(move |&dof| OutputRef { component: c, dof })
                    .collect::<Vec<_>>()
            })
            .collect();
        let sets: Vec<&DofSet> = frfs.iter().map(|x| x.outputs()).collect();
        let plan = CouplingPlan::new(&sets, &pairs, &outputs)?;
        let refs: Vec<&FrfArray> = frfs.iter().map(|a| a.as_ref()).collect();
        Ok(plan.couple(&refs, &CouplingOptions::default())?.receptance)
    }
}

/// The coupled receptance at every named point's x, y, z (labels as in
/// [`crate::pose::NamedPoint::labels`]), coupling stage by stage with `cache`.
pub fn couple_staged(
    m: &Machine,
    subs: &[Substructure],
    plan: &Plan,
    pose: &Pose,
    grid: &FrequencyGrid,
    cache: &StageCache,
    file: &str,
) -> Result<(FrfArray, Vec<NamedPoint>)> {
    let f = &m.file;
    let sub_index = |name: &str| f.substructures.iter().position(|s| s.name == name).expect("validated");
    let mut stage_of = vec![0; f.contacts.len()];
    for (i, st) in plan.stages.iter().enumerate() {
        for &k in &st.contacts {
            stage_of[k] = i;
        }
    }
    let carriage_sub: Vec<usize> = f.contacts.iter().map(|c| sub_index(&c.carriage.substructure)).collect();
    let track_sub: Vec<usize> = f.contacts.iter().map(|c| sub_index(&c.track.substructure)).collect();
    let first_stage = |s: usize| {
        plan.stages
            .iter()
            .position(|st| st.substructures.contains(&f.substructures[s].name))
            .unwrap_or(0)
    };
    let nodal_track = (0..f.contacts.len())
        .map(|k| stage_of[k] > first_stage(track_sub[k]))
        .collect();
    let ctx = Ctx {
        m,
        subs,
        plan,
        pose,
        grid,
        file,
        frames: body_frames(m, pose, file)?,
        named: named_points(m, subs, file)?,
        stage_of,
        nodal_track,
        carriage_sub,
        track_sub,
    };
    let last = plan.stages.len() - 1;
    let all = ctx.stage(last, cache)?;
    let labels: Vec<Dof> = ctx.named.iter().flat_map(|np| np.labels).collect();
    Ok((all.select(&labels, &labels)?, ctx.named))
}
