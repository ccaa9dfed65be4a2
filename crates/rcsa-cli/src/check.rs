//! `rcsa validate` and `rcsa plan`: a machine file checked and summarised (with a dry run of
//! its first position), and its coupling stages.

use std::path::{Path, PathBuf};

use anyhow::Result;
use rcsa_machine::pose::check_windows;
use rcsa_machine::sweep::{poses, sweep, PoseOutputs, SweepOptions};
use rcsa_machine::Model;

use crate::commands::{build_announced, load, located, name};
use crate::say;

/// Arguments of `rcsa validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Machine description (YAML).
    pub file: PathBuf,
    /// Check the file alone: schema, names, ranges and limits, without building the
    /// substructures (no modal analysis, window check or dry run).
    #[arg(long)]
    pub skip_build: bool,
}

/// `rcsa validate`.
pub fn validate(args: &ValidateArgs) -> Result<()> {
    let file = args.file.as_path();
    let (text, m) = load(file)?;
    let f = name(file);
    if args.skip_build {
        let mf = m.file();
        say!(
            "{f}: valid as a file (not built: no modal analysis, window check or dry run). `{}`: {} substructures, {} axes, {} contacts, {} outputs.",
            mf.name,
            mf.substructures.len(),
            mf.axes.len(),
            mf.contacts.len(),
            mf.outputs.len()
        );
        return Ok(());
    }
    let subs = build_announced(&m, &text, &f)?;
    located(check_windows(&m, &subs), &text, &f)?;
    located(rcsa_machine::pose::named_points(&m, &subs), &text, &f)?;
    let plan = located(rcsa_machine::plan::plan(&m), &text, &f)?;
    let base = file.parent().unwrap_or(Path::new("."));
    let list = located(poses(&m, base), &text, &f)?;
    let n_poses = list.len();
    // A dry run: the first position coupled as `run` couples it, so that what only the coupling
    // meets (an FRF file's grid and range, its missing pairs, a singular interface) is found here.
    let grid = m.grid().clone();
    let model = located(Model::new(m, subs, plan, grid), &text, &f)?;
    let dry_run = SweepOptions {
        chunk: 1,
        ..SweepOptions::default()
    };
    located(
        sweep(&model, &list[..n_poses.min(1)], &dry_run, |_: PoseOutputs| Ok(())),
        &text,
        &f,
    )?;
    let (m, subs, plan) = (model.machine(), model.substructures(), model.plan());
    let mf = m.file();
    let subs_text = subs
        .iter()
        .map(|s| match &s.frf {
            Some(d) => format!(
                "{} (FRFs at {} DOFs, {} lines{})",
                s.name,
                d.receptance.outputs().len(),
                d.receptance.grid().len(),
                if d.estimated { ", cross terms estimated" } else { "" }
            ),
            None => format!(
                "{} ({} DOFs, {} modes{}{})",
                s.name,
                s.full_modal.dofs().len(),
                s.modal.nmodes(),
                // The residual is formed at (and the model keeps) the contacts' and points' DOFs.
                if s.modal.residual().is_some() {
                    format!(" + residual at {} DOFs", s.modal.dofs().len())
                } else {
                    String::new()
                },
                if s.fe.is_none() { ", from modal data" } else { "" }
            ),
        })
        .collect::<Vec<_>>()
        .join(", ");
    let axes_text = m
        .axis_ids()
        .map(|a| {
            let (axis, [lo, hi]) = (m.axis(a), m.axis(a).range);
            format!(
                "{} {} {lo}…{hi} {}",
                m.axis_name(a),
                if axis.is_rotary() { "rotary" } else { "linear" },
                axis.unit()
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let dofs: usize = subs.iter().map(|s| s.full_modal.dofs().len()).sum();
    say!(
        "{f}: valid. `{}`: {} substructures ({subs_text}; {dofs} DOFs in all), {} axes ({}), {} contacts coupled in {} stages, {} named points, {} outputs, {} positions (the first coupled as a dry run), {} frequency lines from {} to {} Hz.",
        mf.name,
        subs.len(),
        mf.axes.len(),
        if axes_text.is_empty() { "none".into() } else { axes_text },
        mf.contacts.len(),
        plan.stages.len(),
        mf.points.len(),
        mf.outputs.len(),
        n_poses,
        mf.frequency.lines,
        mf.frequency.start_hz,
        mf.frequency.stop_hz
    );
    Ok(())
}

/// Arguments of `rcsa plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Machine description (YAML).
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `rcsa plan`.
pub fn plan(args: &PlanArgs) -> Result<()> {
    let (file, json) = (args.file.as_path(), args.json);
    let (text, m) = load(file)?;
    let p = located(rcsa_machine::plan::plan(&m), &text, &name(file))?;
    if json {
        say!("{}", p.to_json());
    } else {
        crate::emit(&p.to_text());
    }
    Ok(())
}
