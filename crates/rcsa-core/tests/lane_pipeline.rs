//! The fused per-position path (compressed modal factors synthesised lane-minor, a
//! position-invariant side gathered once, `CouplingPlan::solve_batch`) against the plain path
//! (exact synthesis into FRF arrays, `CouplingPlan::couple`).

use faer::Mat;
use rcsa_core::*;

/// Deterministic values in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// A 6-DOF point model with `hz` modes at the tool point 1 (translations) and points `ids`.
fn model(name: &str, ids: &[u64], hz: &[f64], seed: &mut u64, residual: bool) -> ModalModel {
    let mut labels = if ids.contains(&100) {
        Dof::of_point(1, &Direction::TRANSLATIONS)
    } else {
        Vec::new()
    };
    for &p in ids {
        labels.extend(Dof::of_point(p, &Direction::ALL));
    }
    let dofs = DofSet::new(labels, name).unwrap();
    let n = dofs.len();
    let shapes = Mat::from_fn(n, hz.len(), |_, _| 0.1 * lcg(seed));
    let m = ModalModel::from_hz(name, dofs, shapes, hz, vec![0.03; hz.len()], vec![1.0; hz.len()]).unwrap();
    if residual {
        // Symmetric positive semi-definite, like a truncated-mode residual.
        let g = Mat::from_fn(n, 3, |_, _| 1e-9 * lcg(seed));
        m.with_residual(&g * g.transpose()).unwrap()
    } else {
        m
    }
}

#[test]
fn fused_lane_path_equals_plain_coupling() {
    let mut seed = 11;
    // 203 lines: partial last batch (203 = 25·8 + 3) and partial last chunk.
    let grid = FrequencyGrid::linear(5.0, 1500.0, 203).unwrap();
    let carriage_hz: Vec<f64> = (0..40)
        .map(|r| if r < 6 { 0.0 } else { 90.0 * (r as f64 - 4.0) })
        .collect();
    let track_hz: Vec<f64> = (0..120).map(|r| 50.0 * (1.0 + r as f64).powf(1.4)).collect();
    let carriage = model("carriage", &[100, 101], &carriage_hz, &mut seed, false);
    let track = model("track", &[200, 201], &track_hz, &mut seed, true);
    // One axis-aligned joint and one in a rotated frame with a free direction.
    let (c, s) = (0.6f64, 0.8f64);
    let stiff = JointDirection::with_damping_ratio(2e8, 0.1, 1.0);
    let soft = JointDirection::flexible(3e6, 40.0);
    let joints = [
        Joint::axis_aligned("straight", vec![stiff, stiff, JointDirection::Free, soft, soft, soft]).unwrap(),
        Joint::new(
            "rotated",
            [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
            vec![stiff, JointDirection::Free, stiff, soft, JointDirection::Free, soft],
        )
        .unwrap(),
    ];
    let pairs: Vec<ContactPair> = joints
        .iter()
        .enumerate()
        .map(|(k, j)| ContactPair {
            name: format!("guide {k}"),
            a: PointRef {
                component: 0,
                point: 100 + k as u64,
            },
            b: PointRef {
                component: 1,
                point: 200 + k as u64,
            },
            joint: j.clone(),
        })
        .collect();
    let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let plan = CouplingPlan::new(&[carriage.dofs(), track.dofs()], &pairs, &outputs).unwrap();

    // Plain path.
    let y0 = carriage.receptance(&grid, plan.required_dofs(0)).unwrap();
    let y1 = track.receptance(&grid, plan.required_dofs(1)).unwrap();
    let plain = plan.couple(&[&y0, &y1], &CouplingOptions::default()).unwrap();

    // Fused path.
    let carriage_lanes = plan.gather_lanes(0, &y0).unwrap();
    assert!(
        carriage_lanes.is_symmetric(),
        "synthesised receptances are symmetric bit for bit"
    );
    let sub = track.restricted(plan.required_dofs(1)).unwrap();
    let factors = ModalFactors::compressed(&sub, &grid, 1e-12).unwrap();
    assert!(
        factors.rank() < factors.nmodes(),
        "rank {} of {}",
        factors.rank(),
        factors.nmodes()
    );
    let mut sws = SynthesisWorkspace::default();
    factors.load_shapes(sub.shapes(), sub.residual(), &mut sws);
    let (lanes, n2) = (batch_lu::LANES, plan.required_dofs(1).len().pow(2));
    let chunk = 40;
    let mut re = vec![[0.0; batch_lu::LANES]; chunk / lanes * n2];
    let mut im = re.clone();
    let mut cws = plan.workspace();
    let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
    let mut out = vec![c64::new(0.0, 0.0); grid.len() * 9];
    let mut rcond = vec![0.0; grid.len()];
    for f0 in (0..grid.len()).step_by(chunk) {
        let len = chunk.min(grid.len() - f0);
        factors.synthesize_lanes(&mut sws, f0, len, SplitLanesMut::new(&mut re, &mut im));
        for (k, l0) in (f0..f0 + len).step_by(lanes).enumerate() {
            let nl = lanes.min(f0 + len - l0);
            let track_block = LaneBlock::symmetric(SplitLanes::new(&re, &im).slice(k * n2..(k + 1) * n2));
            plan.solve_batch(
                &omegas[l0..l0 + nl],
                &[carriage_lanes.batch(l0 / lanes), track_block],
                &mut cws,
                &mut out[l0 * 9..(l0 + nl) * 9],
                &mut rcond[l0..l0 + nl],
            );
        }
    }

    let mut worst = 0.0f64;
    for f in 0..grid.len() {
        let y = plain.receptance.at(f);
        let norm = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(y[(i, j)].norm()));
        for i in 0..3 {
            for j in 0..3 {
                worst = worst.max((out[f * 9 + i * 3 + j] - y[(i, j)]).norm() / norm);
            }
        }
        let rc = plain.rcond[f];
        assert!(
            (rcond[f] - rc).abs() <= 1e-6 * rc,
            "line {f}: rcond {} vs {rc}",
            rcond[f]
        );
    }
    // Compression to 1e-12 per factor is far below the modal-sum scale of each entry (measured
    // 1.5e-14 here); 1e-11 leaves room for rounding through the interface solve.
    eprintln!(
        "fused vs plain: worst {worst:.2e}, rank {} of {}",
        factors.rank(),
        factors.nmodes()
    );
    assert!(worst < 1e-11, "fused vs plain: worst relative difference {worst:.2e}");
}

