//! The subcommands. Each loads and checks its input through the library, then prints; errors
//! carry the file and the culprit and are classified for the exit code in `main`.

use std::collections::{BTreeMap, HashMap};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use rcsa_core::{c64, ConditionEstimate, CouplingOptions, FrfArray};
use rcsa_machine::pose::{check_windows, Pose};
use rcsa_machine::schema::{AxisRange, PositionsSpec};
use rcsa_machine::sweep::{poses, sweep, PoseOutputs, SweepOptions};
use rcsa_machine::{load_machine, Machine, Model, SubId};

use crate::npy::NpyArrays;
use crate::report::{Channel, Metrics, Report, StageLabel, WARN_RCOND};
use crate::write::{write_atomic, AtomicFile};
use crate::{plots, say, BadInput};

/// The machine file's text and its validated model.
/// Its warnings (valid, but most likely not meant) go to standard error.
pub(crate) fn load(file: &Path) -> Result<(String, Machine)> {
    let text = std::fs::read_to_string(file).map_err(|e| BadInput(format!("{}: {e}", file.display())))?;
    let m = load_machine(&text, &file.display().to_string())?;
    for w in m.warnings() {
        eprintln!("warning: {w}");
    }
    Ok((text, m))
}

/// Substructures of more DOFs than this are announced on standard error before their modal
/// analysis, which takes minutes from about 10⁵ DOFs.
const ANNOUNCED_DOFS: usize = 20_000;

/// Builds the machine's substructures, saying on standard error which large mesh the modal
/// analysis is taking on as it starts it (a line each) and, on a terminal, how long it has run.
pub(crate) fn build_announced(m: &Machine, text: &str, f: &str) -> Result<Vec<rcsa_machine::build::Substructure>> {
    let large = |i: SubId| {
        let fe = m.substructure(i).fe.as_ref()?;
        rcsa_machine::validate::fe_dof_bound(fe)
            .filter(|&d| d > ANNOUNCED_DOFS)
            .map(|dofs| {
                (
                    dofs,
                    rcsa_machine::validate::fe_factor_bytes_bound(fe).unwrap_or(f64::NAN),
                )
            })
    };
    let mut spinner: Option<indicatif::ProgressBar> = None;
    let built = rcsa_machine::build::build_all_telling(m, |i| {
        if let Some(s) = spinner.take() {
            s.finish_and_clear();
        }
        let Some((dofs, bytes)) = large(i) else { return };
        let what = format!(
            "building `{}`: modal analysis of about {dofs} DOFs (sparse factor up to {:.1} GB); this can take minutes",
            m.substructure(i).name,
            bytes / 1e9
        );
        eprintln!("{what}");
        let s =
            indicatif::ProgressBar::new_spinner().with_message(format!("`{}`: modal analysis", m.substructure(i).name));
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg}, {elapsed}") {
            s.set_style(style);
        }
        s.enable_steady_tick(std::time::Duration::from_millis(200));
        spinner = Some(s);
    });
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    located(built, text, f)
}

/// Problems raised after validation (building, planning, sweeping), pointed at their lines of
/// the machine file's text.
pub(crate) fn located<T>(r: rcsa_machine::Result<T>, text: &str, f: &str) -> Result<T> {
    r.map_err(|e| e.located_in(text, f).into())
}

pub(crate) fn name(file: &Path) -> String {
    file.display().to_string()
}

