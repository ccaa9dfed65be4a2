//! What a run draws and records after its sweep: per channel the Bode plot of the chosen poses,
//! and per swept axis the colour map of |G| and the trend of the dominant mode and dynamic
//! stiffness; and `run.json`, the run's inputs, plan, timings and files.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use rcsa_machine::pose::Pose;
use rcsa_machine::sweep::SweepStats;
use rcsa_machine::Machine;

use super::sinks::Collector;
use crate::commands::label_of;
use crate::plots;
use crate::report::Channel;

/// Draws every plot of a sweep over `poses` into `out`; returns the files written.
pub fn plots(out: &Path, m: &Machine, poses: &[Pose], channels: &[Channel], c: &Collector) -> Result<Vec<PathBuf>> {
    let (report, curves) = (&c.report, &c.curves);
    let hz = m.grid().hz();
    let axes = &report.axes;
    let mut files = Vec::new();
    for (k, ch) in channels.iter().enumerate() {
        let tag = format!("{}_{}{}", ch.output, ch.direction, ch.direction);
        let bode: Vec<(String, Vec<rcsa_core::c64>)> = curves
            .bode
            .iter()
            .map(|&i| (label_of(axes, &poses[i]), curves.get(i, k).to_vec()))
            .collect();
        files.extend(plots::bode(
            &out.join(format!("{tag}_bode")),
            &format!(
                "{} — G_{}{} at {} poses",
                ch.output,
                ch.direction,
                ch.direction,
                bode.len()
            ),
            hz,
            &bode,
        )?);
        for (a, line) in &curves.lines {
            let unit = m.axis_named(a).map_or("", |id| m.axis(id).unit());
            let values: Vec<f64> = line.iter().map(|&i| poses[i][a]).collect();
            let mags: Vec<Vec<f64>> = line
                .iter()
                .map(|&i| curves.get(i, k).iter().map(|z| z.norm()).collect())
                .collect();
            let axis_label = format!("{a} ({unit})");
            files.extend(plots::colour_map(
                &out.join(format!("{tag}_map_{a}")),
                &format!("{} — |G_{}{}| over {a}", ch.output, ch.direction, ch.direction),
                &axis_label,
                hz,
                &values,
                &mags,
            )?);
            let dominant: Vec<Option<f64>> = line.iter().map(|&i| report.poses[i].1[k].dominant_hz()).collect();
            let stiffness: Vec<f64> = line
                .iter()
                .map(|&i| report.poses[i].1[k].dynamic_stiffness() * 1e-6)
                .collect();
            files.extend(plots::trend(
                &out.join(format!("{tag}_trend_{a}")),
                &format!("{} — dominant mode and dynamic stiffness over {a}", ch.output),
                &axis_label,
                &values,
                &dominant,
                &stiffness,
            )?);
        }
    }
    Ok(files)
}

/// Seconds each phase of a run took.
#[derive(Debug, Clone, Copy)]
pub struct Timings {
    /// Loading, building and planning.
    pub build: f64,
    /// The sweep with its result files.
    pub sweep: f64,
    /// The plots.
    pub plots: f64,
    /// Everything, up to `run.json`.
    pub total: f64,
}

/// What `run.json` records besides the model and the collected report.
pub struct Record<'a> {
    /// The machine file's name as given.
    pub file: &'a str,
    /// Its text, and the `--positions` override if any: the inputs' fingerprint.
    pub inputs: [&'a [u8]; 2],
    /// The poses swept.
    pub poses: usize,
    /// The cutting coefficient of b_lim, if any.
    pub ks: Option<f64>,
    /// Per output: its receptance files.
    pub receptance_files: Vec<Vec<String>>,
    /// The plots written.
    pub plots: &'a [PathBuf],
    /// The sweep's cache figures.
    pub stats: SweepStats,
    /// `--condition-estimate`'s name.
    pub estimate: String,
    /// The phases' times.
    pub timings: Timings,
}

/// `run.json`'s content.
pub fn run_json(model: &rcsa_machine::Model, c: &Collector, r: &Record<'_>) -> Result<serde_json::Value> {
    let (m, plan, grid, report) = (model.machine(), model.plan(), model.grid(), &c.report);
    let t = r.timings;
    let outputs: Vec<serde_json::Value> = m
        .file()
        .outputs
        .iter()
        .zip(&r.receptance_files)
        .map(|(o, files)| serde_json::json!({ "name": o.name, "receptances": files }))
        .collect();
    Ok(serde_json::json!({
        "rcsa_version": env!("CARGO_PKG_VERSION"),
        "machine": m.file().name,
        "file": r.file,
        "inputs_hash": fnv1a(&r.inputs),
        "positions": r.poses,
        "axes": report.axes,
        "frequency": { "start_hz": grid.hz()[0], "stop_hz": grid.hz()[grid.len() - 1], "lines": grid.len() },
        "cutting_coefficient": r.ks,
        "plan": serde_json::from_str::<serde_json::Value>(&plan.to_json()).context("plan JSON")?,
        "timings_s": { "build": t.build, "sweep": t.sweep, "plots": t.plots, "total": t.total },
        "cache": { "stage_evaluations": r.stats.stage_evaluations, "cache_hits": r.stats.cache_hits, "projection_hits": r.stats.projection_hits },
        "outputs": outputs,
        "summary": "summary.csv",
        "plots": r.plots.iter().filter_map(|p| p.file_name().and_then(|n| n.to_str())).collect::<Vec<_>>(),
        "report": "report.md",
        "interface_conditioning": {
            "csv": "conditioning.csv",
            "estimate": r.estimate,
            "stages": report.worst_conditions().iter().map(|w| serde_json::json!({
                "stage": w.condition.stage + 1,
                "contacts": plan.stages[w.condition.stage].contact_names,
                "worst_rcond": w.condition.rcond,
                "at_hz": w.condition.hz,
                "pose": report.poses[w.pose].0,
            })).collect::<Vec<_>>(),
        },
        "threads": rayon::current_num_threads(),
        "instruction_set": rcsa_core::instruction_set().name(),
    }))
}

/// FNV-1a, 64 bit: a stable fingerprint of the inputs for the run summary.
fn fnv1a(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
    }
    format!("fnv1a64:{h:016x}")
}
