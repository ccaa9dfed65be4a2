//! `rcsa run`: the sweep of a machine, its results written by sinks as the poses arrive, then
//! the figures drawn from what the sinks kept.
//!
//! 1. [`prepare`]: check the arguments, load the machine, take the positions, build the model.
//! 2. Open the result files ([`sinks::ResultFile`]s) and the report's [`sinks::Collector`].
//! 3. Sweep: every pose goes to each sink, in pose order; the first error or a signal stops it.
//! 4. Rename the files into place, draw the plots, write `report.md`, `summary.csv` and
//!    `run.json` ([`figures`]).
//! 5. Print the report (or only its warnings with `--quiet`).

mod figures;
mod sinks;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use rcsa_core::{ConditionEstimate, CouplingOptions};
use rcsa_machine::pose::{check_windows, Pose};
use rcsa_machine::sweep::{poses, sweep, SweepOptions};
use rcsa_machine::{Machine, Model};

use crate::commands::{build_announced, cli_positions, load, located, name, not_a_file, start_threads};
use crate::npy::NpyArrays;
use crate::report::{Report, StageLabel, WARN_RCOND};
use crate::write::write_atomic;
use crate::{say, BadInput};
use figures::{Record, Timings};
use sinks::{Collector, ConditioningCsv, Curves, ReceptanceCsv, ResultFile, RunSink, UffFiles};

/// Arguments of `rcsa run` (also its `--help`).
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Machine description (YAML).
    pub file: PathBuf,
    /// Output directory (default: `out/<file stem>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override the file's positions: `axis=from:to:count` or `axis=value`, comma
    /// separated (a grid), or the path of a CSV file with one column per axis.
    #[arg(long)]
    pub positions: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Cutting coefficient K_s (N/m²) for the limiting depth of cut (overrides the file).
    /// Negative numbers are taken as values (and refused as coefficients), not as flags.
    #[arg(long, allow_negative_numbers = true)]
    pub ks: Option<f64>,
    /// No progress bar and no report table on stdout.
    #[arg(long, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Also print per-pose timings and cache figures.
    #[arg(long)]
    pub verbose: bool,
    /// Also write each output as UFF dataset 58 (`uff/<output>_poseNNNNN.uff`).
    #[arg(long)]
    pub uff: bool,
    /// Where the full receptances go: `auto` (a NumPy array `<output>.npy` per output,
    /// complex128 of shape (poses, lines, outputs, inputs), and `<output>.csv` too while it
    /// would stay below `--csv-limit`), `npy`, `csv`, `both` or `none`. `summary.csv` (one row
    /// per pose and output direction) is written in every case.
    #[arg(long, value_enum, default_value_t = Receptances::Auto)]
    pub receptances: Receptances,
    /// The largest receptance CSV `--receptances auto` writes, in MB (estimated before the
    /// sweep from poses × lines × direction pairs).
    #[arg(long, default_value_t = 256.0, allow_negative_numbers = true)]
    pub csv_limit: f64,
    /// How each interface's reciprocal condition number is estimated (`conditioning.csv`):
    /// `hager-higham` (LAPACK's iteration, two to ten solves per batch of lines) or
    /// `first-probe` (its first solve only: faster, never below hager-higham's figure).
    /// The receptances are the same either way.
    #[arg(long, value_enum, default_value_t = Estimate::HagerHigham)]
    pub condition_estimate: Estimate,
}

/// `--receptances`: which files hold the full receptances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Receptances {
    /// `.npy` always, CSV below `--csv-limit`.
    Auto,
    /// `.npy` only.
    Npy,
    /// CSV only.
    Csv,
    /// Both.
    Both,
    /// Neither (the summary, conditioning, plots and report only).
    None,
}

/// Bytes of one receptance CSV row besides the pose's columns: frequency, the two directions,
/// re, im, magnitude and phase as `{:e}` and `{:.4}` print them.
const CSV_ROW_BYTES: f64 = 90.0;
/// Bytes of one pose column in a receptance CSV row (`-0.2,`, `0.35,`).
const CSV_AXIS_BYTES: f64 = 6.0;

