//! `rcsa verify`: FBS against (a) the modal-coordinate assembly of the same modes and (b) the
//! full-order FE models, as a table or, with `--json`, one JSON document (`rcsa-verify-1`) for
//! scripts and CI. Both forms carry the same figures; the exit code says whether they pass.

use std::path::PathBuf;

use anyhow::Result;
use rcsa_core::{FrequencyGrid, FrfArray};
use rcsa_machine::build::Substructure;
use rcsa_machine::plan::Plan;
use rcsa_machine::pose::{check_windows, pose_at, NamedPoint, Pose};
use rcsa_machine::resolved::PointSource;
use rcsa_machine::stages::{StageCache, StageCondition};
use rcsa_machine::verify::{direct_at_points, modal_assembly_at_pose, without_residuals};
use rcsa_machine::{Machine, Model, NamedId};
use serde_json::{json, Map, Value};

use crate::commands::{axis_names, build_announced, cli_positions, label_of, load, located, name, start_threads};
use crate::{say, BadInput, VerificationFailed};

/// Largest accepted difference of check (a), relative to the largest |G| of each line: the
/// two computations differ by round-off only.
const ROUND_OFF: f64 = 1e-9;

/// Arguments of `rcsa verify` (also its `--help`).
#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// Machine description (YAML).
    pub file: PathBuf,
    /// Positions as for `run` (default: every axis at its minimum, middle and maximum).
    #[arg(long)]
    pub positions: Option<String>,
    /// Largest accepted truncation error (b), relative to the largest |G| of each band.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub tol: f64,
    /// Frequency lines of the direct reference (one factorisation of the whole coupled mesh each;
    /// log-spaced over the file's band).
    #[arg(long, default_value_t = 12)]
    pub lines: usize,
    /// Worker threads (default: all cores). The reference solves that many lines at once,
    /// each with its own factorisation: bound it where memory is short.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON document (`rcsa-verify-1`: every figure of both checks and whether
    /// they pass) instead of the table; the exit code is the same.
    #[arg(long)]
    pub json: bool,
}

/// A pose as `{axis: value}`, in the file's axis order.
fn pose_json(axes: &[String], pose: &Pose) -> Value {
    let mut o = Map::new();
    for a in axes {
        if let Some(v) = pose.get(a) {
            o.insert(a.clone(), json!(v));
        }
    }
    Value::Object(o)
}

fn condition_json(c: Option<StageCondition>) -> Value {
    match c {
        Some(c) => json!({ "rcond": c.rcond, "stage": c.stage + 1, "hz": c.hz }),
        None => Value::Null,
    }
}

/// The most reference lines `--lines` may ask for.
const MAX_VERIFY_LINES: usize = 10_000;

/// What both checks work on: the machine and its substructures, the poses and the reference's
/// lines, and how the figures are shown.
struct Checks<'a> {
    m: &'a Machine,
    subs: &'a [Substructure],
    plan: &'a Plan,
    poses: &'a [Pose],
    grid: &'a FrequencyGrid,
    axes: Vec<String>,
    /// The machine file's text and name, for error locations.
    text: &'a str,
    file: &'a str,
    /// JSON at the end instead of the table as it is computed.
    json: bool,
}

/// A line of the table, printed as it is computed (check (b) can take minutes); nothing with
/// `--json`.
macro_rules! table {
    ($c:expr, $($t:tt)*) => {
        if !$c.json {
            say!($($t)*);
        }
    };
}

/// Check (a)'s figures, and the staged FBS at each pose that check (b) compares.
struct RoundOff {
    /// Per pose: the JSON row.
    rows: Vec<Value>,
    /// Per pose: the coupled receptance and the named points' labels in it.
    fbs: Vec<(FrfArray, Vec<NamedPoint>)>,
    /// Whether the residual flexibility was left out of (a).
    without_residual: bool,
    passed: bool,
}

/// Check (b)'s JSON and whether it passed.
struct Truncation {
    json: Value,
    passed: bool,
}

