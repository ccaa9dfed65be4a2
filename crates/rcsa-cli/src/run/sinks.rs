//! Where a sweep's poses go as they arrive: one [`ResultFile`] per kind of file (receptance CSV,
//! `.npy` arrays, UFF 58, interface conditioning), and the [`Collector`] that keeps what the
//! report and the plots need. [`RunSink`] hands each pose to all of them in pose order; the
//! first error (or a signal) stops the sweep, and the files are renamed into place only by
//! [`RunSink::finish`] after every pose is in.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use rcsa_core::{c64, FrfArray};
use rcsa_machine::pose::Pose;
use rcsa_machine::sweep::{PoseOutputs, SweepStats};
use rcsa_machine::{Machine, MachineError};

use crate::commands::axis_names;
use crate::npy::NpyArrays;
use crate::report::{Channel, Metrics, Report};
use crate::write::AtomicFile;

/// A result file (or family of files) written pose by pose under temporary names.
pub trait ResultFile {
    /// Writes one pose's results.
    fn take(&mut self, r: &PoseOutputs) -> Result<()>;
    /// Renames everything written into place.
    fn finish(self: Box<Self>) -> Result<()>;
}

/// A pose's values as CSV columns, in the machine's axis order (formatted once per pose, not
/// per line).
fn pose_columns(axes: &[String], pose: &Pose) -> String {
    axes.iter()
        .map(|a| pose.get(a).map_or(String::new(), |v| format!("{v}")))
        .collect::<Vec<_>>()
        .join(",")
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `<output>.csv`: a row per pose, line and direction pair.
pub struct ReceptanceCsv {
    files: Vec<AtomicFile>,
    axes: Vec<String>,
    directions: Vec<Vec<String>>,
    hz: Vec<f64>,
}

impl ReceptanceCsv {
    /// Starts one CSV per output of `m` in `dir`, with its header.
    pub fn create(dir: &Path, m: &Machine) -> Result<Self> {
        let axes = axis_names(m);
        let mut files = Vec::with_capacity(m.file().outputs.len());
        for spec in &m.file().outputs {
            let mut w = AtomicFile::create(&dir.join(format!("{}.csv", spec.name)))?;
            let mut header = axes.clone();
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
                .map(String::from),
            );
            writeln!(w.writer(), "{}", header.join(","))?;
            files.push(w);
        }
        Ok(Self {
            files,
            axes,
            directions: m.file().outputs.iter().map(|o| o.directions.clone()).collect(),
            hz: m.grid().hz().to_vec(),
        })
    }
}

