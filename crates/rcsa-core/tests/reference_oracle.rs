//! Every coupling kernel path against the dense reference (`coupling::reference`) on seeded
//! random plans: the general LU path (`couple`, also on non-symmetric receptances), symmetric
//! blocks gathered once and packed (`gather_lanes` + `solve_batch`), the L D Lᵀ outputs
//! (`outputs_only`), compressed modal factors synthesised lane-minor, full and packed, and
//! mapped points (`with_point_maps`), with direct sums and through B Y; the whole-grid entry
//! point `couple_components` from modal and symmetric tabulated components. And the synthesis
//! kernels against the reference's mode-by-mode sum.
//!
//! Tolerance. Each path and the reference solve the same interface system Z = B Y Bᵀ + Γ by a
//! backward-stable LU, so their outputs differ by the solves' forward errors, at most about
//! n ε κ(Z) of the terms that meet in Y_OO − (Y Bᵀ) Z⁻¹ (B Y) (Higham, Accuracy and Stability,
//! Thm. 9.4 and §7.1): relative to |Y_OO| + |Y_c| on the line, the bound is C ε / rcond with rcond
//! the kernel's own estimate of 1/κ(Z) and C = 50 (n ≤ 24 constraints here, times 2 for the
//! estimate). Compression to τ = 1e-13 adds at most τ per entry, 10 τ allowed. The test prints
//! the measured worst in ε / rcond per path (about 1).

use faer::Mat;
use rcsa_core::batch_lu::LANES;
use rcsa_core::coupling::reference;
use rcsa_core::*;

/// Deterministic values in [0, 1).
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

fn pick(seed: &mut u64, n: usize) -> usize {
    ((uniform(seed) * n as f64) as usize).min(n - 1)
}

/// A modal model of `points` (6 DOFs each) with more modes than DOFs, so its
/// receptance has full rank and a rigid interface stays regular; sometimes a rigid-body mode
/// and a residual.
fn component(c: usize, points: &[u64], seed: &mut u64) -> ModalModel {
    let dofs = DofSet::of_points(points, &Direction::ALL, &format!("component {c}")).unwrap();
    let n = dofs.len();
    let nm = n + 4 + pick(seed, 8);
    let rigid = uniform(seed) < 0.3;
    // Half the modes above the band, as in a truncated FE model: smooth there, so their
    // factors compress.
    let hz: Vec<f64> = (0..nm)
        .map(|r| match r {
            0 if rigid => 0.0,
            r if r % 2 == 0 => 40.0 + 3000.0 * uniform(seed),
            _ => 6000.0 + 30000.0 * uniform(seed),
        })
        .collect();
    let zeta = (0..nm).map(|_| 0.005 + 0.05 * uniform(seed)).collect();
    let mass = (0..nm).map(|_| 0.5 + 2.0 * uniform(seed)).collect();
    let shapes = Mat::from_fn(n, nm, |_, _| uniform(seed) - 0.5);
    let m = ModalModel::from_hz(&format!("component {c}"), dofs, shapes, &hz, zeta, mass).unwrap();
    if uniform(seed) < 0.5 {
        let g = Mat::from_fn(n, 3, |_, _| 1e-7 * (uniform(seed) - 0.5));
        m.with_residual(&g * g.transpose()).unwrap()
    } else {
        m
    }
}

fn law(seed: &mut u64) -> JointDirection {
    match pick(seed, 5) {
        0 => JointDirection::Free,
        1 => JointDirection::Rigid,
        _ => JointDirection::flexible(10f64.powf(5.0 + 3.0 * uniform(seed)), 50.0 * uniform(seed)),
    }
}

/// A rotation from a random unit quaternion.
fn rotation(seed: &mut u64) -> [[f64; 3]; 3] {
    let q: [f64; 4] = std::array::from_fn(|_| uniform(seed) - 0.5);
    let s = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / s);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

