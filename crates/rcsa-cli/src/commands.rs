//! What the subcommands share (loading a machine with its warnings, building it with a word on
//! large meshes, positions and threads from the command line, errors pointed at their lines),
//! and `rcsa init`. Errors carry the file and the culprit and are classified for the exit code in
//! `main`.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use rcsa_machine::pose::Pose;
use rcsa_machine::schema::{AxisRange, PositionsSpec};
use rcsa_machine::sweep::poses;
use rcsa_machine::{load_machine, Machine, SubId};

use crate::write::write_atomic;
use crate::{say, BadInput};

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

/// The machine's axis names, in description order: the pose columns of every file and table.
pub(crate) fn axis_names(m: &Machine) -> Vec<String> {
    m.file().axes.iter().map(|a| a.name.clone()).collect()
}

pub(crate) fn name(file: &Path) -> String {
    file.display().to_string()
}

/// Positions from the command line: `axis=from:to:count` / `axis=value` items (a grid; axes
/// not given sit at the middle of their range), or a CSV file with one column per axis.
pub(crate) fn cli_positions(m: Machine, spec: &str) -> Result<(Machine, Vec<Pose>)> {
    let bad = |msg: String| BadInput(format!("--positions `{spec}`: {msg}"));
    let axes = axis_names(&m);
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

/// An error saying `why` a directory is wanted when `dir` is an existing file.
pub(crate) fn not_a_file(dir: &Path, why: &str) -> Result<()> {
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
