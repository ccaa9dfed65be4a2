//! The position-dependence report: per pose the dominant modes, dynamic stiffness 1/max|G|,
//! min Re G and the limiting depth of cut b_lim = −1/(2 K_s min Re G); per axis the change of
//! the dominant mode and of the dynamic stiffness over its stroke (the paper's headline figure);
//! per coupling stage the worst-conditioned interface over the sweep, and how `rcsa verify` words
//! a pose's conditioning.

use rcsa_core::c64;
use rcsa_machine::pose::Pose;
use rcsa_machine::stages::StageCondition;

/// Reciprocal condition estimate below which the run warns: about ten of double precision's
/// sixteen digits may be lost to the interface solve there, which leaves fewer than six, and
/// measured receptances rarely carry more than three or four to begin with.
pub const WARN_RCOND: f64 = 1e-10;

/// Figures of one direct receptance G(ω) at one pose.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Up to three largest local maxima of |G|: (frequency Hz, |G| m/N), largest first.
    pub peaks: Vec<(f64, f64)>,
    /// max |G| (m/N).
    pub max_abs: f64,
    /// min Re G (m/N) and where (Hz).
    pub min_re: (f64, f64),
}

impl Metrics {
    /// Computes the figures of `g` on lines `hz`.
    pub fn of(hz: &[f64], g: &[c64]) -> Self {
        let mag: Vec<f64> = g.iter().map(|z| z.norm()).collect();
        let mut peaks: Vec<(f64, f64)> = (0..mag.len())
            .filter(|&i| {
                let left = i == 0 || mag[i] > mag[i - 1];
                let right = i + 1 == mag.len() || mag[i] >= mag[i + 1];
                // Interior maxima only: an end of the band is not a mode.
                left && right && i > 0 && i + 1 < mag.len()
            })
            .map(|i| (hz[i], mag[i]))
            .collect();
        peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
        peaks.truncate(3);
        let max_abs = mag.iter().fold(0.0f64, |a, &b| a.max(b));
        let (i_min, re_min) = g
            .iter()
            .enumerate()
            .map(|(i, z)| (i, z.re))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        Self {
            peaks,
            max_abs,
            min_re: (re_min, hz.get(i_min).copied().unwrap_or(f64::NAN)),
        }
    }

    /// Dynamic stiffness 1/max|G| (N/m).
    pub fn dynamic_stiffness(&self) -> f64 {
        1.0 / self.max_abs
    }

    /// Limiting depth of cut (m) for cutting coefficient `ks` (N/m²); None when min Re G ≥ 0
    /// (no chatter in the band).
    pub fn b_lim(&self, ks: f64) -> Option<f64> {
        (self.min_re.0 < 0.0).then(|| -1.0 / (2.0 * ks * self.min_re.0))
    }

    /// Frequency of the largest peak (Hz), if any.
    pub fn dominant_hz(&self) -> Option<f64> {
        self.peaks.first().map(|p| p.0)
    }
}

/// One reported receptance: an output and one of its directions.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Output name.
    pub output: String,
    /// Direction (`x`, `y`, …).
    pub direction: String,
}

impl Channel {
    /// `output, xx`.
    pub fn label(&self) -> String {
        format!("{} {}{}", self.output, self.direction, self.direction)
    }
}

/// The report of a whole sweep.
#[derive(Debug, Default)]
pub struct Report {
    /// Axis names in description order.
    pub axes: Vec<String>,
    /// Reported channels.
    pub channels: Vec<Channel>,
    /// Per pose (sweep order): the pose and one `Metrics` per channel.
    pub poses: Vec<(Pose, Vec<Metrics>)>,
    /// Cutting coefficient (N/m²), if known.
    pub ks: Option<f64>,
    /// Per stage of the plan, for printing.
    pub stages: Vec<StageLabel>,
    /// Per pose (sweep order, as `poses`): each stage's worst-conditioned line.
    pub conditions: Vec<Vec<StageCondition>>,
    /// The condition estimate's name (`--condition-estimate`), for the report's text.
    pub estimate: String,
}

/// What the report says of a coupling stage.
#[derive(Debug, Clone)]
pub struct StageLabel {
    /// The contacts it couples, comma separated.
    pub contacts: String,
    /// Whether its result is the same at every pose (it depends on no axis).
    pub position_invariant: bool,
}