struct Case {
    models: Vec<ModalModel>,
    pairs: Vec<ContactPair>,
    outputs: Vec<OutputRef>,
    maps: Vec<PointMap>,
}

/// Two or three components of one to three points (ids 10c + p); each point in at most one
/// pair (so B has full row rank), some pairs within one component; joints of 3 or 6
/// directions, axis-aligned or rotated; a few outputs; with `mapped`, a rigid map at some
/// paired points.
fn case(seed: &mut u64, mapped: bool) -> Case {
    let nc = 2 + pick(seed, 2);
    let points: Vec<Vec<u64>> = (0..nc)
        .map(|c| (0..1 + pick(seed, 3)).map(|p| (10 * c + p) as u64).collect())
        .collect();
    let models: Vec<ModalModel> = points.iter().enumerate().map(|(c, p)| component(c, p, seed)).collect();
    let mut free: Vec<PointRef> = points
        .iter()
        .enumerate()
        .flat_map(|(c, ps)| ps.iter().map(move |&point| PointRef { component: c, point }))
        .collect();
    let mut pairs = Vec::new();
    while free.len() >= 2 && (pairs.is_empty() || uniform(seed) < 0.7) {
        let a = free.remove(if pairs.is_empty() { 0 } else { pick(seed, free.len()) });
        let b = free.remove(pick(seed, free.len()));
        let ndirs = if uniform(seed) < 0.5 { 3 } else { 6 };
        let mut dirs: Vec<JointDirection> = (0..ndirs).map(|_| law(seed)).collect();
        if dirs.iter().all(|d| *d == JointDirection::Free) {
            dirs[0] = JointDirection::Rigid;
        }
        let name = format!("pair {}", pairs.len());
        let joint = if uniform(seed) < 0.5 {
            Joint::axis_aligned(&name, dirs).unwrap()
        } else {
            Joint::new(&name, rotation(seed), dirs).unwrap()
        };
        pairs.push(ContactPair { name, a, b, joint });
    }
    let maps = if mapped {
        let mut maps = Vec::new();
        for point in pairs.iter().flat_map(|p| [p.a, p.b]) {
            if uniform(seed) < 0.5 {
                let to = std::array::from_fn(|_| 0.2 * (uniform(seed) - 0.5));
                maps.push(PointMap {
                    point,
                    map: rigid_transfer([0.0; 3], to),
                });
            }
        }
        maps
    } else {
        Vec::new()
    };
    let mut outputs: Vec<OutputRef> = Vec::new();
    for _ in 0..1 + pick(seed, 4) {
        let c = pick(seed, nc);
        let dof = models[c].dofs().get(pick(seed, models[c].dofs().len()));
        if !outputs.iter().any(|o| o.dof == dof) {
            outputs.push(OutputRef { component: c, dof });
        }
    }
    Case {
        models,
        pairs,
        outputs,
        maps,
    }
}

/// Worst over lines of max |path − reference| / (|Y_OO| + |Y_c|), in units of ε / rcond, and
/// the worst of that error over its bound C ε / rcond + `extra`.
fn error_in_eps_over_rcond(
    path: &[c64],
    rcond: &[f64],
    reference: &FrfArray,
    uncoupled: &[f64],
    extra: f64,
) -> (f64, f64) {
    let no = reference.outputs().len();
    let (mut worst, mut of_bound) = (0.0f64, 0.0f64);
    for f in 0..reference.grid().len() {
        let r = reference.at(f);
        let scale = uncoupled[f] + (0..no * no).fold(0.0f64, |a, t| a.max(r[(t / no, t % no)].norm()));
        let err = (0..no * no).fold(0.0f64, |a, t| {
            a.max((path[f * no * no + t] - r[(t / no, t % no)]).norm())
        });
        worst = worst.max(err / scale * rcond[f] / f64::EPSILON);
        of_bound = of_bound.max(err / scale / (C * f64::EPSILON / rcond[f] + extra));
    }
    (worst, of_bound)
}