/// Positions from the command line: `axis=from:to:count` / `axis=value` items (a grid; axes
/// not given sit at the middle of their range), or a CSV file with one column per axis.
pub(crate) fn cli_positions(m: Machine, spec: &str) -> Result<(Machine, Vec<Pose>)> {
    let bad = |msg: String| BadInput(format!("--positions `{spec}`: {msg}"));
    let axes: Vec<String> = m.file().axes.iter().map(|a| a.name.clone()).collect();
    if spec.ends_with(".csv") || Path::new(spec).is_file() {
        let positions = PositionsSpec {
            grid: None,
            list: None,
            csv: Some(spec.to_string()),
        };
        let m = m.with_positions(positions)?;
        let list = poses(&m, Path::new("."))?;
        return Ok((m, list));
    }
    let mut grid = BTreeMap::new();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (axis, values) = item
            .split_once('=')
            .ok_or_else(|| bad(format!("`{item}` is not `axis=from:to:count` or `axis=value`")))?;
        let axis = axis.trim();
        let a = m
            .axis_named(axis)
            .map(|a| m.axis(a))
            .ok_or_else(|| bad(format!("no axis `{axis}` (axes: {})", axes.join(", "))))?;
        let nums: Vec<&str> = values.split(':').collect();
        let num = |s: &str| -> Result<f64> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("`{s}` is not a number")).into())
        };
        let range = match nums.as_slice() {
            [v] => AxisRange {
                from: num(v)?,
                to: num(v)?,
                count: 1,
            },
            [f, t, c] => AxisRange {
                from: num(f)?,
                to: num(t)?,
                count: c
                    .trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&c| c >= 1)
                    .ok_or_else(|| bad(format!("`{c}` is not a count ≥ 1")))?,
            },
            _ => return Err(bad(format!("`{item}` is not `axis=from:to:count` or `axis=value`")).into()),
        };
        let [lo, hi] = a.range;
        for v in [range.from, range.to] {
            if v < lo - 1e-12 * (hi - lo).abs().max(1.0) || v > hi + 1e-12 * (hi - lo).abs().max(1.0) {
                return Err(bad(format!("{axis} = {v} is outside its range [{lo}, {hi}] {}", a.unit())).into());
            }
        }
        if grid.insert(axis.to_string(), range).is_some() {
            return Err(bad(format!("axis `{axis}` is given twice")).into());
        }
    }
    if grid.is_empty() {
        return Err(bad("no positions given".into()).into());
    }
    for a in m.axis_ids() {
        if !grid.contains_key(m.axis_name(a)) {
            let [lo, hi] = m.axis(a).range;
            let mid = 0.5 * (lo + hi);
            grid.insert(
                m.axis_name(a).to_string(),
                AxisRange {
                    from: mid,
                    to: mid,
                    count: 1,
                },
            );
        }
    }
    let positions = PositionsSpec {
        grid: Some(grid),
        list: None,
        csv: None,
    };
    let m = m.with_positions(positions)?;
    let list = poses(&m, Path::new("."))?;
    Ok((m, list))
}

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

