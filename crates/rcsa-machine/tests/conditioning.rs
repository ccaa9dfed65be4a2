//! Each stage's reported interface conditioning at a pose: one entry per stage, the smallest of
//! the coupling's per-line estimates at the line it names (checked against every line coupled on
//! its own), the same whether the stage came from the cache or was computed afresh, and only the
//! conditioning changes with the condition estimate.

use std::collections::BTreeMap;
use std::path::Path;

use rcsa_core::{ConditionEstimate, CouplingOptions, FrequencyGrid};
use rcsa_machine::build::{build_all, Substructure};
use rcsa_machine::plan::{plan, Plan};
use rcsa_machine::stages::StageCache;
use rcsa_machine::sweep::{sweep, PoseOutputs, SweepOptions, SweepStats};
use rcsa_machine::{load_machine, Machine, Model};

fn example() -> (Machine, Vec<Substructure>, Plan) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let m = load_machine(&text, "three_axis_column.yaml").unwrap();
    let p = plan(&m).unwrap();
    let subs = build_all(&m).unwrap();
    (m, subs, p)
}

/// Every pose's results, in order, and the sweep's figures.
fn swept(
    (m, subs, p): &(Machine, Vec<Substructure>, Plan),
    poses: &[BTreeMap<String, f64>],
    grid: &FrequencyGrid,
    options: &CouplingOptions,
) -> (Vec<PoseOutputs>, SweepStats) {
    let mut results = Vec::new();
    let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    let options = SweepOptions {
        chunk: 2,
        coupling: options.clone(),
        ..SweepOptions::default()
    };
    let stats = sweep(&model, poses, &options, |r: PoseOutputs| {
        results.push(r);
        Ok(())
    })
    .unwrap();
    (results, stats)
}

fn pose(x: f64, z: f64) -> BTreeMap<String, f64> {
    [("x".to_string(), x), ("y".to_string(), 0.1), ("z".to_string(), z)].into()
}

/// Relative agreement for estimates recomputed on another grid: the lane kernel gives every line
/// the one-line algorithm's bits, but the synthesis may round a line differently in another
/// batch; 1e-9 is far below the difference between neighbouring lines' estimates.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

#[test]
fn each_stage_reports_its_smallest_line_estimate() {
    let (m, subs, p) = example();
    let grid = FrequencyGrid::linear(40.0, 1200.0, 8).unwrap();
    let at = pose(0.1, 0.35);
    let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    let full = model.couple(&at, &StageCache::default()).unwrap();
    assert_eq!(
        full.conditions.iter().map(|c| c.stage).collect::<Vec<_>>(),
        (0..p.stages.len()).collect::<Vec<_>>(),
        "one entry per stage, in stage order"
    );
    for c in &full.conditions {
        assert!(c.rcond > 0.0 && c.rcond <= 1.0 + 1e-12, "{c:?}");
        assert!(grid.hz().contains(&c.hz), "{c:?} names a line of the grid");
    }
    // Every line on its own: the reported figure is the smallest, found at the line it names.
    let mut smallest = vec![f64::INFINITY; p.stages.len()];
    let mut first_stage = Vec::new();
    for &hz in grid.hz() {
        let one = FrequencyGrid::from_hz(vec![hz]).unwrap();
        let single = model
            .clone()
            .with_grid(one)
            .couple(&at, &StageCache::default())
            .unwrap();
        first_stage.push(single.conditions[0].rcond);
        for (s, c) in single.conditions.iter().enumerate() {
            assert_eq!(c.hz, hz);
            smallest[s] = smallest[s].min(c.rcond);
            if hz == full.conditions[s].hz {
                assert!(
                    close(c.rcond, full.conditions[s].rcond),
                    "stage {s} at {hz} Hz: {} alone, {} in the sweep",
                    c.rcond,
                    full.conditions[s].rcond
                );
            }
        }
    }
    for (s, c) in full.conditions.iter().enumerate() {
        assert!(
            close(smallest[s], c.rcond),
            "stage {s}: smallest line {} vs reported {c:?}",
            smallest[s]
        );
    }
    // Estimates vary over the band, so the check above is not one of equal numbers.
    assert!(
        first_stage.iter().any(|&r| !close(r, first_stage[0])),
        "{first_stage:?}"
    );
    let worst = full.worst_condition().unwrap();
    assert!(full.conditions.iter().all(|c| c.rcond >= worst.rcond));
}

#[test]
fn cached_stages_report_the_conditions_they_were_computed_with() {
    let machine = example();
    let (m, subs, p) = &machine;
    let grid = FrequencyGrid::linear(40.0, 1200.0, 6).unwrap();
    let poses = [pose(0.0, 0.1), pose(0.0, 0.35), pose(0.2, 0.35), pose(0.2, 0.6)];
    let (results, stats) = swept(&machine, &poses, &grid, &CouplingOptions::default());
    assert!(stats.cache_hits > 0, "the sweep reuses stages: {stats:?}");
    assert_eq!(results.len(), poses.len());
    let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
    for (r, at) in results.iter().zip(&poses) {
        let fresh = model.couple(at, &StageCache::default()).unwrap();
        assert_eq!(r.conditions, fresh.conditions, "pose {at:?}");
    }
    // The position-invariant first stage is the same evaluation at every pose.
    assert!(results.iter().all(|r| r.conditions[0] == results[0].conditions[0]));
}

#[test]
fn first_probe_changes_only_the_reported_conditioning() {
    let machine = example();
    // On this band the first probe exceeds Hager–Higham's estimate in one stage's worst line at
    // each pose (measured: 9 stage minima equal, 3 above).
    let grid = FrequencyGrid::linear(5.0, 2000.0, 40).unwrap();
    let poses = [pose(0.0, 0.1), pose(0.2, 0.35), pose(-0.2, 0.6)];
    let run = |estimate: ConditionEstimate| {
        let options = CouplingOptions {
            condition_estimate: estimate,
            ..CouplingOptions::default()
        };
        swept(&machine, &poses, &grid, &options).0
    };
    let (hager, first) = (run(ConditionEstimate::HagerHigham), run(ConditionEstimate::FirstProbe));
    let (mut equal, mut above) = (0, 0);
    for (h, f) in hager.iter().zip(&first) {
        assert_eq!(
            h.outputs, f.outputs,
            "pose {:?}: the receptances are the same bits",
            h.pose
        );
        for (a, b) in h.conditions.iter().zip(&f.conditions) {
            // Every line's first probe is at least Hager–Higham's reciprocal estimate, so the
            // smallest over the lines is too.
            assert!(b.rcond >= a.rcond, "pose {:?}: {a:?} vs first probe {b:?}", h.pose);
            if b.rcond == a.rcond {
                equal += 1;
            } else {
                above += 1;
            }
        }
    }
    // Both happen on this band: the option reaches the coupling, and mostly agrees.
    assert!(above >= 1 && equal > above, "{equal} equal, {above} above");
}