/// max |Y_OO| per line: the uncoupled outputs' scale (zero across components).
fn uncoupled_scale(case: &Case, ys: &[FrfArray]) -> Vec<f64> {
    (0..ys[0].grid().len())
        .map(|f| {
            let mut s = 0.0f64;
            for oi in &case.outputs {
                for oj in case.outputs.iter().filter(|o| o.component == oi.component) {
                    let y = ys[oi.component].get_by_label(f, &oi.dof, &oj.dof).unwrap();
                    s = s.max(y.norm());
                }
            }
            s
        })
        .collect()
}

/// The solves' forward-error constant: n ≤ 24 constraints, and a factor 2 for the condition
/// estimate (it can overstate 1/κ).
const C: f64 = 50.0;

/// The compression tolerance of paths 3 and 4, relative to each entry's modal sum.
const COMPRESSION: f64 = 1e-13;

/// `solve_batch` over every batch of lines, with `blocks(b)` the components' blocks of batch b:
/// the coupled outputs (row-major per line) and each line's rcond.
fn solve_batches<'a>(
    plan: &CouplingPlan,
    omegas: &[f64],
    mut ws: rcsa_core::coupling::CouplingWorkspace,
    blocks: impl Fn(usize) -> Vec<LaneBlock<'a>>,
) -> (Vec<c64>, Vec<f64>) {
    let (nl, no) = (omegas.len(), plan.output_labels().len());
    let mut out = vec![c64::new(0.0, 0.0); nl * no * no];
    let mut rcond = vec![0.0; nl];
    for (b, l0) in (0..nl).step_by(LANES).enumerate() {
        let l1 = (l0 + LANES).min(nl);
        plan.solve_batch(
            &omegas[l0..l1],
            &blocks(b),
            &mut ws,
            &mut out[l0 * no * no..l1 * no * no],
            &mut rcond[l0..l1],
        );
    }
    (out, rcond)
}

