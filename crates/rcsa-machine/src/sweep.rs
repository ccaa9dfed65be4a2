//! The sweep executor: the poses of a description, their coupled outputs computed stage by
//! stage with a shared cache, in parallel over poses (rayon) and delivered in pose order through
//! a callback, a bounded chunk at a time so long sweeps do not hold every result.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use rcsa_core::{CouplingOptions, Direction, Dof, DofSet, FrfArray};

use crate::error::{MachineError, Problem, Result};
use crate::model::Model;
use crate::pose::{NamedPoint, Pose};
use crate::resolved::NamedId;
use crate::stages::{StageCache, StageCondition};
use crate::validate::Machine;

fn problem(file: &str, path: &str, message: String) -> MachineError {
    MachineError::Invalid(vec![Problem {
        file: file.into(),
        path: path.into(),
        line: None,
        message,
    }])
}

/// The most poses one sweep takes: 10⁶ poses of a bundled machine take the better part of an
/// hour and write gigabytes; a grid past that is a typo in a count, and expanding it would
/// exhaust memory first.
pub const MAX_POSES: usize = 1_000_000;

/// The poses of a description, in a deterministic order (grid: the last axis name varies
/// fastest). A CSV path is relative to `base_dir`. Fails on a grid or file of more than
/// [`MAX_POSES`].
pub fn poses(m: &Machine, base_dir: &Path) -> Result<Vec<Pose>> {
    let (p, file) = (&m.file.positions, m.source());
    if let Some(grid) = &p.grid {
        let total = grid.values().try_fold(1usize, |acc, r| acc.checked_mul(r.count));
        if total.is_none_or(|t| t > MAX_POSES) {
            let counts: Vec<String> = grid.iter().map(|(a, r)| format!("{a}: {}", r.count)).collect();
            return Err(problem(
                file,
                "positions.grid",
                format!(
                    "the grid ({}) makes {} poses; a sweep takes at most {MAX_POSES}: split it into \
                     several runs",
                    counts.join(", "),
                    total.map_or("more than 10¹⁹".into(), |t| t.to_string())
                ),
            ));
        }
        let mut out = vec![Pose::new()];
        for (axis, r) in grid {
            let vals: Vec<f64> = if r.count == 1 {
                vec![r.from]
            } else {
                (0..r.count)
                    .map(|i| r.from + (r.to - r.from) * i as f64 / (r.count - 1) as f64)
                    .collect()
            };
            out = out
                .into_iter()
                .flat_map(|pose| {
                    vals.iter().map(move |&v| {
                        let mut q = pose.clone();
                        q.insert(axis.clone(), v);
                        q
                    })
                })
                .collect();
        }
        return Ok(out);
    }
    if let Some(list) = &p.list {
        return Ok(list.clone());
    }
    let csv_path = p
        .csv
        .as_ref()
        .ok_or_else(|| problem(file, "positions", "no positions".into()))?;
    let full = base_dir.join(csv_path);
    let mut reader = csv::Reader::from_path(&full)
        .map_err(|e| problem(file, "positions.csv", format!("{}: {e}", full.display())))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| problem(file, "positions.csv", format!("{}: {e}", full.display())))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    let mut ranges = Vec::with_capacity(header.len());
    for (c, h) in header.iter().enumerate() {
        let Some(axis) = m.axis_ids().find(|&a| m.axis_name(a) == h) else {
            return Err(problem(
                file,
                "positions.csv",
                format!("{}: column `{h}` is not an axis", full.display()),
            ));
        };
        if header[..c].contains(h) {
            return Err(problem(
                file,
                "positions.csv",
                format!("{}: axis `{h}` has two columns", full.display()),
            ));
        }
        ranges.push(m.axis(axis).range);
    }
    let missing: Vec<String> = m
        .axis_ids()
        .map(|a| m.axis_name(a))
        .filter(|a| !header.iter().any(|h| h == a))
        .map(|a| format!("`{a}`"))
        .collect();
    if !missing.is_empty() {
        return Err(problem(
            file,
            "positions.csv",
            format!("{}: no column for axis {}", full.display(), missing.join(", ")),
        ));
    }
    let mut out = Vec::new();
    for (row, rec) in reader.records().enumerate() {
        if row == MAX_POSES {
            return Err(problem(
                file,
                "positions.csv",
                format!(
                    "{} has more than {MAX_POSES} rows, the most poses a sweep takes: split it",
                    full.display()
                ),
            ));
        }
        let rec = rec.map_err(|e| problem(file, "positions.csv", format!("{}: {e}", full.display())))?;
        let mut pose = Pose::new();
        for (c, (h, v)) in header.iter().zip(rec.iter()).enumerate() {
            let at = || format!("{}, row {}", full.display(), row + 2);
            let x: f64 = v.trim().parse().map_err(|_| {
                problem(
                    file,
                    "positions.csv",
                    format!("{}: `{v}` in column `{h}` is not a number", at()),
                )
            })?;
            // The validated ranges' tolerance, so a toolpath may end exactly on a limit.
            let [lo, hi] = ranges[c];
            if !(x.is_finite() && x >= lo - 1e-12 && x <= hi + 1e-12) {
                return Err(problem(
                    file,
                    "positions.csv",
                    format!("{}: {h} = {v} lies outside the axis's range [{lo}, {hi}]", at()),
                ));
            }
            pose.insert(h.clone(), x);
        }
        out.push(pose);
    }
    Ok(out)
}