impl Receptances {
    /// Whether the run writes `.npy` and CSV receptances, given the CSV's estimated size.
    fn files(self, csv_mb: f64, limit_mb: f64) -> (bool, bool) {
        match self {
            Receptances::Auto => (true, csv_mb <= limit_mb),
            Receptances::Npy => (true, false),
            Receptances::Csv => (false, true),
            Receptances::Both => (true, true),
            Receptances::None => (false, false),
        }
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

/// Up to `k` evenly spaced indices of `0..n`, both ends included.
fn spread(n: usize, k: usize) -> Vec<usize> {
    if n <= k {
        return (0..n).collect();
    }
    let mut v: Vec<usize> = (0..k).map(|i| (i * (n - 1) + (k - 1) / 2) / (k - 1)).collect();
    v.dedup();
    v
}

/// Indices of the poses along `axis` through the first pose, sorted by the axis value.
fn axis_line(axes: &[String], poses: &[Pose], axis: &str) -> Vec<usize> {
    let mut r = Report {
        axes: axes.to_vec(),
        ..Default::default()
    };
    r.poses = poses.iter().map(|p| (p.clone(), Vec::new())).collect();
    r.axis_line(axis)
}

pub(crate) fn label_of(axes: &[String], pose: &Pose) -> String {
    let label = axes
        .iter()
        .filter_map(|a| pose.get(a).map(|v| format!("{a} = {v:.4}")))
        .map(|s| s.trim_end_matches('0').trim_end_matches('.').to_string())
        .collect::<Vec<_>>()
        .join(", ");
    if label.is_empty() {
        "(no axes)".to_string()
    } else {
        label
    }
}

/// `--threads` above this many per core is refused: the sweep and the reference are bound by
/// arithmetic, so threads beyond the cores only add switching and per-thread workspaces.
pub(crate) const MAX_THREADS_PER_CORE: usize = 8;

/// `--threads N`: the worker pool of the sweep (`run`) or of the reference's lines (`verify`).
pub(crate) fn start_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        if n == 0 {
            return Err(BadInput("--threads 0: give at least one thread".into()).into());
        }
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let most = MAX_THREADS_PER_CORE * cores;
        if n > most {
            return Err(BadInput(format!(
                "--threads {n}: at most {most} ({MAX_THREADS_PER_CORE} per core; this machine has {cores}); more threads than that only add switching and memory"
            ))
            .into());
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("starting the thread pool")?;
    }
    Ok(())
}

/// `rcsa run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let t_start = Instant::now();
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
    let stem = args
        .file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("machine")
        .to_string();
    let out = args.out.clone().unwrap_or_else(|| Path::new("out").join(&stem));
    // Before the build, which can take minutes on large meshes.
    not_a_file(&out, "`--out` names the directory the results go to")?;
    no_directory_in_the_way(&out, &m)?;
    let subs = build_announced(&m, &text, &f)?;
    located(check_windows(&m, &subs), &text, &f)?;
    let plan = located(rcsa_machine::plan::plan(&m), &text, &f)?;
    let grid = m.grid().clone();
    let model = located(Model::new(m, subs, plan, grid), &text, &f)?;
    let (m, plan, grid) = (model.machine(), model.plan(), model.grid());
    let t_built = t_start.elapsed().as_secs_f64();
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;

