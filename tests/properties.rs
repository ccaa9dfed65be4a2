//! Property tests of FBS against direct assembly of random toy models (issue 2, §4).
//!
//! `PROPTEST_CASES` sets the case count per property (default 96 keeps the suite to well under
//! a minute on 2 cores in release mode). Tolerances are relative to the largest entry of the
//! reference matrix at each frequency line.

mod common;

use common::*;
use proptest::prelude::*;
use rcsa::core::*;

/// 96 cases per property by default; `PROPTEST_CASES` raises it. The RNG seed is fixed so CI
/// is reproducible; `PROPTEST_RNG_SEED` explores other cases.
fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(96);
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed_2026);
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

fn fractions() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(0.0f64..1.0, 3..7)
}

/// Accuracy floor of the direct reference. A part with rigid-body modes has K with a null space
/// only up to round-off, ε·λ_max, which the reference sees as spurious stiffness: relative to the
/// rigid-body response it is ε·λ_max/ω² (FBS uses exact zeros). 10× covers assembly sums.
fn reference_floor(sys: &ToySystem, grid: &FrequencyGrid) -> f64 {
    let w0 = grid.omega(0);
    sys.modal
        .iter()
        .filter(|m| m.rigid_mode_count() > 0)
        .map(|m| 10.0 * f64::EPSILON * m.omega().iter().fold(0.0f64, |a, &w| a.max(w * w)) / (w0 * w0))
        .fold(0.0, f64::max)
}

/// Replaces every non-free joint law of the system.
fn with_laws(sys: &ToySystem, law: impl Fn(JointDirection) -> JointDirection) -> ToySystem {
    let mut s = sys.clone();
    for j in &mut s.joints {
        let dirs = j
            .joint
            .directions()
            .iter()
            .map(|&d| if d == JointDirection::Free { d } else { law(d) })
            .collect();
        j.joint = Joint::new(&j.name, *j.joint.frame(), dirs).unwrap();
    }
    s
}