/// The kernel paths of one plan, each checked against the reference.
/// Returns the plan and whether component 0's factors were compressed below their mode count.
fn check_paths(case: &Case, grid: &FrequencyGrid, worst: &mut [f64; 8]) -> (CouplingPlan, bool) {
    let dofs: Vec<&DofSet> = case.models.iter().map(|m| m.dofs()).collect();
    let plan = CouplingPlan::with_point_maps(&dofs, &case.pairs, &case.outputs, &case.maps).unwrap();
    let ys: Vec<FrfArray> = case
        .models
        .iter()
        .map(|m| m.receptance(grid, m.dofs().as_slice()).unwrap())
        .collect();
    let refs: Vec<&FrfArray> = ys.iter().collect();
    let expected = reference::couple(&refs, &case.pairs, &case.outputs, &case.maps).unwrap();
    let scale = uncoupled_scale(case, &ys);
    let mut record = |k: usize, path: &[c64], rcond: &[f64]| {
        // Compression errors pass through the interface solve like the inputs' rounding.
        let extra = if matches!(k, 3 | 4 | 6) {
            10.0 * COMPRESSION
        } else {
            0.0
        };
        let (e, of_bound) = error_in_eps_over_rcond(path, rcond, &expected, &scale, extra);
        assert!(
            of_bound < 1.0,
            "path {k}: error {e:.1} ε/rcond, {of_bound:.2} of its bound, on the plan of pairs {}",
            plan.pair_names()
        );
        worst[k] = worst[k].max(e);
    };

    // 0. The general path on whole FRF arrays.
    let plain = plan.couple(&refs, &CouplingOptions::default()).unwrap();
    record(0, plain.receptance.data(), &plain.rcond);

    // 1 and 2. Each component gathered once (symmetric, packed where the plan sums
    // directly), with and without A.
    let lanes: Vec<LaneBlocks> = (0..ys.len()).map(|c| plan.gather_lanes(c, &ys[c]).unwrap()).collect();
    assert!(lanes.iter().all(LaneBlocks::is_symmetric));
    let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
    for (k, ws) in [(1, plan.workspace()), (2, plan.workspace().outputs_only())] {
        let (out, rcond) = solve_batches(&plan, &omegas, ws, |b| lanes.iter().map(|l| l.batch(b)).collect());
        record(k, &out, &rcond);
    }

    // 3 and 4. Component 0 synthesised lane-minor from compressed factors, full and packed
    // (every plan here requires DOFs of component 0: it is paired or has an output).
    assert!(!plan.required_dofs(0).is_empty());
    let sub = case.models[0].restricted(plan.required_dofs(0)).unwrap();
    let factors = ModalFactors::compressed(&sub, grid, COMPRESSION).unwrap();
    let mut sws = SynthesisWorkspace::default();
    factors.load_shapes(sub.shapes(), sub.residual(), &mut sws);
    let n = plan.required_dofs(0).len();
    for (k, packed) in [(3, false), (4, true)] {
        let block = if packed { n * (n + 1) / 2 } else { n * n };
        let batches = grid.len().div_ceil(LANES);
        let (mut re, mut im) = (vec![[0.0; LANES]; batches * block], vec![[0.0; LANES]; batches * block]);
        if packed {
            factors.synthesize_lanes_packed(&mut sws, 0, grid.len(), SplitLanesMut::new(&mut re, &mut im));
        } else {
            factors.synthesize_lanes(&mut sws, 0, grid.len(), SplitLanesMut::new(&mut re, &mut im));
        }
        let (out, rcond) = solve_batches(&plan, &omegas, plan.workspace(), |b| {
            let mut blocks: Vec<LaneBlock<'_>> = lanes.iter().map(|l| l.batch(b)).collect();
            blocks[0] = LaneBlock::symmetric(SplitLanes::new(&re, &im).slice(b * block..(b + 1) * block));
            blocks
        });
        record(k, &out, &rcond);
    }

    // 6. The whole-grid entry point: component 0 modal with compressed factors, the others
    // tabulated and declared symmetric, outputs only. 7: every component modal, exact factors,
    // keeping A.
    let full_factors = ModalFactors::compressed(&case.models[0], grid, COMPRESSION).unwrap();
    let mut mixed: Vec<Component<'_>> = ys.iter().map(Component::Symmetric).collect();
    mixed[0] = Component::Modal {
        model: &case.models[0],
        factors: &full_factors,
    };
    let got = plan
        .couple_components(grid, &mixed, &CouplingOptions::default())
        .unwrap();
    record(6, got.receptance.data(), &got.rcond);
    let exact: Vec<ModalFactors> = case
        .models
        .iter()
        .map(|m| ModalFactors::new(m, grid).unwrap())
        .collect();
    let modal: Vec<Component<'_>> = case
        .models
        .iter()
        .zip(&exact)
        .map(|(model, factors)| Component::Modal { model, factors })
        .collect();
    let keep_a = CouplingOptions {
        keep_a: true,
        ..CouplingOptions::default()
    };
    let got = plan.couple_components(grid, &modal, &keep_a).unwrap();
    record(7, got.receptance.data(), &got.rcond);
    let a = got.a.expect("A kept");
    let with_a = plan.couple(&refs, &keep_a).unwrap().a.expect("A kept");
    let scale_a = with_a.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    let rcond_min = got.rcond.iter().copied().fold(1.0, f64::min);
    let diff_a = a.iter().zip(&with_a).fold(0.0f64, |m, (x, y)| m.max((x - y).norm()));
    assert!(
        diff_a <= C * f64::EPSILON / rcond_min * scale_a,
        "A from modal components differs from A of tabulated ones by {diff_a:.2e} of {scale_a:.2e}"
    );

    // 5. Measured-like receptances: not symmetric, through the general path only.
    let mut seed = 99;
    let skewed: Vec<FrfArray> = ys
        .iter()
        .map(|y| {
            let mut y = y.clone();
            for v in y.data_mut() {
                *v *= c64::new(
                    1.0 + 0.05 * (uniform(&mut seed) - 0.5),
                    0.05 * (uniform(&mut seed) - 0.5),
                );
            }
            y
        })
        .collect();
    let skewed_refs: Vec<&FrfArray> = skewed.iter().collect();
    let expected_skewed = reference::couple(&skewed_refs, &case.pairs, &case.outputs, &case.maps).unwrap();
    let got = plan.couple(&skewed_refs, &CouplingOptions::default()).unwrap();
    let (e, of_bound) = error_in_eps_over_rcond(
        got.receptance.data(),
        &got.rcond,
        &expected_skewed,
        &uncoupled_scale(case, &skewed),
        0.0,
    );
    assert!(of_bound < 1.0, "non-symmetric receptances: error {e:.1} ε/rcond");
    worst[5] = worst[5].max(e);
    // Factors of other modes, or of another grid, are refused.
    let mut wrong = modal.clone();
    wrong[0] = Component::Modal {
        model: &case.models[0],
        factors: &exact[1],
    };
    assert!(plan.couple_components(grid, &wrong, &keep_a).is_err());
    let other = FrequencyGrid::linear(10.0, 3000.0, grid.len()).unwrap();
    assert!(plan.couple_components(&other, &modal, &keep_a).is_err());
    let compressed = factors.rank() < factors.nmodes();
    (plan, compressed)
}