/// `rcsa verify`.
pub fn verify(args: &VerifyArgs) -> Result<()> {
    let (file, tol, lines) = (args.file.as_path(), args.tol, args.lines);
    if !(tol.is_finite() && tol > 0.0) {
        return Err(BadInput(format!("--tol {tol}: give a positive tolerance")).into());
    }
    if lines < 3 {
        return Err(BadInput(format!("--lines {lines}: give at least 3 lines")).into());
    }
    if lines > MAX_VERIFY_LINES {
        return Err(BadInput(format!(
            "--lines {lines}: at most {MAX_VERIFY_LINES} (each line factors the whole coupled mesh once; the check's bands need tens)"
        ))
        .into());
    }
    start_threads(args.threads)?;
    let (text, m) = load(file)?;
    let f = name(file);
    let (m, list) = match args.positions.as_deref() {
        Some(spec) => cli_positions(m, spec)?,
        None => {
            let mut list = vec![pose_at(&m, 0.0), pose_at(&m, 0.5), pose_at(&m, 1.0)];
            // A machine without axes has one pose.
            list.dedup();
            (m, list)
        }
    };
    let subs: Vec<Substructure> = build_announced(&m, &text, &f)?;
    located(check_windows(&m, &subs), &text, &f)?;
    let plan = located(rcsa_machine::plan::plan(&m), &text, &f)?;
    let full = m.grid();
    let (start, stop) = (full.hz()[0], full.hz()[full.len() - 1]);
    let grid = FrequencyGrid::logarithmic(start, stop, lines)?;
    let checks = Checks {
        m: &m,
        subs: &subs,
        plan: &plan,
        poses: &list,
        grid: &grid,
        axes: axis_names(&m),
        text: &text,
        file: &f,
        json: args.json,
    };
    let round_off = checks.round_off()?;
    let truncation = checks.truncation(&round_off.fbs, tol)?;
    let passed = round_off.passed && truncation.passed;
    if args.json {
        let document = json!({
            "format": "rcsa-verify-1",
            "file": f,
            "lines": { "count": grid.len(), "from_hz": start, "to_hz": stop, "spacing": "logarithmic" },
            "round_off": {
                "limit": ROUND_OFF,
                "residual_flexibility_left_out": round_off.without_residual,
                "poses": round_off.rows,
            },
            "truncation": truncation.json,
            "passed": passed,
        });
        say!("{}", serde_json::to_string_pretty(&document)?);
    }
    if !passed {
        table!(checks, "verification FAILED");
        return Err(VerificationFailed.into());
    }
    table!(checks, "verification passed");
    Ok(())
}