/// The receptances of the machine's outputs from the coupled matrix at the named points, in the
/// description's order. Rows and columns are labelled with the output's directions at point id 0
/// (response) and 1 (excitation).
pub fn outputs(m: &Machine, coupled: &FrfArray, named: &[NamedPoint]) -> Result<Vec<(String, FrfArray)>> {
    (0..m.outputs().len())
        .map(|i| Ok((m.file.outputs[i].name.clone(), output(m, i, coupled, named)?)))
        .collect()
}

/// The receptance of output `index` (into [`Machine::outputs`]), as [`outputs`] gives it.
pub fn output(m: &Machine, index: usize, coupled: &FrfArray, named: &[NamedPoint]) -> Result<FrfArray> {
    let (Some(o), Some(spec)) = (m.outputs().get(index), m.file.outputs.get(index)) else {
        return Err(problem(
            m.source(),
            "outputs",
            format!("no output {index}: the machine has {}", m.outputs().len()),
        ));
    };
    if named.len() != m.named_ids().len() {
        return Err(problem(
            m.source(),
            "points",
            format!(
                "{} named points given for the machine's {}",
                named.len(),
                m.named_ids().len()
            ),
        ));
    }
    let dirs = &o.directions;
    let label = |p: NamedId, d: Direction| named[p.index()].labels[d.index()];
    let (resp, exc, wp) = (o.point, o.excitation, o.relative_to);
    let name = &spec.name;
    let rows = DofSet::new(dirs.iter().map(|&d| Dof::new(0, d)).collect(), name)?;
    let cols = DofSet::new(dirs.iter().map(|&d| Dof::new(1, d)).collect(), name)?;
    let mut frf = FrfArray::zeros(coupled.grid().clone(), rows, cols);
    // Label lookups once per output, not per line.
    let row_of = |p: NamedId, d: Direction| coupled.outputs().require(&label(p, d), name);
    let col_of = |p: NamedId, d: Direction| coupled.inputs().require(&label(p, d), name);
    let mut terms: Vec<Vec<(usize, usize, f64)>> = Vec::with_capacity(dirs.len() * dirs.len());
    for &di in dirs {
        for &dj in dirs {
            // Relative receptance: displacement tool − workpiece for the force pair +F at the
            // tool, −F at the workpiece.
            let pairs = match wp {
                None => vec![(resp, exc, 1.0)],
                Some(w) => vec![(resp, exc, 1.0), (resp, w, -1.0), (w, exc, -1.0), (w, w, 1.0)],
            };
            terms.push(
                pairs
                    .into_iter()
                    .map(|(a, b, s)| Ok((row_of(a, di)?, col_of(b, dj)?, s)))
                    .collect::<Result<_>>()?,
            );
        }
    }
    let n = dirs.len();
    for f in 0..coupled.grid().len() {
        let g = coupled.at(f);
        let mut dst = frf.at_mut(f);
        for (t, term) in terms.iter().enumerate() {
            dst[(t / n, t % n)] = term.iter().map(|&(r, c, s)| g[(r, c)] * s).sum();
        }
    }
    Ok(frf)
}