#[test]
fn every_kernel_path_equals_the_dense_reference() {
    let mut seed = 2026;
    // 45 lines: five full batches and a partial one.
    let grid = FrequencyGrid::linear(10.0, 3500.0, 45).unwrap();
    let mut worst = [0.0f64; 8];
    let (mut direct, mut through_by, mut mapped, mut compressed) = (0, 0, 0, 0);
    for k in 0..60 {
        let c = case(&mut seed, k % 3 == 2);
        let (plan, low_rank) = check_paths(&c, &grid, &mut worst);
        compressed += usize::from(low_rank);
        if plan.sums_directly() {
            direct += 1;
        } else {
            through_by += 1;
        }
        mapped += usize::from(!c.maps.is_empty());
    }
    eprintln!(
        "worst error in ε/rcond: general {:.1}, gathered {:.1}, L D Lᵀ {:.1}, compressed {:.1}, packed {:.1}, \
         non-symmetric {:.1}, modal and symmetric components {:.1}, modal keeping A {:.1}; plans summing directly \
         {direct}, through B Y {through_by}, with maps {mapped}, compressed {compressed}",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5], worst[6], worst[7]
    );
    // Both ways of forming Z, mapped points and low-rank factors are exercised.
    assert!(
        direct >= 10 && through_by >= 10 && mapped >= 10 && compressed >= 10,
        "{direct} / {through_by} / {mapped} / {compressed}"
    );
}

#[test]
fn synthesis_kernels_equal_the_mode_by_mode_sum() {
    let mut seed = 7;
    let grid = FrequencyGrid::linear(1.0, 2500.0, 61).unwrap();
    for c in 0..6 {
        let m = component(c, &[1, 2], &mut seed);
        let expected = reference::synthesize(&m, &grid);
        let got = m.receptance(&grid, m.dofs().as_slice()).unwrap();
        // Each entry is a sum of nm terms of either sign: its rounding is bounded by
        // nm ε Σ_r |φ_ir φ_jr h_r| on both sides, which the line's largest entry times the
        // modes' count bounds here within a factor 10.
        for f in 0..grid.len() {
            let (y, r) = (got.at(f), expected.at(f));
            let n = y.nrows();
            let scale = (0..n * n).fold(0.0f64, |a, t| a.max(r[(t / n, t % n)].norm()));
            for t in 0..n * n {
                let d = (y[(t / n, t % n)] - r[(t / n, t % n)]).norm();
                assert!(
                    d <= 10.0 * m.nmodes() as f64 * f64::EPSILON * scale,
                    "component {c} line {f} entry {t}: {d:.2e} of {scale:.2e}"
                );
            }
        }
    }
}