    let axes: Vec<String> = m.file().axes.iter().map(|a| a.name.clone()).collect();
    let outputs = &m.file().outputs;
    // Channels: every direct entry (dd) of every output.
    let mut channels = Vec::new();
    let mut channel_index = Vec::new(); // (output index, direction index)
    for (o, spec) in outputs.iter().enumerate() {
        for (d, dir) in spec.directions.iter().enumerate() {
            channels.push(Channel {
                output: spec.name.clone(),
                direction: dir.clone(),
            });
            channel_index.push((o, d));
        }
    }
    // The receptance CSV's size, estimated before anything is written.
    let pairs: usize = outputs.iter().map(|o| o.directions.len().pow(2)).sum();
    let row_bytes = CSV_ROW_BYTES + CSV_AXIS_BYTES * axes.len() as f64;
    let csv_mb = list.len() as f64 * grid.len() as f64 * pairs as f64 * row_bytes / 1e6;
    let (write_npy_files, write_csv_files) = args.receptances.files(csv_mb, args.csv_limit);
    if args.receptances == Receptances::Auto && !write_csv_files && !args.quiet {
        eprintln!(
            "note: the receptance CSVs would take about {csv_mb:.0} MB (over --csv-limit {} MB): \
             writing the .npy arrays only (--receptances both writes the CSVs too)",
            args.csv_limit
        );
    }
    // From the first temporary file on, a signal stops the sweep instead of the program.
    let _writing = crate::interrupt::writing();
    let mut csvs: Vec<AtomicFile> = Vec::new();
    for spec in outputs.iter().filter(|_| write_csv_files) {
        let mut w = AtomicFile::create(&out.join(format!("{}.csv", spec.name)))?;
        let mut header: Vec<String> = axes.clone();
        header.extend(
            [
                "frequency_hz",
                "response",
                "excitation",
                "re",
                "im",
                "magnitude",
                "phase_deg",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        writeln!(w.writer(), "{}", header.join(","))?;
        csvs.push(w);
    }
    // Per pose and stage: the interface's worst line.
    let mut conditioning = AtomicFile::create(&out.join("conditioning.csv"))?;
    {
        let mut header: Vec<String> = axes.clone();
        header.extend(
            ["stage", "contacts", "min_rcond", "at_hz"]
                .iter()
                .map(|s| s.to_string()),
        );
        writeln!(conditioning.writer(), "{}", header.join(","))?;
    }
    // `; `, not a space: contact names may hold spaces.
    let stage_contacts: Vec<String> = plan.stages.iter().map(|s| s.contact_names.join("; ")).collect();
    let bode_poses = spread(list.len(), 6);
    let lines: HashMap<String, Vec<usize>> = axes
        .iter()
        .map(|a| (a.clone(), axis_line(&axes, &list, a)))
        .filter(|(_, l)| l.len() >= 2)
        .collect();
    let keep_curve = |i: usize| bode_poses.contains(&i) || lines.values().any(|l| l.contains(&i));
    let mut curves: HashMap<usize, Vec<Vec<c64>>> = HashMap::new();
    let mut report = Report {
        axes: axes.clone(),
        channels: channels.clone(),
        poses: Vec::with_capacity(list.len()),
        ks,
        stages: plan
            .stages
            .iter()
            .map(|s| StageLabel {
                contacts: s.contact_names.join(", "),
                position_invariant: s.depends_on.is_empty(),
            })
            .collect(),
        conditions: Vec::with_capacity(list.len()),
        estimate: args.condition_estimate.name(),
    };
    let progress = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let pb = indicatif::ProgressBar::new(list.len() as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} poses ({eta} left)")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        pb
    });
    let mut write_error: Option<anyhow::Error> = None;
    // NumPy arrays, streamed in pose order: the shape is known before the sweep.
    let npy_outputs: Vec<(&str, usize)> = match write_npy_files {
        true => outputs.iter().map(|o| (o.name.as_str(), o.directions.len())).collect(),
        false => Vec::new(),
    };
    let mut npy = NpyArrays::create(&out, &npy_outputs, list.len(), grid.len())?;
    // UFF 58: one file per output and pose (a dataset per direction pair), in `uff/`.
    let uff_dir = out.join("uff");
    if args.uff {
        std::fs::create_dir_all(&uff_dir).with_context(|| format!("cannot create {}", uff_dir.display()))?;
    }
    let hz = grid.hz().to_vec();
    let options = CouplingOptions {
        condition_estimate: args.condition_estimate.core(),
        ..CouplingOptions::default()
    };
    let t_sweep = Instant::now();
    let show_progress = |done: usize, _: usize| {
        if let Some(pb) = &progress {
            pb.set_position(done as u64);
        }
    };
    let sweep_options = SweepOptions {
        chunk: 64,
        coupling: options,
        progress: Some(&show_progress),
    };
    let stats = sweep(&model, &list, &sweep_options, |r: PoseOutputs| {
        if crate::interrupt::requested() {
            write_error = Some(
                crate::interrupt::Interrupted {
                    done: report.poses.len(),
                    total: list.len(),
                }
                .into(),
            );
            return Err(rcsa_machine::MachineError::Stopped {
                done: report.poses.len(),
            });
        }
        let mut write = || -> Result<()> {
            // The pose's columns, formatted once per pose rather than per line.
            let pose_cols: String = axes
                .iter()
                .map(|a| r.pose.get(a).map_or(String::new(), |v| format!("{v}")))
                .collect::<Vec<_>>()
                .join(",");
            for c in &r.conditions {
                writeln!(
                    conditioning.writer(),
                    "{pose_cols},{},{},{:e},{}",
                    c.stage + 1,
                    csv_field(&stage_contacts[c.stage]),
                    c.rcond,
                    c.hz
                )?;
            }
            for ((o, (_, frf)), csv) in r.outputs.iter().enumerate().zip(csvs.iter_mut()) {
                let spec = &outputs[o];
                let w = csv.writer();
                for (fi, fhz) in hz.iter().enumerate() {
                    let g = frf.at(fi);
                    for (i, di) in spec.directions.iter().enumerate() {
                        for (j, dj) in spec.directions.iter().enumerate() {
                            let z = g[(i, j)];
                            writeln!(
                                w,
                                "{},{fhz},{di},{dj},{:e},{:e},{:e},{:.4}",
                                pose_cols,
                                z.re,
                                z.im,
                                z.norm(),
                                z.arg().to_degrees()
                            )?;
                        }
                    }
                }
            }
            Ok(())
        };
        let write_uff = || -> Result<()> {
            if !args.uff {
                return Ok(());
            }
            for (name, frf) in &r.outputs {
                let path = uff_dir.join(format!("{name}_pose{:05}.uff", r.index));
                rcsa_io::write_uff58(&path, frf, ("Receptance", "m/N"))?;
            }
            Ok(())
        };
        let mut write_npy = || npy.push(r.outputs.iter().map(|(_, frf)| frf));
        if let Err(e) = write().and_then(|_| write_uff()).and_then(|_| write_npy()) {
            write_error = Some(e);
            return Err(rcsa_machine::MachineError::Stopped {
                done: report.poses.len(),
            });
        }
        let series: Vec<Vec<c64>> = channel_index
            .iter()
            .map(|&(o, d)| diagonal(&r.outputs[o].1, d))
            .collect();
        let metrics: Vec<Metrics> = series.iter().map(|g| Metrics::of(&hz, g)).collect();
        if keep_curve(r.index) {
            curves.insert(r.index, series);
        }
        report.poses.push((r.pose.clone(), metrics));
        report.conditions.push(r.conditions);
        Ok(())
    });
    if let Some(pb) = &progress {
        pb.finish_and_clear();
    }
    if let Some(e) = write_error {
        return Err(e);
    }
    let stats = located(stats, &text, &f)?;
    let t_swept = t_sweep.elapsed().as_secs_f64();
    if crate::interrupt::requested() {
        return Err(crate::interrupt::Interrupted {
            done: list.len(),
            total: list.len(),
        }
        .into());
    }
    for w in csvs {
        w.finish()?;
    }
    conditioning.finish()?;
    npy.finish()?;