/// The receptance files a run writes.
#[derive(Debug, Clone, Copy)]
struct ReceptanceFiles {
    npy: bool,
    csv: bool,
}

impl Receptances {
    /// The files this choice writes, given the CSV's estimated size.
    fn files(self, csv_mb: f64, limit_mb: f64) -> ReceptanceFiles {
        let (npy, csv) = match self {
            Receptances::Auto => (true, csv_mb <= limit_mb),
            Receptances::Npy => (true, false),
            Receptances::Csv => (false, true),
            Receptances::Both => (true, true),
            Receptances::None => (false, false),
        };
        ReceptanceFiles { npy, csv }
    }
}

impl ReceptanceFiles {
    /// The file names of output `o`'s receptances.
    fn names(self, o: &str) -> Vec<String> {
        let mut files = Vec::new();
        if self.npy {
            files.push(format!("{o}.npy"));
        }
        if self.csv {
            files.push(format!("{o}.csv"));
        }
        files
    }
}

/// `--condition-estimate`: [`ConditionEstimate`] for the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Estimate {
    /// Hager's iteration as Higham refined it (the default).
    HagerHigham,
    /// The iteration's first step only.
    FirstProbe,
}

impl Estimate {
    fn core(self) -> ConditionEstimate {
        match self {
            Estimate::HagerHigham => ConditionEstimate::HagerHigham,
            Estimate::FirstProbe => ConditionEstimate::FirstProbe,
        }
    }

    /// The name `--condition-estimate` takes, as clap spells it.
    fn name(self) -> String {
        use clap::ValueEnum;
        self.to_possible_value()
            .expect("no variant is skipped")
            .get_name()
            .to_string()
    }
}

/// A run's inputs, checked, and its model built.
struct Prepared {
    /// The machine file's text, for error locations and the inputs' fingerprint.
    text: String,
    /// The machine file's name as given.
    file: String,
    model: Model,
    poses: Vec<Pose>,
    /// The output directory (created).
    out: PathBuf,
    /// The cutting coefficient of b_lim: `--ks`, else the file's.
    ks: Option<f64>,
}

/// Step 1: the arguments checked, the machine loaded with its positions, the model built and
/// the output directory created.
fn prepare(args: &RunArgs) -> Result<Prepared> {
    let (text, m) = load(&args.file)?;
    let f = name(&args.file);
    let ks = args.ks.or(m.file().cutting_coefficient);
    if let Some(k) = args.ks {
        if !(k.is_finite() && k > 0.0) {
            return Err(BadInput(format!("--ks {k}: a cutting coefficient must be positive (N/m²)")).into());
        }
    }
    if !(args.csv_limit >= 0.0 && args.csv_limit.is_finite()) {
        return Err(BadInput(format!("--csv-limit {}: give a size in MB, 0 or more", args.csv_limit)).into());
    }
    start_threads(args.threads)?;
    let (m, list) = match &args.positions {
        Some(spec) => cli_positions(m, spec)?,
        None => {
            let list = located(poses(&m, args.file.parent().unwrap_or(Path::new("."))), &text, &f)?;
            (m, list)
        }
    };
    if list.is_empty() {
        return Err(BadInput(format!("{f}: no positions to evaluate")).into());
    }
    let stem = args.file.file_stem().and_then(|s| s.to_str()).unwrap_or("machine");
    let out = args.out.clone().unwrap_or_else(|| Path::new("out").join(stem));
    // Before the build, which can take minutes on large meshes.
    not_a_file(&out, "`--out` names the directory the results go to")?;
    no_directory_in_the_way(&out, &m)?;
    let subs = build_announced(&m, &text, &f)?;
    located(check_windows(&m, &subs), &text, &f)?;
    let plan = located(rcsa_machine::plan::plan(&m), &text, &f)?;
    let grid = m.grid().clone();
    let model = located(Model::new(m, subs, plan, grid), &text, &f)?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    Ok(Prepared {
        text,
        file: f,
        model,
        poses: list,
        out,
        ks,
    })
}