proptest! {
    #![proptest_config(config())]

    /// Property 1: the coupled receptance is complex symmetric (reciprocity), ≤ 1e-10.
    #[test]
    fn coupled_receptance_is_reciprocal(sys in toy_system(), fr in fractions()) {
        let grid = lines_for(&sys, &fr);
        let c = fbs(&sys, &full_modes(&sys), false, &grid).receptance;
        for f in 0..grid.len() {
            let y = c.at(f);
            let scale = y.col_iter().flat_map(|col| col.iter().map(|z| z.norm()).collect::<Vec<_>>()).fold(0.0, f64::max);
            for i in 0..y.nrows() {
                for j in 0..i {
                    let asym = (y[(i, j)] - y[(j, i)]).norm() / scale;
                    prop_assert!(asym <= 1e-10, "line {f} ({i},{j}): {asym:e}");
                }
            }
        }
    }

    /// Property 2: with the full modal basis FBS equals direct assembly, ≤ 1e-8.
    #[test]
    fn full_basis_fbs_equals_direct_assembly(sys in toy_system(), fr in fractions()) {
        let grid = lines_for(&sys, &fr);
        let coupled = fbs(&sys, &full_modes(&sys), false, &grid);
        let reference = direct(&sys, &grid);
        let err = rel_error(&coupled.receptance, &reference);
        let tol = 1e-8 + reference_floor(&sys, &grid);
        prop_assert!(err <= tol, "relative error {err:e} (tolerance {tol:e})");
    }

    /// Property 3: the error never grows as modes are added, reaches ≤ 1e-8 at the full basis,
    /// and residual flexibility lowers it at a given truncation. Lines lie below half the lowest
    /// dropped mode and the lowest coupled resonance, where dropped modes act quasi-statically (what
    /// the residual corrects) and no resonance of a truncated model can move across a line.
    #[test]
    fn truncation_error_converges(sys in toy_system(), fr in fractions()) {
        let full = full_modes(&sys);
        let steps = [0.5, 0.75, 1.0];
        let counts: Vec<Vec<usize>> =
            steps.iter().map(|s| full.iter().map(|&n| ((n as f64 * s).ceil() as usize).max(1)).collect()).collect();
        let lowest_dropped = (0..sys.modal.len())
            .filter(|&p| counts[0][p] < full[p])
            .map(|p| sys.modal[p].omega()[counts[0][p]])
            .fold(f64::INFINITY, f64::min) / (2.0 * std::f64::consts::PI);
        let limit = 0.5 * lowest_dropped.min(lowest_coupled_hz(&sys));
        let mut hz: Vec<f64> = fr.iter().map(|t| limit * (0.25 + 0.75 * t)).collect();
        hz.sort_by(f64::total_cmp);
        hz.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * *b);
        let grid = FrequencyGrid::from_hz(hz).unwrap();
        let reference = direct(&sys, &grid);
        // A truncated basis may keep no mode that moves a rigidly joined direction (a spring–mass
        // chain's shapes separate by direction): its interface system is then singular, and
        // rcsa says so. That truncation has no error to compare. With flexible joints alone Z
        // has the joints' compliance and must couple, as the full basis always must.
        let truncated: Vec<rcsa::core::Result<CoupledFrf>> = counts[..2].iter().map(|c| try_fbs(&sys, c, false, &grid)).collect();
        if truncated.iter().any(|r| matches!(r, Err(CoreError::SingularInterface { .. }))) {
            let rigid = sys.joints.iter().any(|j| j.joint.directions().contains(&JointDirection::Rigid));
            prop_assert!(rigid, "a truncated basis with flexible joints only is singular: {:?}", truncated.iter().find_map(|r| r.as_ref().err()));
            prop_assume!(false, "a truncated basis cannot move a rigid interface direction");
        }
        let mut runs: Vec<CoupledFrf> = Vec::new();
        for r in truncated {
            runs.push(r.map_err(|e| TestCaseError::fail(e.to_string()))?);
        }
        runs.push(fbs(&sys, &counts[2], false, &grid));
        let errs: Vec<f64> = runs.iter().map(|r| rel_error(&r.receptance, &reference)).collect();
        // Undamped, the dropped modes' error is positive semi-definite below their resonances and
        // coupling is monotone in the Loewner order, so the error cannot grow. Damping tilts each
        // dropped term by its phase angle φ_r (tan φ_r = 2ζ_r r/(1 − r²), r = ω/ω_r): that bounds
        // the slack. 1e-12 absolute: once both errors are at round-off their order is noise.
        let top = grid.hz()[grid.len() - 1] * 2.0 * std::f64::consts::PI;
        let tilt = sys.modal.iter().flat_map(|m| (0..m.nmodes()).filter(|&r| m.omega()[r] > 0.0).map(move |r| {
            let x = top / m.omega()[r];
            2.0 * m.zeta()[r] * x / (1.0 - x * x).max(1e-3)
        })).fold(0.0f64, f64::max);
        for w in errs.windows(2) {
            prop_assert!(w[1] <= w[0] * (1.0 + 2.0 * tilt) + 1e-12, "errors {errs:?}, tilt {tilt:e}");
        }
        let tol = 1e-8 + reference_floor(&sys, &grid);
        prop_assert!(errs[2] <= tol, "full basis error {:e} (tolerance {tol:e})", errs[2]);
        let with_res = rel_error(&fbs(&sys, &counts[0], true, &grid).receptance, &reference);
        prop_assert!(with_res <= errs[0] || errs[0] <= 1e-10, "residual {with_res:e} vs plain {:e}", errs[0]);
    }

    /// Property 4: virtual-point projection reproduces rigid patch motion exactly.
    #[test]
    fn virtual_point_recovers_rigid_motion(
        pts in proptest::collection::vec(proptest::array::uniform3(-0.2f64..0.2), 3..12),
        centre in proptest::array::uniform3(-0.1f64..0.1),
        q in proptest::array::uniform6(-1e-3f64..1e-3),
        weights in proptest::collection::vec(0.1f64..10.0, 12),
    ) {
        let nodes: Vec<(u64, [f64; 3])> = pts.iter().enumerate().map(|(i, &x)| (i as u64, x)).collect();
        let vp = match VirtualPoint::new("p", 99, centre, PointKind::Rigid, &nodes, Some(&weights[..nodes.len()])) {
            Ok(vp) => vp,
            Err(CoreError::RankDeficientPatch { .. }) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        };
        let t = vp.transform();
        let mut u = vec![0.0; 3 * nodes.len()];
        for (p, (_, x)) in nodes.iter().enumerate() {
            let r = rcsa::core::vpt::rigid_body_rows([x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]]);
            for a in 0..3 {
                u[3 * p + a] = (0..6).map(|b| r[a][b] * q[b]).sum();
            }
        }
        let scale = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..6 {
            let qi: f64 = (0..u.len()).map(|j| t[(i, j)] * u[j]).sum();
            // Round-off grows with the patch's condition (thin or clustered patches): 1e-9 of the
            // motion is still far below any physical effect.
            prop_assert!((qi - q[i]).abs() <= 1e-9 * scale, "dof {i}: {qi} vs {}", q[i]);
        }
    }

    /// Property 4, channel form: random subsets of each node's translations, along random
    /// directions (uniaxial sensors, turned bodies), recover a rigid motion as exactly as node
    /// patches do, whenever together they observe it.
    #[test]
    fn channel_patch_recovers_rigid_motion(
        pts in proptest::collection::vec(proptest::array::uniform3(-0.2f64..0.2), 2..10),
        dirs in proptest::collection::vec(proptest::array::uniform3(-1.0f64..1.0), 30),
        keep in proptest::collection::vec(proptest::bool::weighted(0.6), 30),
        centre in proptest::array::uniform3(-0.1f64..0.1),
        q in proptest::array::uniform6(-1e-3f64..1e-3),
        rigid in proptest::bool::ANY,
    ) {
        let mut channels = Vec::new();
        for (p, &x) in pts.iter().enumerate() {
            for (a, dir) in Direction::TRANSLATIONS.iter().enumerate() {
                let d = dirs[3 * p + a];
                // Near-zero directions are a different (rejected) input, tested elsewhere.
                if keep[3 * p + a] && d.iter().map(|v| v * v).sum::<f64>() > 1e-2 {
                    channels.push(Channel { dof: Dof::new(p as u64, *dir), position: x, direction: d });
                }
            }
        }
        prop_assume!(!channels.is_empty());
        let kind = if rigid { PointKind::Rigid } else { PointKind::Translational };
        let vp = match VirtualPoint::from_channels("p", 99, centre, kind, &channels, None) {
            Ok(vp) => vp,
            Err(CoreError::RankDeficientPatch { .. }) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        };
        // A translational point fits the patch's mean translation: exact only for translations.
        let q = if rigid { q } else { [q[0], q[1], q[2], 0.0, 0.0, 0.0] };
        let t = vp.transform();
        let u: Vec<f64> = channels
            .iter()
            .map(|ch| {
                let x = ch.position;
                let r = rcsa::core::vpt::rigid_body_rows([x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]]);
                let n = ch.direction.iter().map(|v| v * v).sum::<f64>().sqrt();
                (0..3).map(|a| ch.direction[a] / n * (0..6).map(|b| r[a][b] * q[b]).sum::<f64>()).sum()
            })
            .collect();
        let scale = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..kind.ndofs() {
            let qi: f64 = (0..u.len()).map(|j| t[(i, j)] * u[j]).sum();
            // As for node patches: round-off grows with the patch's condition.
            prop_assert!((qi - q[i]).abs() <= 1e-9 * scale, "dof {i}: {qi} vs {}", q[i]);
        }
    }

    /// Property 5: passivity — Im of every driving-point receptance ≤ 0 with positive damping.
    #[test]
    fn driving_points_are_passive(sys in toy_system(), fr in fractions()) {
        let grid = lines_for(&sys, &fr);
        let c = fbs(&sys, &full_modes(&sys), false, &grid).receptance;
        for f in 0..grid.len() {
            for i in 0..c.outputs().len() {
                let y = c.get(f, i, i);
                prop_assert!(y.im <= 1e-10 * y.norm(), "line {f} output {i}: {y}");
            }
        }
    }

    /// Property 6: a zero-stiffness joint leaves the components uncoupled, and a very stiff
    /// joint converges to the rigid result.
    #[test]
    fn joint_stiffness_limits(sys in toy_system(), fr in fractions()) {
        let grid = lines_for(&sys, &fr);
        let full = full_modes(&sys);
        let free = with_laws(&sys, |_| JointDirection::Free);
        let uncoupled = fbs(&free, &full, false, &grid).receptance;
        for (k, &(p, dof)) in sys.outputs.iter().enumerate() {
            let own = sys.modal[p].receptance(&grid, &[dof]).unwrap();
            for f in 0..grid.len() {
                let (a, b) = (uncoupled.get(f, k, k), own.get(f, 0, 0));
                prop_assert!((a - b).norm() <= 1e-12 * b.norm(), "output {k}: {a} vs {b}");
                for l in 0..sys.outputs.len() {
                    if sys.outputs[l].0 != p {
                        prop_assert!(uncoupled.get(f, k, l).norm() == 0.0);
                    }
                }
            }
        }
        let rigid = fbs(&with_laws(&sys, |_| JointDirection::Rigid), &full, false, &grid).receptance;
        let stiff = |k: f64| fbs(&with_laws(&sys, |_| JointDirection::flexible(k, 0.0)), &full, false, &grid).receptance;
        // The penalty error is O(1/k): a thousandfold stiffer joint must cut it about a
        // thousandfold (1e-2 leaves room for the next term), down to round-off.
        let (e12, e15) = (rel_error(&stiff(1e12), &rigid), rel_error(&stiff(1e15), &rigid));
        prop_assert!(e15 <= 1e-2 * e12 + 1e-9, "k=1e12: {e12:e}, k=1e15: {e15:e}");
    }

    /// Property 7: coupling in two stages equals coupling in one (≤ 1e-9).
    #[test]
    fn two_stage_equals_one_stage(
        sys in toy_system().prop_filter("needs two pairs", |s| s.joints.len() >= 2),
        fr in fractions(),
        split in 0usize..4,
    ) {
        let grid = lines_for(&sys, &fr);
        let full = full_modes(&sys);
        let one = fbs(&sys, &full, false, &grid).receptance;
        let (frfs, pairs) = component_frfs(&sys, &full, false, &grid);
        let split = 1 + split % (pairs.len() - 1);
        let (first, second) = pairs.split_at(split);
        // Stage 1 keeps the outputs and every DOF the stage-2 pairs need.
        let mut keep: Vec<OutputRef> = sys.outputs.iter().map(|&(c, dof)| OutputRef { component: c, dof }).collect();
        for p in second {
            for side in [p.a, p.b] {
                for &d in &Direction::ALL[..p.joint.ndofs()] {
                    let o = OutputRef { component: side.component, dof: Dof::new(side.point, d) };
                    if !keep.contains(&o) {
                        keep.push(o);
                    }
                }
            }
        }
        let sets: Vec<&DofSet> = frfs.iter().map(|f| f.outputs()).collect();
        let plan1 = CouplingPlan::new(&sets, first, &keep).unwrap();
        let refs: Vec<&FrfArray> = frfs.iter().collect();
        let stage1 = plan1.couple(&refs, &CouplingOptions::default()).unwrap().receptance;
        let second: Vec<ContactPair> = second
            .iter()
            .map(|p| ContactPair { a: PointRef { component: 0, ..p.a }, b: PointRef { component: 0, ..p.b }, ..p.clone() })
            .collect();
        let outs: Vec<OutputRef> = sys.outputs.iter().map(|&(_, dof)| OutputRef { component: 0, dof }).collect();
        let plan2 = CouplingPlan::new(&[stage1.outputs()], &second, &outs).unwrap();
        let two = plan2.couple(&[&stage1], &CouplingOptions::default()).unwrap().receptance;
        let err = rel_error(&two, &one);
        prop_assert!(err <= 1e-9, "two-stage vs one-stage {err:e}");
    }

    /// Property 8: the per-position fast path (every component synthesised lane-minor from
    /// modal factors compressed to 1e-15, coupled batch by batch with `solve_batch`) equals the
    /// plain path (exact synthesis, `couple`) to ≤ 1e-9, with residual flexibility, whether the
    /// blocks are packed upper triangles or full, whether the kernel is told that full
    /// blocks are symmetric (half of Z formed) or not, and with or without A (outputs from
    /// Z = L D Lᵀ's forward sweep).
    #[test]
    fn lane_path_equals_plain_path(sys in toy_system(), fr in fractions(), truncate in 0usize..3) {
        let grid = lines_for(&sys, &fr);
        // Few lines: the factors' rank is at most 2 · lines, so compression is active whenever
        // a part has more modes than that.
        let modes: Vec<usize> = full_modes(&sys).iter().map(|&m| m - truncate.min(m.saturating_sub(1))).collect();
        let residual = truncate > 0;
        let plain = fbs(&sys, &modes, residual, &grid).receptance;
        let (models, pairs) = component_models(&sys, &modes, residual);
        let sets: Vec<&DofSet> = models.iter().map(|m| m.dofs()).collect();
        let outputs: Vec<OutputRef> = sys.outputs.iter().map(|&(c, dof)| OutputRef { component: c, dof }).collect();
        let plan = CouplingPlan::new(&sets, &pairs, &outputs).unwrap();
        let lanes = batch_lu::LANES;
        let nb = grid.len().div_ceil(lanes);
        // Each component's receptances on every line, lane-minor, from compressed factors. At
        // 1e-15 the compression still cuts the rank of most parts (195 of 282 in the default
        // run: the factors on 3–6 lines have rank ≤ 2 · lines) while its error stays at
        // round-off, so the property checks the lane path's algebra. The compression's own bound
        // is `synthesis.rs::compression_meets_its_bound…`'s: at 1e-12 each factor is kept to
        // 1e-12 of its peak, which on a line far below a lightly damped peak, times κ(Z), gave
        // 4.5e-8 here (PROPTEST_CASES=300).
        let mut buffers = Vec::new();
        for (c, model) in models.iter().enumerate() {
            let sub = model.restricted(plan.required_dofs(c)).unwrap();
            let factors = ModalFactors::compressed(&sub, &grid, 1e-15).unwrap();
            let mut ws = SynthesisWorkspace::default();
            factors.load_shapes(sub.shapes(), sub.residual(), &mut ws);
            let n = sub.dofs().len();
            let (n2, upper) = (n * n, n * (n + 1) / 2);
            let mut re = vec![[0.0; batch_lu::LANES]; nb * n2];
            let mut im = re.clone();
            factors.synthesize_lanes(&mut ws, 0, grid.len(), SplitLanesMut::new(&mut re, &mut im));
            let (mut pre, mut pim) = (vec![[0.0; batch_lu::LANES]; nb * upper], vec![[0.0; batch_lu::LANES]; nb * upper]);
            factors.synthesize_lanes_packed(&mut ws, 0, grid.len(), SplitLanesMut::new(&mut pre, &mut pim));
            buffers.push(((re, im, n2), (pre, pim, upper)));
        }
        let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
        let no = plan.output_labels().len();
        // Synthesised blocks are symmetric: the kernel's half-Z path on packed and on full
        // blocks, and its full path.
        for (packed, symmetric, outputs_only) in [(true, true, false), (true, true, true), (false, true, true), (false, false, false), (false, false, true)] {
            let mut fast = FrfArray::zeros(grid.clone(), plan.output_labels().clone(), plan.output_labels().clone());
            let mut rcond = vec![0.0; grid.len()];
            let mut cws = if outputs_only { plan.workspace().outputs_only() } else { plan.workspace() };
            for b in 0..nb {
                let (f0, nl) = (b * lanes, lanes.min(grid.len() - b * lanes));
                let blocks: Vec<LaneBlock<'_>> = buffers
                    .iter()
                    .map(|(full, upper)| {
                        let (re, im, n2) = if packed { upper } else { full };
                        if symmetric {
                            LaneBlock::symmetric(SplitLanes::new(re, im).slice(b * n2..(b + 1) * n2))
                        } else {
                            LaneBlock::general(SplitLanes::new(re, im).slice(b * n2..(b + 1) * n2))
                        }
                    })
                    .collect();
                plan.solve_batch(&omegas[f0..f0 + nl], &blocks, &mut cws, &mut fast.data_mut()[f0 * no * no..(f0 + nl) * no * no], &mut rcond[f0..f0 + nl]);
            }
            for f in 0..grid.len() {
                let err = line_error(&fast, &plain, f);
                prop_assert!(
                    err <= 1e-9,
                    "lane path (packed: {packed}, symmetric: {symmetric}, outputs only: {outputs_only}) vs plain path \
                     {err:e} at line {f} (rcond {:e})",
                    rcond[f]
                );
            }
        }
    }
}