impl ResultFile for ReceptanceCsv {
    fn take(&mut self, r: &PoseOutputs) -> Result<()> {
        let pose = pose_columns(&self.axes, &r.pose);
        for ((csv, (_, frf)), dirs) in self.files.iter_mut().zip(&r.outputs).zip(&self.directions) {
            let w = csv.writer();
            for (fi, fhz) in self.hz.iter().enumerate() {
                let g = frf.at(fi);
                for (i, di) in dirs.iter().enumerate() {
                    for (j, dj) in dirs.iter().enumerate() {
                        let z = g[(i, j)];
                        writeln!(
                            w,
                            "{pose},{fhz},{di},{dj},{:e},{:e},{:e},{:.4}",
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
    }

    fn finish(self: Box<Self>) -> Result<()> {
        self.files.into_iter().try_for_each(AtomicFile::finish)
    }
}

/// `conditioning.csv`: per pose and stage, the interface's worst line.
pub struct ConditioningCsv {
    file: AtomicFile,
    axes: Vec<String>,
    /// Per stage, its contacts joined by `; ` (not a space: contact names may hold spaces).
    contacts: Vec<String>,
}

impl ConditioningCsv {
    /// Starts `dir/conditioning.csv` for the stages of `model`'s plan.
    pub fn create(dir: &Path, m: &Machine, plan: &rcsa_machine::plan::Plan) -> Result<Self> {
        let axes = axis_names(m);
        let mut file = AtomicFile::create(&dir.join("conditioning.csv"))?;
        let mut header = axes.clone();
        header.extend(["stage", "contacts", "min_rcond", "at_hz"].map(String::from));
        writeln!(file.writer(), "{}", header.join(","))?;
        Ok(Self {
            file,
            axes,
            contacts: plan
                .stages
                .iter()
                .map(|s| csv_field(&s.contact_names.join("; ")))
                .collect(),
        })
    }
}

impl ResultFile for ConditioningCsv {
    fn take(&mut self, r: &PoseOutputs) -> Result<()> {
        let pose = pose_columns(&self.axes, &r.pose);
        for c in &r.conditions {
            writeln!(
                self.file.writer(),
                "{pose},{},{},{:e},{}",
                c.stage + 1,
                self.contacts[c.stage],
                c.rcond,
                c.hz
            )?;
        }
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        self.file.finish()
    }
}

/// UFF 58: one file per output and pose (a dataset per direction pair), each written whole.
pub struct UffFiles {
    dir: PathBuf,
}

impl UffFiles {
    /// Creates `dir` for the files.
    pub fn create(dir: PathBuf) -> Result<Self> {
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Self { dir })
    }
}

impl ResultFile for UffFiles {
    fn take(&mut self, r: &PoseOutputs) -> Result<()> {
        for (name, frf) in &r.outputs {
            let path = self.dir.join(format!("{name}_pose{:05}.uff", r.index));
            rcsa_io::write_uff58(&path, frf, ("Receptance", "m/N"))?;
        }
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        Ok(())
    }
}

impl ResultFile for NpyArrays {
    fn take(&mut self, r: &PoseOutputs) -> Result<()> {
        self.push(r.outputs.iter().map(|(_, frf)| frf))
    }

    fn finish(self: Box<Self>) -> Result<()> {
        NpyArrays::finish(*self)
    }
}

/// The reported channels: every direct entry (dd) of every output, with its (output,
/// direction) indices.
pub fn channels(m: &Machine) -> Vec<(Channel, (usize, usize))> {
    let mut channels = Vec::new();
    for (o, spec) in m.file().outputs.iter().enumerate() {
        for (d, dir) in spec.directions.iter().enumerate() {
            let channel = Channel {
                output: spec.name.clone(),
                direction: dir.clone(),
            };
            channels.push((channel, (o, d)));
        }
    }
    channels
}

/// Which poses' curves the plots draw, and those curves once the sweep has passed them.
pub struct Curves {
    /// Up to six poses spread over the sweep, for the Bode plots.
    pub bode: Vec<usize>,
    /// Per axis (description order) with two or more values: the poses along it through the
    /// first pose, sorted by its value.
    pub lines: Vec<(String, Vec<usize>)>,
    /// Per kept pose: one direct receptance per channel.
    kept: HashMap<usize, Vec<Vec<c64>>>,
}

impl Curves {
    /// The curves to keep of a sweep over `poses`.
    pub fn choose(axes: &[String], poses: &[Pose]) -> Self {
        let along = Report {
            axes: axes.to_vec(),
            poses: poses.iter().map(|p| (p.clone(), Vec::new())).collect(),
            ..Default::default()
        };
        Self {
            bode: spread(poses.len(), 6),
            lines: axes
                .iter()
                .map(|a| (a.clone(), along.axis_line(a)))
                .filter(|(_, l)| l.len() >= 2)
                .collect(),
            kept: HashMap::new(),
        }
    }

    fn wanted(&self, pose: usize) -> bool {
        self.bode.contains(&pose) || self.lines.iter().any(|(_, l)| l.contains(&pose))
    }

    /// Channel `c`'s receptance at `pose`, one of those chosen.
    pub fn get(&self, pose: usize, c: usize) -> &[c64] {
        &self.kept[&pose][c]
    }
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

/// The report's figures of every pose and the curves the plots draw.
pub struct Collector {
    hz: Vec<f64>,
    /// Per channel: (output index, direction index).
    channels: Vec<(usize, usize)>,
    /// The report, its poses filled in as they arrive.
    pub report: Report,
    /// The curves of the plotted poses.
    pub curves: Curves,
}

impl Collector {
    /// Collects into `report` (its poses and conditions empty) the figures of the channels.
    pub fn new(m: &Machine, report: Report, channels: Vec<(usize, usize)>, curves: Curves) -> Self {
        Self {
            hz: m.grid().hz().to_vec(),
            channels,
            report,
            curves,
        }
    }

    fn take(&mut self, r: PoseOutputs) {
        let series: Vec<Vec<c64>> = self
            .channels
            .iter()
            .map(|&(o, d)| diagonal(&r.outputs[o].1, d))
            .collect();
        self.report
            .poses
            .push((r.pose, series.iter().map(|g| Metrics::of(&self.hz, g)).collect()));
        self.report.conditions.push(r.conditions);
        if self.curves.wanted(r.index) {
            self.curves.kept.insert(r.index, series);
        }
    }
}

/// The d-th direct entry of an output's receptance, on every line.
fn diagonal(frf: &FrfArray, d: usize) -> Vec<c64> {
    (0..frf.grid().len()).map(|f| frf.at(f)[(d, d)]).collect()
}

/// Every sink of a run: the sweep's [`rcsa_machine::sweep::PoseSink`], through
/// [`RunSink::take`].
pub struct RunSink {
    files: Vec<Box<dyn ResultFile>>,
    collector: Collector,
    /// Why the sweep was stopped, if it was.
    stopped: Option<anyhow::Error>,
    total: usize,
}

impl RunSink {
    /// Hands the `total` poses of a sweep to `files` and `collector`.
    pub fn new(files: Vec<Box<dyn ResultFile>>, collector: Collector, total: usize) -> Self {
        Self {
            files,
            collector,
            stopped: None,
            total,
        }
    }

    /// Takes one pose; a write error or a signal stops the sweep, and [`RunSink::finish`]
    /// returns why.
    pub fn take(&mut self, r: PoseOutputs) -> rcsa_machine::Result<()> {
        let done = self.collector.report.poses.len();
        if crate::interrupt::requested() {
            self.stopped = Some(
                crate::interrupt::Interrupted {
                    done,
                    total: self.total,
                }
                .into(),
            );
            return Err(MachineError::Stopped { done });
        }
        if let Err(e) = self.files.iter_mut().try_for_each(|f| f.take(&r)) {
            self.stopped = Some(e);
            return Err(MachineError::Stopped { done });
        }
        self.collector.take(r);
        Ok(())
    }

    /// After the sweep returned `swept`: why it stopped if it did (the temporary files are
    /// removed), else the files renamed into place and what was collected.
    pub fn finish(self, swept: Result<SweepStats>) -> Result<(Collector, SweepStats)> {
        if let Some(e) = self.stopped {
            return Err(e);
        }
        let stats = swept?;
        if crate::interrupt::requested() {
            return Err(crate::interrupt::Interrupted {
                done: self.total,
                total: self.total,
            }
            .into());
        }
        for f in self.files {
            f.finish()?;
        }
        Ok((self.collector, stats))
    }
}