/// Which receptance files to write: the CSV's size is estimated before anything is written,
/// and `auto` says when it leaves the CSVs out.
fn choose_files(args: &RunArgs, p: &Prepared) -> ReceptanceFiles {
    let m = p.model.machine();
    let pairs: usize = m.file().outputs.iter().map(|o| o.directions.len().pow(2)).sum();
    let row_bytes = CSV_ROW_BYTES + CSV_AXIS_BYTES * m.file().axes.len() as f64;
    let csv_mb = p.poses.len() as f64 * m.grid().len() as f64 * pairs as f64 * row_bytes / 1e6;
    let files = args.receptances.files(csv_mb, args.csv_limit);
    if args.receptances == Receptances::Auto && !files.csv && !args.quiet {
        eprintln!(
            "note: the receptance CSVs would take about {csv_mb:.0} MB (over --csv-limit {} MB): \
             writing the .npy arrays only (--receptances both writes the CSVs too)",
            args.csv_limit
        );
    }
    files
}

/// Step 2: the result files, started under temporary names.
fn open_files(args: &RunArgs, p: &Prepared, which: ReceptanceFiles) -> Result<Vec<Box<dyn ResultFile>>> {
    let (m, out) = (p.model.machine(), &p.out);
    let mut files: Vec<Box<dyn ResultFile>> = vec![Box::new(ConditioningCsv::create(out, m, p.model.plan())?)];
    if which.csv {
        files.push(Box::new(ReceptanceCsv::create(out, m)?));
    }
    if args.uff {
        files.push(Box::new(UffFiles::create(out.join("uff"))?));
    }
    if which.npy {
        // Streamed in pose order: the shape is known before the sweep.
        let outputs: Vec<(&str, usize)> = m
            .file()
            .outputs
            .iter()
            .map(|o| (o.name.as_str(), o.directions.len()))
            .collect();
        files.push(Box::new(NpyArrays::create(
            out,
            &outputs,
            p.poses.len(),
            m.grid().len(),
        )?));
    }
    Ok(files)
}

/// The report of a sweep of `model`, before its poses arrive.
fn empty_report(model: &Model, channels: Vec<crate::report::Channel>, ks: Option<f64>, estimate: Estimate) -> Report {
    Report {
        axes: crate::commands::axis_names(model.machine()),
        channels,
        poses: Vec::new(),
        ks,
        stages: model
            .plan()
            .stages
            .iter()
            .map(|s| StageLabel {
                contacts: s.contact_names.join(", "),
                position_invariant: s.depends_on.is_empty(),
            })
            .collect(),
        conditions: Vec::new(),
        estimate: estimate.name(),
    }
}