/// The outputs at one pose.
#[derive(Debug, Clone)]
pub struct PoseOutputs {
    /// Index of the pose in the sweep.
    pub index: usize,
    /// The pose.
    pub pose: Pose,
    /// Output name and receptance, in the description's order.
    pub outputs: Vec<(String, FrfArray)>,
    /// Per stage of the plan, in stage order: its interface's worst line at this pose.
    pub conditions: Vec<StageCondition>,
}

/// Figures of a finished sweep.
#[derive(Debug, Clone, Copy)]
pub struct SweepStats {
    /// Poses evaluated.
    pub poses: usize,
    /// Stage evaluations answered from the cache.
    pub cache_hits: usize,
    /// Stage evaluations computed.
    pub stage_evaluations: usize,
    /// Projections of kept track nodes onto a window answered from the cache.
    pub projection_hits: usize,
}

/// How [`sweep`] runs.
#[derive(Clone)]
pub struct SweepOptions<'a> {
    /// Poses computed together on the thread pool: results reach the sink a chunk at a time,
    /// and at most two chunks are held at once. 0 counts as 1.
    pub chunk: usize,
    /// How every stage is coupled.
    pub coupling: CouplingOptions,
    /// Called as poses finish, `(done, total)`, from worker threads.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl Default for SweepOptions<'_> {
    /// Chunks of 64 poses, [`CouplingOptions::default`], no progress reports.
    fn default() -> Self {
        Self {
            chunk: 64,
            coupling: CouplingOptions::default(),
            progress: None,
        }
    }
}

/// Where a sweep's results go: one call per pose, in pose order, on the thread that called
/// [`sweep`]. An error stops the sweep (after the chunk being computed) and is returned as it
/// is: a sink that stops for its own reason (a file it cannot write, a signal) returns
/// [`MachineError::Stopped`] and keeps its reason. Closures `FnMut(PoseOutputs) -> Result<()>`
/// are sinks.
pub trait PoseSink {
    /// Takes one pose's results.
    fn take(&mut self, result: PoseOutputs) -> Result<()>;
}

impl<F: FnMut(PoseOutputs) -> Result<()>> PoseSink for F {
    fn take(&mut self, result: PoseOutputs) -> Result<()> {
        self(result)
    }
}

/// Evaluates every pose of `model` and hands the results to `sink` in pose order, while the
/// next chunk of poses is computed on the thread pool, so a sink that writes files does not
/// leave the workers idle. Stage results are cached over the sweep
/// ([`StageCache::for_model`]).
pub fn sweep(model: &Model, poses: &[Pose], options: &SweepOptions<'_>, mut sink: impl PoseSink) -> Result<SweepStats> {
    let cache = StageCache::for_model(model, poses)?.with_options(options.coupling.clone());
    let m = model.machine();
    let done = AtomicUsize::new(0);
    let total = poses.len();
    let chunk = options.chunk.max(1);
    let compute = |c: usize| -> Vec<Result<PoseOutputs>> {
        let start = c * chunk;
        poses[start..(start + chunk).min(total)]
            .par_iter()
            .enumerate()
            .map(|(i, pose)| {
                let staged = model.couple(pose, &cache)?;
                let outs = outputs(m, &staged.receptance, &staged.named)?;
                let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(progress) = options.progress {
                    progress(finished, total);
                }
                Ok(PoseOutputs {
                    index: start + i,
                    pose: pose.clone(),
                    outputs: outs,
                    conditions: staged.conditions,
                })
            })
            .collect()
    };
    let chunks = total.div_ceil(chunk);
    let mut current = if chunks > 0 { compute(0) } else { Vec::new() };
    for c in 0..chunks {
        let mut next = Vec::new();
        let results = std::mem::take(&mut current);
        rayon::in_place_scope(|scope| -> Result<()> {
            if c + 1 < chunks {
                scope.spawn(|_| next = compute(c + 1));
            }
            for r in results {
                sink.take(r?)?;
            }
            Ok(())
        })?;
        current = next;
    }
    Ok(SweepStats {
        poses: total,
        cache_hits: cache.hits(),
        stage_evaluations: cache.misses(),
        projection_hits: cache.projection_hits(),
    })
}