    // Plots.
    let t_plots = Instant::now();
    let mut plot_files: Vec<PathBuf> = Vec::new();
    for (c, ch) in channels.iter().enumerate() {
        let tag = format!("{}_{}{}", ch.output, ch.direction, ch.direction);
        let bode: Vec<(String, Vec<c64>)> = bode_poses
            .iter()
            .map(|&i| (label_of(&axes, &list[i]), curves[&i][c].clone()))
            .collect();
        plot_files.extend(plots::bode(
            &out.join(format!("{tag}_bode")),
            &format!(
                "{} — G_{}{} at {} poses",
                ch.output,
                ch.direction,
                ch.direction,
                bode.len()
            ),
            &hz,
            &bode,
        )?);
        for (a, line) in &lines {
            let unit = m.axis_named(a).map_or("", |id| m.axis(id).unit());
            let values: Vec<f64> = line.iter().map(|&i| list[i][a]).collect();
            let mags: Vec<Vec<f64>> = line
                .iter()
                .map(|&i| curves[&i][c].iter().map(|z| z.norm()).collect())
                .collect();
            let axis_label = format!("{a} ({unit})");
            plot_files.extend(plots::colour_map(
                &out.join(format!("{tag}_map_{a}")),
                &format!("{} — |G_{}{}| over {a}", ch.output, ch.direction, ch.direction),
                &axis_label,
                &hz,
                &values,
                &mags,
            )?);
            let dominant: Vec<Option<f64>> = line.iter().map(|&i| report.poses[i].1[c].dominant_hz()).collect();
            let stiffness: Vec<f64> = line
                .iter()
                .map(|&i| report.poses[i].1[c].dynamic_stiffness() * 1e-6)
                .collect();
            plot_files.extend(plots::trend(
                &out.join(format!("{tag}_trend_{a}")),
                &format!("{} — dominant mode and dynamic stiffness over {a}", ch.output),
                &axis_label,
                &values,
                &dominant,
                &stiffness,
            )?);
        }
    }
    let t_plotted = t_plots.elapsed().as_secs_f64();