/// `rcsa run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let t_start = Instant::now();
    let p = prepare(args)?;
    let (model, list, out) = (&p.model, &p.poses, &p.out);
    let m = model.machine();
    let t_built = t_start.elapsed().as_secs_f64();

    let which = choose_files(args, &p);
    // From the first temporary file on, a signal stops the sweep instead of the program.
    let _writing = crate::interrupt::writing();
    let (channels, channel_index): (Vec<_>, Vec<_>) = sinks::channels(m).into_iter().unzip();
    let report = empty_report(model, channels.clone(), p.ks, args.condition_estimate);
    let curves = Curves::choose(&report.axes, list);
    let collector = Collector::new(m, report, channel_index, curves);
    let mut sink = RunSink::new(open_files(args, &p, which)?, collector, list.len());

    let progress = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let pb = indicatif::ProgressBar::new(list.len() as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} poses ({eta} left)")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        pb
    });
    let show_progress = |done: usize, _: usize| {
        if let Some(pb) = &progress {
            pb.set_position(done as u64);
        }
    };
    let options = SweepOptions {
        chunk: 64,
        coupling: CouplingOptions {
            condition_estimate: args.condition_estimate.core(),
            ..CouplingOptions::default()
        },
        progress: Some(&show_progress),
    };
    let t_sweep = Instant::now();
    let swept = sweep(model, list, &options, |r| sink.take(r));
    if let Some(pb) = &progress {
        pb.finish_and_clear();
    }
    let (collector, stats) = sink.finish(located(swept, &p.text, &p.file))?;
    let t_swept = t_sweep.elapsed().as_secs_f64();

    let t_plots = Instant::now();
    let plot_files = figures::plots(out, m, list, &channels, &collector)?;
    let t_plotted = t_plots.elapsed().as_secs_f64();
    let report = &collector.report;
    write_atomic(&out.join("report.md"), report.markdown(&m.file().name).as_bytes())?;
    write_atomic(&out.join("summary.csv"), report.summary_csv().as_bytes())?;
    let record = Record {
        file: &p.file,
        inputs: [p.text.as_bytes(), args.positions.as_deref().unwrap_or("").as_bytes()],
        poses: list.len(),
        ks: p.ks,
        receptance_files: m.file().outputs.iter().map(|o| which.names(&o.name)).collect(),
        plots: &plot_files,
        stats,
        estimate: args.condition_estimate.name(),
        timings: Timings {
            build: t_built,
            sweep: t_swept,
            plots: t_plotted,
            total: t_start.elapsed().as_secs_f64(),
        },
    };
    let summary = figures::run_json(model, &collector, &record)?;
    write_atomic(
        &out.join("run.json"),
        serde_json::to_string_pretty(&summary)
            .context("run summary")?
            .as_bytes(),
    )?;

    if args.quiet {
        // Quiet leaves out the report, not the warnings.
        for w in report
            .worst_conditions()
            .iter()
            .filter(|w| w.condition.rcond < WARN_RCOND)
        {
            eprintln!("{}", report.condition_line(w));
        }
        return Ok(());
    }
    say!(
        "{}: {} poses × {} lines in {t_swept:.2} s ({:.1} ms per pose; build {t_built:.2} s, plots {t_plotted:.2} s) → {}",
        p.file,
        list.len(),
        m.grid().len(),
        1e3 * t_swept / list.len() as f64,
        out.display()
    );
    if args.verbose {
        say!(
            "stage evaluations {}, cache hits {}, {} threads",
            stats.stage_evaluations,
            stats.cache_hits,
            rayon::current_num_threads()
        );
    }
    for line in report.axis_changes().into_iter().chain(report.conditioning()) {
        say!("{line}");
    }
    if let Some(first) = channels.first() {
        if list.len() <= 40 {
            say!("\n{}\n{}", first.label(), report.table(0));
        } else {
            say!("\n(per-pose table of {} poses in report.md)", list.len());
        }
    }
    Ok(())
}

/// Refuses, before the sweep, a run whose result files would land on a directory of the same
/// name in `out`: the run's fixed files, each output's `.csv` and `.npy`, and any plot name.
fn no_directory_in_the_way(out: &Path, m: &Machine) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    let outputs: Vec<&str> = m.file().outputs.iter().map(|o| o.name.as_str()).collect();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let (stem, ext) = name.rsplit_once('.').unwrap_or((&name, ""));
        let ours = matches!(
            name.as_str(),
            "run.json" | "report.md" | "conditioning.csv" | "summary.csv"
        ) || (matches!(ext, "csv" | "npy") && outputs.contains(&stem))
            || matches!(ext, "svg" | "png");
        if ours && entry.path().is_dir() {
            return Err(BadInput(format!(
                "{}: a directory of that name is in the way of a result file; move it or choose another `--out`",
                entry.path().display()
            ))
            .into());
        }
    }
    Ok(())
}
