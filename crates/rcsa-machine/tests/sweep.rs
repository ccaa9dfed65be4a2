//! The sweep executor on the example machine: results in pose order, equal to one-shot
//! coupling, stage work shared through the cache exactly as the plan's dependencies say, a
//! response that changes with the axis that moves the spindle head, and one that must not change
//! between mirror-image table positions.

use std::collections::BTreeMap;
use std::path::Path;

use rcsa_core::{CouplingOptions, FrequencyGrid};
use rcsa_machine::build::build_all;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::couple_at_pose;
use rcsa_machine::sweep::{outputs, poses, sweep, PoseOutputs, SweepOptions};
use rcsa_machine::{load_machine, Model};

#[test]
fn sweep_is_ordered_exact_and_cached() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines");
    let text = std::fs::read_to_string(dir.join("three_axis_column.yaml")).unwrap();
    let m = load_machine(&text, "three_axis_column.yaml").unwrap();
    assert_eq!(poses(&m, &dir).unwrap().len(), 27);
    let subs: Vec<_> = build_all(&m).unwrap();
    let p = plan(&m).unwrap();
    let grid = FrequencyGrid::linear(20.0, 800.0, 40).unwrap();
    let mut list = Vec::new();
    for x in [0.0, 0.2] {
        for z in [0.1, 0.6] {
            list.push(BTreeMap::from([
                ("x".to_string(), x),
                ("y".to_string(), 0.0),
                ("z".to_string(), z),
            ]));
        }
    }
    let mut got = Vec::new();
    let progress = std::sync::atomic::AtomicUsize::new(0);
    let model = Model::new(m.clone(), subs.clone(), p, grid.clone()).unwrap();
    let report = |done: usize, total: usize| {
        assert!(done <= total);
        progress.fetch_max(done, std::sync::atomic::Ordering::Relaxed);
    };
    let options = SweepOptions {
        chunk: 3,
        coupling: CouplingOptions::default(),
        progress: Some(&report),
    };
    let stats = sweep(&model, &list, &options, |r: PoseOutputs| {
        got.push(r);
        Ok(())
    })
    .unwrap();
    assert_eq!(progress.into_inner(), 4);
    assert_eq!(got.iter().map(|r| r.index).collect::<Vec<_>>(), [0, 1, 2, 3]);
    // Stage work: bolts once, the z branch per z value, the x branch per x value, the final
    // stage per pose.
    assert_eq!(stats.stage_evaluations, 1 + 2 + 2 + 4, "{stats:?}");
    for r in &got {
        let one = couple_at_pose(&m, &subs, &r.pose, &grid).unwrap();
        let labels: Vec<_> = one.point_dofs.iter().flatten().copied().collect();
        let named = rcsa_machine::pose::named_points(&m, &subs).unwrap();
        let expect = outputs(&m, &one.coupled.receptance.select(&labels, &labels).unwrap(), &named).unwrap();
        for ((name, a), (_, b)) in r.outputs.iter().zip(&expect) {
            for f in 0..grid.len() {
                let scale = b.at(f).norm_max();
                for i in 0..3 {
                    for j in 0..3 {
                        assert!(
                            (a.get(f, i, j) - b.get(f, i, j)).norm() <= 1e-9 * scale,
                            "{name} at pose {}",
                            r.index
                        );
                    }
                }
            }
        }
    }
    // Moving the head along z changes the tool-point receptance (the column's rails support
    // it at different heights).
    let tool = |r: usize| &got[r].outputs[0].1;
    let change = (0..grid.len())
        .map(|f| (tool(0).get(f, 1, 1) - tool(1).get(f, 1, 1)).norm() / tool(1).get(f, 1, 1).norm())
        .fold(0.0, f64::max);
    assert!(change > 0.05, "z moved the tool-point response by only {change:e}");
}

/// Where the response must not change: the three-axis machine is mirror-symmetric about the
/// plane x = 0 (every mesh, rail, window and the tool point), so moving the table to +x or −x
/// gives the same direct receptances at the tool, to round-off. Moving x does change them a
/// little (through the saddle, bed and column), so this is a real check of the kinematics and
/// window selection rather than of an uncoupled output.
#[test]
fn mirrored_table_positions_give_the_same_tool_point_response() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines");
    let text = std::fs::read_to_string(dir.join("three_axis_column.yaml")).unwrap();
    let m = load_machine(&text, "three_axis_column.yaml").unwrap();
    let subs: Vec<_> = build_all(&m).unwrap();
    let grid = FrequencyGrid::linear(20.0, 1500.0, 60).unwrap();
    let at = |x: f64| {
        let pose = BTreeMap::from([("x".to_string(), x), ("y".to_string(), 0.1), ("z".to_string(), 0.35)]);
        couple_at_pose(&m, &subs, &pose, &grid).unwrap()
    };
    let (plus, minus, centre) = (at(0.2), at(-0.2), at(0.0));
    let tool = plus.point_dofs[0];
    let (mut mirror, mut moved) = (0.0f64, 0.0f64);
    for f in 0..grid.len() {
        for d in tool {
            let g = |r: &rcsa_machine::pose::PoseResult| r.coupled.receptance.get_by_label(f, &d, &d).unwrap();
            let scale = g(&centre).norm();
            mirror = mirror.max((g(&plus) - g(&minus)).norm() / scale);
            moved = moved.max((g(&plus) - g(&centre)).norm() / scale);
        }
    }
    eprintln!("mirror-image poses differ by {mirror:.1e}; x = 0.2 vs 0 by {moved:.1e}");
    assert!(mirror <= 1e-9, "±x differ by {mirror:e}");
    assert!(
        moved > 1e3 * mirror.max(1e-15),
        "x = 0.2 vs 0: {moved:e}, mirror error {mirror:e}"
    );
}