/// A stage's worst-conditioned line over the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorstCondition {
    /// The pose (index into [`Report::poses`]).
    pub pose: usize,
    /// The stage's figures there.
    pub condition: StageCondition,
}

fn pose_text(axes: &[String], pose: &Pose) -> String {
    if axes.is_empty() {
        return "(no axes)".to_string();
    }
    axes.iter()
        .map(|a| pose.get(a).map_or(format!("{a}=–"), |v| format!("{a}={}", trim(*v))))
        .collect::<Vec<_>>()
        .join(" ")
}

fn trim(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn percent(from: f64, to: f64) -> String {
    format!("{:+.1} %", 100.0 * (to - from) / from)
}

impl Report {
    /// The per-pose table of one channel, Markdown.
    pub fn table(&self, c: usize) -> String {
        let mut s = format!(
            "| pose | dominant modes (Hz, |G| in µm/N) | 1/max|G| (N/µm) | min Re G (µm/N) at (Hz) |{}\n| --- | --- | --- | --- |{}\n",
            if self.ks.is_some() { " b_lim (mm) |" } else { "" },
            if self.ks.is_some() { " --- |" } else { "" }
        );
        for (pose, metrics) in &self.poses {
            let m = &metrics[c];
            let peaks = m
                .peaks
                .iter()
                .map(|(f, a)| format!("{f:.1} ({:.3})", a * 1e6))
                .collect::<Vec<_>>()
                .join(", ");
            s.push_str(&format!(
                "| {} | {} | {:.3} | {:.4} at {:.1} |",
                pose_text(&self.axes, pose),
                if peaks.is_empty() { "–".into() } else { peaks },
                m.dynamic_stiffness() * 1e-6,
                m.min_re.0 * 1e6,
                m.min_re.1
            ));
            if let Some(ks) = self.ks {
                s.push_str(&match m.b_lim(ks) {
                    Some(b) => format!(" {:.3} |", b * 1e3),
                    None => " – |".into(),
                });
            }
            s.push('\n');
        }
        s
    }

    /// Pose indices along `axis` through the first pose (every other axis at its value there),
    /// sorted by the axis value; empty if the axis takes one value only.
    pub fn axis_line(&self, axis: &str) -> Vec<usize> {
        let Some((first, _)) = self.poses.first() else {
            return Vec::new();
        };
        let mut line: Vec<usize> = (0..self.poses.len())
            .filter(|&i| {
                let p = &self.poses[i].0;
                self.axes
                    .iter()
                    .filter(|a| *a != axis)
                    .all(|a| p.get(a) == first.get(a))
            })
            .collect();
        line.sort_by(|&a, &b| {
            let v = |i: usize| self.poses[i].0.get(axis).copied().unwrap_or(0.0);
            v(a).total_cmp(&v(b))
        });
        line.dedup_by(|a, b| self.poses[*a].0.get(axis) == self.poses[*b].0.get(axis));
        if line.len() < 2 {
            line.clear();
        }
        line
    }

    /// One sentence per axis and channel: dominant mode and dynamic stiffness at both ends of
    /// the swept range and their change.
    pub fn axis_changes(&self) -> Vec<String> {
        let mut out = Vec::new();
        for axis in &self.axes {
            let line = self.axis_line(axis);
            let (Some(&a), Some(&b)) = (line.first(), line.last()) else {
                continue;
            };
            let (va, vb) = (self.poses[a].0[axis], self.poses[b].0[axis]);
            for (c, ch) in self.channels.iter().enumerate() {
                let (ma, mb) = (&self.poses[a].1[c], &self.poses[b].1[c]);
                let mode = match (ma.dominant_hz(), mb.dominant_hz()) {
                    (Some(fa), Some(fb)) => format!("dominant mode {fa:.1} → {fb:.1} Hz ({})", percent(fa, fb)),
                    _ => "no resonance peak in the band".into(),
                };
                let (ka, kb) = (ma.dynamic_stiffness(), mb.dynamic_stiffness());
                // End-to-end changes hide what happens in between (a symmetric stroke has equal
                // ends), so the spread over every pose of the line is given too.
                let k_all: Vec<f64> = line.iter().map(|&i| self.poses[i].1[c].dynamic_stiffness()).collect();
                let (kmin, kmax) = k_all
                    .iter()
                    .fold((f64::INFINITY, 0.0f64), |(lo, hi), &k| (lo.min(k), hi.max(k)));
                out.push(format!(
                    "{}: over {axis} from {} to {}: {mode}; dynamic stiffness {:.3} → {:.3} N/µm ({}), {:.3}–{:.3} N/µm over the {} poses",
                    ch.label(),
                    trim(va),
                    trim(vb),
                    ka * 1e-6,
                    kb * 1e-6,
                    percent(ka, kb),
                    kmin * 1e-6,
                    kmax * 1e-6,
                    line.len()
                ));
            }
        }
        out
    }

    /// `summary.csv`: one row per pose and channel with the report's figures (SI units but
    /// for the dynamic stiffness in N/µm and b_lim in mm, as the report prints them) and the
    /// pose's least well conditioned interface over all stages.
    pub fn summary_csv(&self) -> String {
        let mut header: Vec<String> = self.axes.clone();
        header.extend(
            [
                "output",
                "direction",
                "peak_hz",
                "peak_m_per_n",
                "max_abs_m_per_n",
                "dynamic_stiffness_n_per_um",
                "min_re_m_per_n",
                "min_re_hz",
            ]
            .map(String::from),
        );
        if self.ks.is_some() {
            header.push("b_lim_mm".into());
        }
        header.push("min_rcond".into());
        let mut s = header.join(",") + "\n";
        for ((pose, metrics), conditions) in self.poses.iter().zip(&self.conditions) {
            let pose_cols: Vec<String> = self
                .axes
                .iter()
                .map(|a| pose.get(a).map_or(String::new(), |v| format!("{v}")))
                .collect();
            let rcond = conditions.iter().map(|c| c.rcond).fold(f64::INFINITY, f64::min);
            for (ch, m) in self.channels.iter().zip(metrics) {
                let mut row = pose_cols.clone();
                let (peak_hz, peak) = m.peaks.first().map_or((String::new(), String::new()), |p| {
                    (format!("{}", p.0), format!("{:e}", p.1))
                });
                row.extend([
                    ch.output.clone(),
                    format!("{}{}", ch.direction, ch.direction),
                    peak_hz,
                    peak,
                    format!("{:e}", m.max_abs),
                    format!("{}", m.dynamic_stiffness() * 1e-6),
                    format!("{:e}", m.min_re.0),
                    format!("{}", m.min_re.1),
                ]);
                if let Some(ks) = self.ks {
                    row.push(m.b_lim(ks).map_or(String::new(), |b| format!("{}", b * 1e3)));
                }
                row.push(if rcond.is_finite() {
                    format!("{rcond:e}")
                } else {
                    String::new()
                });
                s.push_str(&row.join(","));
                s.push('\n');
            }
        }
        s
    }

    /// Per stage, in stage order: the pose and line of its smallest reciprocal condition
    /// estimate over the sweep (the first of equals).
    pub fn worst_conditions(&self) -> Vec<WorstCondition> {
        let mut worst: Vec<WorstCondition> = Vec::new();
        for (pose, conditions) in self.conditions.iter().enumerate() {
            for &c in conditions {
                match worst.iter_mut().find(|w| w.condition.stage == c.stage) {
                    Some(w) if c.rcond < w.condition.rcond => *w = WorstCondition { pose, condition: c },
                    Some(_) => {}
                    None => worst.push(WorstCondition { pose, condition: c }),
                }
            }
        }
        worst.sort_by_key(|w| w.condition.stage);
        worst
    }

    /// One sentence per stage: its worst reciprocal condition estimate, where, and a warning
    /// when it is below [`WARN_RCOND`].
    pub fn conditioning(&self) -> Vec<String> {
        self.worst_conditions().iter().map(|w| self.condition_line(w)).collect()
    }

    /// The sentence of [`Report::conditioning`] for one stage's worst line.
    pub fn condition_line(&self, w: &WorstCondition) -> String {
        let c = w.condition;
        let digits = (-c.rcond.log10()).max(0.0).round();
        let label = self.stages.get(c.stage);
        let at = if label.is_some_and(|l| l.position_invariant) {
            "every pose".to_string()
        } else {
            pose_text(&self.axes, &self.poses[w.pose].0)
        };
        let mut line = format!(
            "interface of stage {} (contacts {}): worst reciprocal condition {:.2e}, at {at} and {:.1} Hz",
            c.stage + 1,
            label.map_or("?", |l| l.contacts.as_str()),
            c.rcond,
            c.hz
        );
        if c.rcond < WARN_RCOND {
            line.push_str(&format!(
                ". Warning: the coupled receptance there may have lost about {digits} of its 16 digits \
                 to the interface solve; check the joints and contact windows of this stage"
            ));
        }
        line
    }

    /// The whole report as Markdown.
    pub fn markdown(&self, machine: &str) -> String {
        let mut s = format!("# Position-dependence report: {machine}\n\n");
        match self.ks {
            Some(ks) => s.push_str(&format!(
                "Cutting coefficient K_s = {ks:.4e} N/m²; b_lim = −1/(2 K_s min Re G).\n\n"
            )),
            None => s.push_str(
                "No cutting coefficient given (`cutting_coefficient` in the file or `--ks`): b_lim not reported.\n\n",
            ),
        }
        s.push_str("## Change over each axis\n\n");
        let changes = self.axis_changes();
        if changes.is_empty() {
            s.push_str("No axis takes more than one value in this sweep.\n");
        }
        for c in changes {
            s.push_str(&format!("- {c}\n"));
        }
        s.push_str(&format!(
            "\n## Interface conditioning\n\nThe smallest reciprocal condition estimate{} of each stage's interface system \
             over every pose and frequency line (1: perfectly conditioned; about 10⁻ᵏ: about k digits lost). \
             Per pose in `conditioning.csv`.\n\n",
            if self.estimate.is_empty() {
                String::new()
            } else {
                format!(" (`{}`)", self.estimate)
            }
        ));
        for c in self.conditioning() {
            s.push_str(&format!("- {c}\n"));
        }
        for (c, ch) in self.channels.iter().enumerate() {
            s.push_str(&format!("\n## {}\n\n{}", ch.label(), self.table(c)));
        }
        s
    }
}

/// How `rcsa verify` reports check (a) at one pose: the worst interface's figures (empty
/// without a coupling stage) and the verdict. Round-off through an interface solve grows like
/// ε / rcond, so a failure names the stage when that alone could exceed `limit`: then the
/// joints, not the coupling, are suspect.
pub fn round_off_verdict(ok: bool, worst: Option<StageCondition>, limit: f64) -> (String, String) {
    let plain = if ok { "ok" } else { "FAILED" }.to_string();
    let Some(c) = worst else {
        return (String::new(), plain);
    };
    let interface = format!(
        ", worst interface rcond {:.2e} (stage {}, {:.1} Hz)",
        c.rcond,
        c.stage + 1,
        c.hz
    );
    let expected = f64::EPSILON / c.rcond;
    let verdict = if !ok && expected > limit {
        format!(
            "FAILED: stage {}'s interface allows errors near ε / rcond = {expected:.1e}",
            c.stage + 1
        )
    } else {
        plain
    };
    (interface, verdict)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_oscillator_figures_match_hand_values() {
        // G = 1/(k − mω² + icω): peak near ω_n, min Re G = −1/(2 k ζ (1+ζ))·… ≈ −1/(4kζ).
        let (k, m, zeta): (f64, f64, f64) = (1e7, 1.0, 0.02);
        let wn = (k / m).sqrt();
        let c = 2.0 * zeta * (k * m).sqrt();
        let hz: Vec<f64> = (1..4000).map(|i| i as f64 * 0.25).collect();
        let g: Vec<c64> = hz
            .iter()
            .map(|f| {
                let w = 2.0 * std::f64::consts::PI * f;
                c64::new(k - m * w * w, c * w).inv()
            })
            .collect();
        let mt = Metrics::of(&hz, &g);
        let fn_hz = wn / (2.0 * std::f64::consts::PI);
        assert!((mt.dominant_hz().unwrap() - fn_hz).abs() < 0.5, "{:?}", mt.peaks);
        // |G|max = 1/(2kζ√(1−ζ²)); min Re G = −1/(4kζ(1+ζ)) for light damping.
        let gmax = 1.0 / (2.0 * k * zeta * (1.0 - zeta * zeta).sqrt());
        assert!((mt.max_abs - gmax).abs() < 2e-3 * gmax);
        let re_min = -1.0 / (4.0 * k * zeta * (1.0 + zeta));
        assert!((mt.min_re.0 - re_min).abs() < 2e-3 * re_min.abs());
        let ks = 2e9;
        let b = mt.b_lim(ks).unwrap();
        assert!((b - (-1.0 / (2.0 * ks * re_min))).abs() < 3e-3 * b);
    }

    #[test]
    fn conditioning_names_each_stages_worst_pose_and_warns_below_the_threshold() {
        let pose = |z: f64| Pose::from([("z".to_string(), z)]);
        let cond = |stage: usize, rcond: f64, hz: f64| StageCondition { stage, rcond, hz };
        let r = Report {
            axes: vec!["z".into()],
            poses: vec![
                (pose(0.1), Vec::new()),
                (pose(0.4), Vec::new()),
                (pose(0.7), Vec::new()),
            ],
            stages: vec![
                StageLabel {
                    contacts: "bolts".into(),
                    position_invariant: true,
                },
                StageLabel {
                    contacts: "z_guides".into(),
                    position_invariant: false,
                },
            ],
            conditions: vec![
                vec![cond(0, 1e-3, 50.0), cond(1, 2e-4, 80.0)],
                vec![cond(0, 1e-3, 50.0), cond(1, 3e-12, 812.5)],
                // A later equal value does not displace the first.
                vec![cond(0, 1e-3, 50.0), cond(1, 3e-12, 900.0)],
            ],
            ..Default::default()
        };
        let worst = r.worst_conditions();
        assert_eq!(
            worst,
            [
                WorstCondition {
                    pose: 0,
                    condition: cond(0, 1e-3, 50.0)
                },
                WorstCondition {
                    pose: 1,
                    condition: cond(1, 3e-12, 812.5)
                },
            ]
        );
        let lines = r.conditioning();
        assert_eq!(
            lines[0],
            "interface of stage 1 (contacts bolts): worst reciprocal condition 1.00e-3, at every pose and 50.0 Hz"
        );
        assert!(!lines[0].contains("Warning"));
        // 3e-12: log10 gives 11.5 digits lost, rounded to 12.
        assert!(
            lines[1].starts_with("interface of stage 2 (contacts z_guides): worst reciprocal condition 3.00e-12, at z=0.4 and 812.5 Hz. Warning:")
                && lines[1].contains("about 12 of its 16 digits"),
            "{}",
            lines[1]
        );
        assert!(r.markdown("m").contains("## Interface conditioning"));
    }

    #[test]
    fn axis_change_reports_the_spread_between_equal_ends() {
        // A symmetric stroke: both ends alike, the middle twice as stiff.
        let metrics = |k: f64| Metrics {
            peaks: vec![(100.0, 1.0 / k)],
            max_abs: 1.0 / k,
            min_re: (-0.5 / k, 100.0),
        };
        let pose = |z: f64| Pose::from([("z".to_string(), z)]);
        let r = Report {
            axes: vec!["z".into()],
            channels: vec![Channel {
                output: "tool".into(),
                direction: "x".into(),
            }],
            poses: vec![
                (pose(-1.0), vec![metrics(1e6)]),
                (pose(0.0), vec![metrics(2e6)]),
                (pose(1.0), vec![metrics(1e6)]),
            ],
            ks: Some(1e9),
            ..Default::default()
        };
        let lines = r.axis_changes();
        assert_eq!(lines.len(), 1);
        assert!(
            lines[0].contains("(+0.0 %)") && lines[0].contains("1.000–2.000 N/µm over the 3 poses"),
            "{}",
            lines[0]
        );
        // b_lim = −1/(2 K_s min Re G) = 1/(2 · 1e9 · 0.5e-6) = 1 mm at the ends.
        assert!(r.table(0).contains("| 1.000 |"), "{}", r.table(0));
    }

    #[test]
    fn round_off_verdict_blames_the_interface_only_when_its_conditioning_explains_the_failure() {
        let c = |rcond: f64| {
            Some(StageCondition {
                stage: 1,
                rcond,
                hz: 5.0,
            })
        };
        let (interface, verdict) = round_off_verdict(true, c(1e-12), 1e-9);
        assert_eq!(interface, ", worst interface rcond 1.00e-12 (stage 2, 5.0 Hz)");
        assert_eq!(verdict, "ok");
        // ε / 1e-9 = 2.2e-7 exceeds the limit: the stage is named.
        let (_, verdict) = round_off_verdict(false, c(1e-9), 1e-9);
        assert_eq!(
            verdict,
            "FAILED: stage 2's interface allows errors near ε / rcond = 2.2e-7"
        );
        // ε / 0.1 is far below it: a plain failure.
        assert_eq!(round_off_verdict(false, c(0.1), 1e-9).1, "FAILED");
        assert_eq!(
            round_off_verdict(false, None, 1e-9),
            (String::new(), "FAILED".to_string())
        );
    }
}
