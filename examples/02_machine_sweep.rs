//! Example 02: a whole machine from YAML — load and validate
//! `examples/machines/three_axis_column.yaml`, build its FE substructures, print the coupling
//! plan, sweep the file's positions (staged coupling with a cache, parallel over poses), print
//! each pose's tool-point peak, dynamic stiffness and least well conditioned interface, and write
//! the tool-point and tool–workpiece receptances to `out/02_<file stem>.csv`.
//!
//! Run: `cargo run --release --example 02_machine_sweep [FILE.yaml]`.
//!
//! Prints last, for the bundled file, `figure: tool-point yy peak 224.7 Hz at pose 0, 272.6 Hz at
//! pose 26`: the head low on the column (z = 0.1) and high (z = 0.6); `tests/examples.rs` checks
//! both to within 3 Hz (the grid's lines are 2 Hz apart).

use std::io::Write;
use std::time::Instant;

use rcsa::core::FrequencyGrid;
use rcsa::machine::build::build_all;
use rcsa::machine::load_machine;
use rcsa::machine::plan::plan;
use rcsa::machine::schema::Spacing;
use rcsa::machine::sweep::{poses, sweep, PoseOutputs, SweepOptions};
use rcsa::machine::Model;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. Load and validate the description; build and analyse its substructures.
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/examples/machines/three_axis_column.yaml").into());
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let m = load_machine(&text, &path)?;
    let t = Instant::now();
    let subs = build_all(&m)?;
    for s in &subs {
        println!(
            "{:<14} {:>5} DOFs, {:>4} modes kept of {}",
            s.name,
            s.full_modal.dofs().len(),
            s.modal.nmodes(),
            s.full_modal.nmodes()
        );
    }
    println!("built and analysed in {:.2} s\n", t.elapsed().as_secs_f64());
    // Every contact window must hold track nodes over the whole stroke, not only at the poses.
    rcsa::machine::pose::check_windows(&m, &subs)?;
    // 2. The coupling plan: stages in order, each with the axes it depends on.
    let p = plan(&m)?;
    print!("{}", p.to_text());
    let fs = &m.file().frequency;
    let grid = match fs.spacing {
        Spacing::Linear => FrequencyGrid::linear(fs.start_hz, fs.stop_hz, fs.lines)?,
        Spacing::Logarithmic => FrequencyGrid::logarithmic(fs.start_hz, fs.stop_hz, fs.lines)?,
    };
    let dir = std::path::Path::new(&path)
        .parent()
        .unwrap_or(std::path::Path::new("."));
    let list = poses(&m, dir)?;
    std::fs::create_dir_all("out")?;
    let stem = std::path::Path::new(&path)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("machine")
        .to_string();
    let out_name = format!("out/02_{stem}.csv");
    let out = std::path::Path::new(&out_name);
    let tmp = out.with_extension("csv.tmp");
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
    let axes: Vec<String> = m.file().axes.iter().map(|a| a.name.clone()).collect();
    writeln!(
        csv,
        "output,{},frequency_hz,xx_re,xx_im,yy_re,yy_im,zz_re,zz_im",
        axes.join(",")
    )?;
    println!(
        "\n{:>5} {:<28} {:>14} {:>18} {:>22}",
        "pose", "axes", "tool peak (Hz)", "1/max|G_yy| (N/µm)", "worst rcond (stage)"
    );
    // 3. The sweep: stages cached by the axes they depend on, poses in parallel, results in
    //    pose order.
    let mut peaks = Vec::new();
    let t = Instant::now();
    let model = Model::new(m, subs, p, grid.clone())?;
    let options = SweepOptions {
        chunk: 8,
        ..SweepOptions::default()
    };
    let stats = sweep(&model, &list, &options, |r: PoseOutputs| {
        let values: Vec<String> = axes
            .iter()
            .map(|a| r.pose.get(a).map_or(String::new(), |v| format!("{v}")))
            .collect();
        for (name, frf) in &r.outputs {
            for f in 0..grid.len() {
                let d = |i: usize| frf.get(f, i, i);
                writeln!(
                    csv,
                    "{name},{},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                    values.join(","),
                    grid.hz()[f],
                    d(0).re,
                    d(0).im,
                    d(1).re,
                    d(1).im,
                    d(2).re,
                    d(2).im
                )
                .map_err(|e| {
                    rcsa::machine::MachineError::Invalid(vec![rcsa::machine::Problem {
                        file: out.display().to_string(),
                        path: String::new(),
                        line: None,
                        message: e.to_string(),
                    }])
                })?;
            }
        }
        let tool = &r.outputs[0].1;
        let peak = (0..grid.len())
            .max_by(|&a, &b| tool.get(a, 1, 1).norm().total_cmp(&tool.get(b, 1, 1).norm()))
            .unwrap_or(0);
        // The least well conditioned interface of the pose: how many digits the coupling
        // may have cost (about k for 10⁻ᵏ).
        let worst = r
            .conditions
            .iter()
            .min_by(|a, b| a.rcond.total_cmp(&b.rcond))
            .map_or("–".to_string(), |c| format!("{:.1e} ({})", c.rcond, c.stage + 1));
        peaks.push(grid.hz()[peak]);
        println!(
            "{:>5} {:<28} {:>14.1} {:>18.2} {:>22}",
            r.index,
            values.join(", "),
            grid.hz()[peak],
            1e-6 / tool.get(peak, 1, 1).norm(),
            worst
        );
        Ok(())
    })?;
    csv.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    std::fs::rename(&tmp, out)?;
    let secs = t.elapsed().as_secs_f64();
    println!(
        "\n{} poses × {} lines in {:.2} s ({:.1} ms per pose); {} stage evaluations, {} cache hits\nwrote {}",
        stats.poses,
        grid.len(),
        secs,
        1e3 * secs / stats.poses as f64,
        stats.stage_evaluations,
        stats.cache_hits,
        out.display()
    );
    // 4. The figure the header states.
    if let (Some(first), Some(last)) = (peaks.first(), peaks.last()) {
        println!(
            "figure: tool-point yy peak {first:.1} Hz at pose 0, {last:.1} Hz at pose {}",
            peaks.len() - 1
        );
    }
    Ok(())
}