impl Checks<'_> {
    fn located<T>(&self, r: rcsa_machine::Result<T>) -> Result<T> {
        located(r, self.text, self.file)
    }

    /// (a): staged FBS against the modal-coordinate assembly of the same modes. That assembly
    /// has no place for residual flexibility, so (a) couples the retained modes alone; (b)
    /// checks the model as `run` couples it.
    fn round_off(&self) -> Result<RoundOff> {
        let (m, grid) = (self.m, self.grid);
        let without_residual = without_residuals(self.subs);
        let modal_subs = without_residual.as_deref().unwrap_or(self.subs);
        let model =
            |subs: &[Substructure]| self.located(Model::new(m.clone(), subs.to_vec(), self.plan.clone(), grid.clone()));
        let full = model(self.subs)?;
        let retained = without_residual.as_deref().map(model).transpose()?;
        let (cache, retained_cache) = (StageCache::default(), StageCache::default());
        table!(
            self,
            "(a) FBS vs the coupled model assembled in the same modal coordinates (limit {ROUND_OFF:e}):"
        );
        if without_residual.is_some() {
            table!(
                self,
                "  (residual flexibility left out here: the assembly has the retained modes only)"
            );
        }
        let mut out = RoundOff {
            rows: Vec::new(),
            fbs: Vec::new(),
            without_residual: without_residual.is_some(),
            passed: true,
        };
        for pose in self.poses {
            let staged = self.located(full.couple(pose, &cache))?;
            let (condition, retained_fbs) = match &retained {
                Some(r) => {
                    let plain = self.located(r.couple(pose, &retained_cache))?;
                    (plain.worst_condition(), Some(plain.receptance))
                }
                None => (staged.worst_condition(), None),
            };
            let (fbs, named) = (staged.receptance, staged.named);
            let compared = retained_fbs.as_ref().unwrap_or(&fbs);
            let reference = self.located(modal_assembly_at_pose(m, modal_subs, pose, grid))?;
            let mut worst = 0.0f64;
            for fi in 0..grid.len() {
                let scale = reference.at(fi).norm_max();
                for a in named.iter().flat_map(|n| n.labels) {
                    for b in named.iter().flat_map(|n| n.labels) {
                        let d = compared.get_by_label(fi, &a, &b)? - reference.get_by_label(fi, &a, &b)?;
                        worst = worst.max(d.norm() / scale);
                    }
                }
            }
            let ok = worst <= ROUND_OFF;
            out.passed &= ok;
            let (interface, verdict) = crate::report::round_off_verdict(ok, condition, ROUND_OFF);
            table!(
                self,
                "  {:<40} worst relative difference {worst:.2e}{interface}  {verdict}",
                label_of(&self.axes, pose)
            );
            out.rows.push(json!({
                "pose": pose_json(&self.axes, pose),
                "worst": worst,
                "worst_interface": condition_json(condition),
                "ok": ok,
                "verdict": verdict,
            }));
            out.fbs.push((fbs, named));
        }
        Ok(out)
    }

    /// (b): truncation error of the staged FBS `fbs` (one per pose) against direct assembly of
    /// the full-order FE models, per output, direction and band; skipped where a substructure
    /// has no FE model.
    fn truncation(&self, fbs: &[(FrfArray, Vec<NamedPoint>)], tol: f64) -> Result<Truncation> {
        let (m, grid) = (self.m, self.grid);
        if let Some(s) = self.subs.iter().find(|s| s.fe.is_none()) {
            let reason = format!(
                "`{}` is known by modal data only; the full-order reference needs FE models",
                s.name
            );
            table!(self, "(b) skipped: {reason}");
            return Ok(Truncation {
                json: json!({ "limit": tol, "skipped": reason, "rows": [] }),
                passed: true,
            });
        }
        table!(
            self,
            "(b) FBS vs direct assembly of the full-order models, per output, direction and band (limit {tol:e}):"
        );
        let partially_damped = self.partially_damped()?;
        let nb = 3;
        let bands: Vec<(usize, usize)> = (0..nb)
            .map(|b| (b * grid.len() / nb, (b + 1) * grid.len() / nb))
            .collect();
        table!(
            self,
            "  {:<40} {:<16} {:<4} {}",
            "pose",
            "output",
            "dir",
            bands
                .iter()
                .map(|&(a, b)| format!("{:>7.0}–{:<7.0} Hz", grid.hz()[a], grid.hz()[b - 1]))
                .collect::<Vec<_>>()
                .join(" ")
        );
        // Outputs on node points only: the direct reference has no virtual points.
        let node_points: Vec<NamedId> = m
            .named_ids()
            .filter(|&p| !matches!(m.named(p).source, PointSource::Patch { .. }))
            .collect();
        let specs = &m.file().outputs;
        let checked: Vec<usize> = (0..m.outputs().len())
            .filter(|&i| {
                let o = &m.outputs()[i];
                [Some(o.point), Some(o.excitation), o.relative_to]
                    .into_iter()
                    .flatten()
                    .all(|p| node_points.contains(&p))
            })
            .collect();
        let mut skipped_outputs = Vec::new();
        for (_, o) in specs.iter().enumerate().filter(|(i, _)| !checked.contains(i)) {
            table!(self, "  output {} skipped: it uses a patch point", o.name);
            skipped_outputs.push(json!(o.name));
        }
        let (mut rows, mut passed) = (Vec::new(), true);
        for (pose, (fbs, named)) in self.poses.iter().zip(fbs) {
            // The same output formulas on both (relative outputs need the cross terms).
            let direct = self.located(direct_at_points(m, self.subs, pose, grid, &node_points))?;
            for &i in &checked {
                let (spec, name) = (&specs[i], &specs[i].name);
                let a = rcsa_machine::sweep::output(m, i, fbs, named)?;
                let b = rcsa_machine::sweep::output(m, i, &direct, named)?;
                for (d, dir) in spec.directions.iter().enumerate() {
                    let errs: Vec<f64> = bands
                        .iter()
                        .map(|&(lo, hi)| {
                            let scale = (lo..hi).map(|fi| b.at(fi)[(d, d)].norm()).fold(0.0, f64::max);
                            (lo..hi)
                                .map(|fi| (a.at(fi)[(d, d)] - b.at(fi)[(d, d)]).norm() / scale)
                                .fold(0.0, f64::max)
                        })
                        .collect();
                    let ok = errs.iter().all(|&e| e <= tol);
                    passed &= ok;
                    table!(
                        self,
                        "  {:<40} {name:<16} {dir:<4} {} {}",
                        label_of(&self.axes, pose),
                        errs.iter().map(|e| format!("{e:>18.2e}")).collect::<Vec<_>>().join(" "),
                        if ok { "ok" } else { "FAILED" }
                    );
                    rows.push(json!({
                        "pose": pose_json(&self.axes, pose),
                        "output": name,
                        "direction": dir.to_string(),
                        "errors": errs,
                        "ok": ok,
                    }));
                }
            }
        }
        let json = json!({
            "limit": tol,
            "skipped": null,
            "bands_hz": bands.iter().map(|&(lo, hi)| [grid.hz()[lo], grid.hz()[hi - 1]]).collect::<Vec<_>>(),
            "partially_damped": partially_damped,
            "skipped_outputs": skipped_outputs,
            "rows": rows,
        });
        Ok(Truncation { json, passed })
    }

    /// A sparse-solved model has only its lowest modes: the reference's modal damping
    /// (C = M Φ diag(2ζω) Φᵀ M) damps those, and its higher modes are undamped. Says so of
    /// each such substructure.
    fn partially_damped(&self) -> Result<Vec<Value>> {
        let mut out = Vec::new();
        for s in self.subs {
            let Some(fe) = &s.fe else { continue };
            let n = fe.assemble()?.nfree();
            let computed = s.full_modal.nmodes();
            if computed < n {
                let top = s
                    .full_modal
                    .omega()
                    .last()
                    .map_or(0.0, |w| w / (2.0 * std::f64::consts::PI));
                table!(
                    self,
                    "  (`{}`: the reference damps the {computed} computed modes of {n} DOFs, up to {top:.0} Hz; \
                     the higher modes are undamped)",
                    s.name
                );
                out.push(json!({
                    "substructure": s.name,
                    "damped_modes": computed,
                    "dofs": n,
                    "up_to_hz": top,
                }));
            }
        }
        Ok(out)
    }
}