    let md = report.markdown(&m.file().name);
    write_atomic(&out.join("report.md"), md.as_bytes())?;
    write_atomic(&out.join("summary.csv"), report.summary_csv().as_bytes())?;
    let receptance_files = |o: &str| {
        let mut files = Vec::new();
        if write_npy_files {
            files.push(format!("{o}.npy"));
        }
        if write_csv_files {
            files.push(format!("{o}.csv"));
        }
        files
    };
    let summary = serde_json::json!({
        "rcsa_version": env!("CARGO_PKG_VERSION"),
        "machine": m.file().name,
        "file": f,
        "inputs_hash": fnv1a(&[text.as_bytes(), args.positions.as_deref().unwrap_or("").as_bytes()]),
        "positions": list.len(),
        "axes": axes,
        "frequency": { "start_hz": grid.hz()[0], "stop_hz": grid.hz()[grid.len() - 1], "lines": grid.len() },
        "cutting_coefficient": ks,
        "plan": serde_json::from_str::<serde_json::Value>(&plan.to_json()).context("plan JSON")?,
        "timings_s": { "build": t_built, "sweep": t_swept, "plots": t_plotted, "total": t_start.elapsed().as_secs_f64() },
        "cache": { "stage_evaluations": stats.stage_evaluations, "cache_hits": stats.cache_hits, "projection_hits": stats.projection_hits },
        "outputs": outputs.iter().map(|o| serde_json::json!({ "name": o.name, "receptances": receptance_files(&o.name) })).collect::<Vec<_>>(),
        "summary": "summary.csv",
        "plots": plot_files.iter().filter_map(|p| p.file_name().and_then(|n| n.to_str())).collect::<Vec<_>>(),
        "report": "report.md",
        "interface_conditioning": {
            "csv": "conditioning.csv",
            "estimate": args.condition_estimate.name(),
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
    });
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
    } else {
        say!(
            "{f}: {} poses × {} lines in {t_swept:.2} s ({:.1} ms per pose; build {t_built:.2} s, plots {t_plotted:.2} s) → {}",
            list.len(),
            grid.len(),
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
        for line in report.axis_changes() {
            say!("{line}");
        }
        for line in report.conditioning() {
            say!("{line}");
        }
        if let Some(first) = channels.first() {
            if list.len() <= 40 {
                say!("\n{}\n{}", first.label(), report.table(0));
            } else {
                say!("\n(per-pose table of {} poses in report.md)", list.len());
            }
        }
    }
    Ok(())
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The d-th direct entry of an output's receptance, on every line.
fn diagonal(frf: &FrfArray, d: usize) -> Vec<c64> {
    (0..frf.grid().len()).map(|f| frf.at(f)[(d, d)]).collect()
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

/// An error saying `why` a directory is wanted when `dir` is an existing file.
fn not_a_file(dir: &Path, why: &str) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(BadInput(format!("{}: a file of that name exists; {why}", dir.display())).into());
    }
    Ok(())
}

/// `rcsa init`.
pub fn init(dir: Option<&Path>) -> Result<()> {
    let dir = dir.unwrap_or(Path::new("."));
    not_a_file(dir, "`rcsa init` writes machine.yaml into a directory")?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join("machine.yaml");
    if path.exists() {
        return Err(BadInput(format!("{} exists; not overwriting it", path.display())).into());
    }
    write_atomic(&path, include_str!("starter.yaml").as_bytes())?;
    // The starter's first line points editors at this schema, next to it.
    let schema = dir.join("machine.schema.json");
    if !schema.exists() {
        write_atomic(&schema, rcsa_machine::json_schema().as_bytes())?;
    }
    say!(
        "wrote {} (and machine.schema.json for editors); try `rcsa validate {0}` and `rcsa run {0}`",
        path.display()
    );
    Ok(())
}
