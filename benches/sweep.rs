//! Sweep benchmark (issue 3 §7): `three_axis_column.yaml` on an n × n × n grid of poses over the
//! full strokes at the file's 1000 lines, for growing n, printing wall time, time per pose and
//! stage-cache figures so the effect of caching shows in how total time grows with n.
//! The target: 20 × 20 × 20 in under 10 s on the 2-core CI machine.
//!
//! Run: `cargo bench --bench sweep` (sizes 2, 4, 8, 20) or
//! `RCSA_SWEEP_SIZES=2,4 cargo bench --bench sweep`. Peak memory: run it under
//! `/usr/bin/time -v`.

use std::time::Instant;

use rcsa::core::FrequencyGrid;
use rcsa::machine::build::build_all;
use rcsa::machine::load_machine;
use rcsa::machine::plan::plan;
use rcsa::machine::pose::Pose;
use rcsa::machine::sweep::{sweep, PoseOutputs, SweepOptions};
use rcsa::machine::Model;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/machines/three_axis_column.yaml");
    let sizes: Vec<usize> = std::env::var("RCSA_SWEEP_SIZES")
        .unwrap_or_else(|_| "2,4,8,20".into())
        .split(',')
        .map(|s| s.trim().parse())
        .collect::<Result<_, _>>()?;
    let text = std::fs::read_to_string(path)?;
    let m = load_machine(&text, path)?;
    let t = Instant::now();
    let subs = build_all(&m)?;
    println!("substructures built and analysed in {:.2} s", t.elapsed().as_secs_f64());
    let p = plan(&m)?;
    let fs = &m.file().frequency;
    let grid = FrequencyGrid::linear(fs.start_hz, fs.stop_hz, fs.lines)?;
    let model = Model::new(m.clone(), subs, p, grid.clone())?;
    println!(
        "{} lines, {} cores\n{:>4} {:>7} {:>10} {:>12} {:>12} {:>11} {:>11}",
        grid.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        "n",
        "poses",
        "total (s)",
        "per pose (ms)",
        "stage evals",
        "cache hits",
        "proj. hits"
    );
    for n in sizes {
        let mut poses = Vec::with_capacity(n * n * n);
        let values = |a: &str| -> Vec<f64> {
            let spec = m.file().axes.iter().find(|x| x.name == a).expect("axis of the example");
            let [lo, hi] = spec.range().expect("linear axis");
            (0..n)
                .map(|i| {
                    if n == 1 {
                        lo
                    } else {
                        lo + (hi - lo) * i as f64 / (n - 1) as f64
                    }
                })
                .collect()
        };
        let (xs, ys, zs) = (values("x"), values("y"), values("z"));
        for &x in &xs {
            for &y in &ys {
                for &z in &zs {
                    poses.push(Pose::from([("x".into(), x), ("y".into(), y), ("z".into(), z)]));
                }
            }
        }
        let t = Instant::now();
        let mut checksum = 0.0;
        let stats = sweep(&model, &poses, &SweepOptions::default(), |r: PoseOutputs| {
            // Touch the results so nothing is optimised away, as a writer would.
            checksum += r.outputs.iter().map(|(_, y)| y.data()[0].norm()).sum::<f64>();
            Ok(())
        })?;
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{n:>4} {:>7} {secs:>10.2} {:>12.1} {:>12} {:>11} {:>11}",
            stats.poses,
            1e3 * secs / stats.poses as f64,
            stats.stage_evaluations,
            stats.cache_hits,
            stats.projection_hits
        );
        assert!(checksum.is_finite());
    }
    Ok(())
}