#[test]
fn lane_synthesis_equals_row_major_synthesis() {
    let mut seed = 5;
    let grid = FrequencyGrid::linear(1.0, 800.0, 37).unwrap();
    let hz: Vec<f64> = (0..15).map(|r| 30.0 + 70.0 * r as f64).collect();
    let m = model("m", &[200], &hz, &mut seed, true);
    let factors = ModalFactors::new(&m, &grid).unwrap();
    let n = m.dofs().len();
    let mut ws = SynthesisWorkspace::default();
    let mut rows = vec![c64::new(0.0, 0.0); grid.len() * n * n];
    factors.synthesize_symmetric(m.shapes(), m.residual(), &mut ws, &mut rows);
    let batches = grid.len().div_ceil(batch_lu::LANES);
    let mut re = vec![[f64::NAN; batch_lu::LANES]; batches * n * n];
    let mut im = re.clone();
    factors.load_shapes(m.shapes(), m.residual(), &mut ws);
    factors.synthesize_lanes(&mut ws, 0, grid.len(), SplitLanesMut::new(&mut re, &mut im));
    for f in 0..batches * batch_lu::LANES {
        // Spare lanes of the last batch repeat the last line.
        let line = f.min(grid.len() - 1);
        let (b, lane) = (f / batch_lu::LANES, f % batch_lu::LANES);
        for t in 0..n * n {
            let v = rows[line * n * n + t];
            assert_eq!(
                (re[b * n * n + t][lane], im[b * n * n + t][lane]),
                (v.re, v.im),
                "line {f} entry {t}"
            );
        }
    }
}
