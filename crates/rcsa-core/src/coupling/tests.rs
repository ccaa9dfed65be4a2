use super::*;
use crate::grid::FrequencyGrid;
use faer::Mat;

/// Deterministic values in [-1, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// Both ways of forming Z and the right-hand sides, on one plan: the direct term sums and
/// B Y, for non-symmetric blocks (so no symmetry is silently assumed).
fn both_paths_agree(plan: &CouplingPlan) {
    let mut through_by = plan.clone();
    through_by.direct = None;
    let mut direct = plan.clone();
    direct.direct = direct_terms(&plan.rows, &plan.required, &plan.outputs_local);
    assert!(direct.direct.is_some());
    let mut seed = 3;
    let omegas: Vec<f64> = (0..5).map(|l| 100.0 + 40.0 * l as f64).collect();
    let blocks: Vec<Mat<c64>> = (0..omegas.len() * plan.required.len())
        .map(|k| {
            let n = plan.required[k % plan.required.len()].len();
            Mat::from_fn(n, n, |i, j| {
                let d = if i == j { 2e-6 } else { 0.0 };
                c64::new(d + 1e-7 * lcg(&mut seed), 1e-7 * lcg(&mut seed))
            })
        })
        .collect();
    let views: Vec<MatRef<'_, c64>> = blocks.iter().map(|b| b.as_ref()).collect();
    let no = plan.outputs.len();
    let mut results = Vec::new();
    for p in [&direct, &through_by] {
        let mut ws = p.workspace();
        let mut out = vec![c64::new(0.0, 0.0); omegas.len() * no * no];
        let mut rc = vec![0.0; omegas.len()];
        p.solve_lines(&omegas, &views, &mut ws, &mut out, &mut rc);
        results.push((out, rc));
    }
    let scale = results[1].0.iter().fold(0.0f64, |a, v| a.max(v.norm()));
    for (x, y) in results[0].0.iter().zip(&results[1].0) {
        assert!((x - y).norm() <= 1e-13 * scale, "{x} vs {y}");
    }
    for (x, y) in results[0].1.iter().zip(&results[1].1) {
        assert!((x - y).abs() <= 1e-10 * y, "rcond {x} vs {y}");
    }
}

fn pair(name: &str, a: u64, b: u64, joint: Joint) -> ContactPair {
    ContactPair {
        name: name.into(),
        a: PointRef { component: 0, point: a },
        b: PointRef { component: 1, point: b },
        joint,
    }
}

#[test]
fn direct_sums_equal_forming_b_y() {
    let k = JointDirection::flexible(1e7, 30.0);
    let dofs0 = DofSet::of_points(&[1, 10, 11], &Direction::ALL, "a").unwrap();
    let dofs1 = DofSet::of_points(&[20, 21], &Direction::ALL, "b").unwrap();
    let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let (c, s) = (0.6, 0.8);
    let pairs = vec![
        pair(
            "straight",
            10,
            20,
            Joint::axis_aligned("j", vec![k, k, JointDirection::Free, k, k, k]).unwrap(),
        ),
        pair(
            "rotated",
            11,
            21,
            Joint::new("r", [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]], vec![k; 6]).unwrap(),
        ),
    ];
    let plan = CouplingPlan::new(&[&dofs0, &dofs1], &pairs, &outputs).unwrap();
    assert!(
        plan.direct.is_some(),
        "axis-aligned and 2-entry rows take the direct sums"
    );
    both_paths_agree(&plan);
    // A point seen through a full 6 × 6 map: every gap row touches six DOFs of it.
    let map = crate::rigid_transfer([0.0; 3], [0.1, -0.2, 0.3]);
    let mapped = CouplingPlan::with_point_maps(
        &[&dofs0, &dofs1],
        &pairs,
        &outputs,
        &[PointMap {
            point: PointRef {
                component: 1,
                point: 20,
            },
            map,
        }],
    )
    .unwrap();
    both_paths_agree(&mapped);
}

/// Five components (past the on-stack block list): `couple`, which gathers per batch,
/// equals `solve_batch` on blocks gathered once.
#[test]
fn many_components_couple_like_pre_gathered_batches() {
    let grid = crate::FrequencyGrid::linear(10.0, 500.0, 13).unwrap();
    let k = JointDirection::flexible(2e6, 15.0);
    let joint = Joint::axis_aligned("j", vec![k, k, k]).unwrap();
    let mut seed = 9;
    let frfs: Vec<FrfArray> = (0..5u64)
        .map(|c| {
            let dofs = DofSet::of_points(&[10 * c + 1, 10 * c + 2], &Direction::TRANSLATIONS, "c").unwrap();
            let mut y = FrfArray::zeros(grid.clone(), dofs.clone(), dofs);
            let base = Mat::from_fn(6, 6, |_, _| 1e-7 * lcg(&mut seed));
            for f in 0..grid.len() {
                for i in 0..6 {
                    for j in 0..6 {
                        let d = if i == j { 1e-6 } else { 0.0 };
                        y.at_mut(f)[(i, j)] = c64::new(d + base[(i, j)] + base[(j, i)], 1e-8 * (f as f64 + 1.0));
                    }
                }
            }
            y
        })
        .collect();
    let pairs: Vec<ContactPair> = (0..4u64)
        .map(|c| ContactPair {
            name: format!("p{c}"),
            a: PointRef {
                component: c as usize,
                point: 10 * c + 2,
            },
            b: PointRef {
                component: c as usize + 1,
                point: 10 * (c + 1) + 1,
            },
            joint: joint.clone(),
        })
        .collect();
    let outputs = vec![
        OutputRef {
            component: 0,
            dof: Dof::new(1, Direction::Ux),
        },
        OutputRef {
            component: 4,
            dof: Dof::new(42, Direction::Uz),
        },
        // A coupled DOF as well: its block index is not on the first row.
        OutputRef {
            component: 4,
            dof: Dof::new(41, Direction::Uy),
        },
    ];
    let sets: Vec<&DofSet> = frfs.iter().map(|f| f.outputs()).collect();
    let plan = CouplingPlan::new(&sets, &pairs, &outputs).unwrap();
    let refs: Vec<&FrfArray> = frfs.iter().collect();
    let coupled = plan.couple(&refs, &CouplingOptions::default()).unwrap();
    let omegas: Vec<f64> = (0..grid.len()).map(|f| grid.omega(f)).collect();
    let run = |plan: &CouplingPlan, lanes: &[LaneBlocks]| {
        let mut ws = plan.workspace();
        let mut out = vec![c64::new(0.0, 0.0); grid.len() * 9];
        let mut rc = vec![0.0; grid.len()];
        for f0 in (0..grid.len()).step_by(LANES) {
            let nl = LANES.min(grid.len() - f0);
            let blocks: Vec<LaneBlock<'_>> = lanes.iter().map(|l| l.batch(f0 / LANES)).collect();
            plan.solve_batch(
                &omegas[f0..f0 + nl],
                &blocks,
                &mut ws,
                &mut out[f0 * 9..(f0 + nl) * 9],
                &mut rc[f0..f0 + nl],
            );
        }
        (out, rc)
    };
    let close = |(out, rc): (Vec<c64>, Vec<f64>), coupled: &CoupledFrf| {
        // Half of Z is formed and mirrored, so the other half's terms are summed in another
        // order: equal to rounding (Z's entries are sums of two to four terms).
        let scale = coupled.receptance.data().iter().map(|v| v.norm()).fold(0.0, f64::max);
        for (a, b) in out.iter().zip(coupled.receptance.data()) {
            assert!((a - b).norm() <= 1e-13 * scale, "{a} vs {b}");
        }
        for (a, b) in rc.iter().zip(&coupled.rcond) {
            assert!((a - b).abs() <= 1e-10 * b, "rcond {a} vs {b}");
        }
    };
    // Symmetric FRFs: packed blocks, half of Z.
    let lanes: Vec<LaneBlocks> = (0..5).map(|c| plan.gather_lanes(c, &frfs[c]).unwrap()).collect();
    assert!(
        lanes.iter().all(LaneBlocks::is_symmetric),
        "symmetric FRFs give symmetric blocks"
    );
    assert_eq!(lanes[1].batch(0).re.len(), 21, "6 DOFs packed");
    close(run(&plan, &lanes), &coupled);
    // The same packed blocks on a plan that forms B Y: unpacked per batch.
    let mut through_by = plan.clone();
    through_by.direct = None;
    close(run(&through_by, &lanes), &coupled);
    // One entry off its mirror on one line: that component's blocks are full and not
    // symmetric, so Z is formed whole, with the per-line path's operations exactly.
    let mut skewed = frfs.clone();
    skewed[2].at_mut(5)[(0, 3)] += c64::new(1e-15, 0.0);
    let lanes: Vec<LaneBlocks> = (0..5).map(|c| plan.gather_lanes(c, &skewed[c]).unwrap()).collect();
    assert!(!lanes[2].is_symmetric() && lanes[1].is_symmetric());
    let refs: Vec<&FrfArray> = skewed.iter().collect();
    let coupled = plan.couple(&refs, &CouplingOptions::default()).unwrap();
    let (out, rc) = run(&plan, &lanes);
    assert_eq!(coupled.receptance.data(), &out[..]);
    assert_eq!(coupled.rcond, rc);
}

#[test]
fn packed_index_counts_the_upper_triangle_row_by_row() {
    for n in 0..7 {
        let mut next = 0;
        for i in 0..n {
            for j in i..n {
                assert_eq!(packed_index(n, i, j), next, "({i}, {j}) of {n}");
                next += 1;
            }
        }
        assert_eq!(next, n * (n + 1) / 2);
    }
}

#[test]
fn lane_compliance_is_the_scalar_compliance() {
    let omegas = [0.0, 3.0, 125.6, 1.2e4, 9.9e4];
    for law in [
        JointDirection::with_damping_ratio(187e6, 0.1, 1.0),
        JointDirection::Flexible {
            stiffness: 2.5e3,
            damping: 0.0,
        },
        JointDirection::Rigid,
    ] {
        let (mut zr, mut zi) = ([1.5; LANES], [-0.25; LANES]);
        add_compliance_lanes(law, &omegas, &mut zr, &mut zi);
        for (l, &omega) in omegas.iter().enumerate() {
            let k = law.compliance(omega).unwrap();
            assert_eq!((zr[l], zi[l]), (1.5 + k.re, -0.25 + k.im), "{law:?} at {omega}");
        }
    }
}

/// Lane-minor symmetric blocks of one pair's components, line by line: random,
/// diagonally dominant, with Z's first diagonal entry cancelled to 1e-12 of its scale in
/// the lanes of `cancel` (which then exchange rows in factoring).
fn near_singular_lanes(
    plan: &CouplingPlan,
    law: JointDirection,
    omegas: &[f64],
    cancel: &[usize],
) -> Vec<(Vec<Lanes>, Vec<Lanes>)> {
    let mut seed = 17;
    let mut blocks: Vec<(Vec<Lanes>, Vec<Lanes>)> = plan
        .required
        .iter()
        .map(|req| {
            let n = req.len();
            let (mut re, mut im) = (vec![ZERO; n * n], vec![ZERO; n * n]);
            for i in 0..n {
                for j in i..n {
                    for l in 0..LANES {
                        let d = if i == j { 2e-6 } else { 0.0 };
                        let (r, m) = (d + 3e-7 * lcg(&mut seed), 1e-7 * lcg(&mut seed));
                        (re[i * n + j][l], im[i * n + j][l]) = (r, m);
                        (re[j * n + i][l], im[j * n + i][l]) = (r, m);
                    }
                }
            }
            (re, im)
        })
        .collect();
    // Z_00 = Y0(a, a) + Y1(b, b) + compliance for the first gap row's ends a and b.
    let (a, b) = (&plan.rows[0][0], &plan.rows[0][1]);
    let (na, nb) = (plan.required[a.component].len(), plan.required[b.component].len());
    for &l in cancel {
        let k = law.compliance(omegas[l]).unwrap();
        let ya = &blocks[a.component];
        let (yr, yi) = (ya.0[a.local * na + a.local][l], ya.1[a.local * na + a.local][l]);
        let yb = &mut blocks[b.component];
        yb.0[b.local * nb + b.local][l] = -(yr + k.re) + 2e-18;
        yb.1[b.local * nb + b.local][l] = -(yi + k.im) + 1e-18;
    }
    blocks
}

#[test]
fn outputs_without_a_agree_with_a_and_select_per_lane() {
    let law = JointDirection::flexible(1e7, 30.0);
    let dofs0 = DofSet::of_points(&[1, 10], &Direction::ALL, "a").unwrap();
    let dofs1 = DofSet::of_points(&[20], &Direction::ALL, "b").unwrap();
    let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let pairs = vec![pair("p", 10, 20, Joint::axis_aligned("j", vec![law; 6]).unwrap())];
    let plan = CouplingPlan::new(&[&dofs0, &dofs1], &pairs, &outputs).unwrap();
    assert!(
        plan.direct.is_some(),
        "the symmetric factorisation needs the direct sums"
    );
    let omegas: Vec<f64> = (0..LANES).map(|l| 200.0 + 35.0 * l as f64).collect();
    let cancel = [2, 5];
    let blocks = near_singular_lanes(&plan, law, &omegas, &cancel);
    let no = outputs.len();
    let solve = |ws: &mut CouplingWorkspace, omegas: &[f64], lanes: &[(Vec<Lanes>, Vec<Lanes>)]| {
        let views: Vec<LaneBlock<'_>> = lanes
            .iter()
            .map(|(re, im)| LaneBlock {
                re,
                im,
                symmetric: true,
            })
            .collect();
        let (mut out, mut rc) = (vec![c64::new(0.0, 0.0); LANES * no * no], [0.0; LANES]);
        plan.solve_batch(omegas, &views, ws, &mut out, &mut rc);
        out
    };
    let with_a = solve(&mut plan.workspace(), &omegas, &blocks);
    let mut ws = plan.workspace().outputs_only();
    let without_a = solve(&mut ws, &omegas, &blocks);
    let ldlt = ws.lu.ldlt_lanes();
    for l in 0..LANES {
        assert_eq!(
            ldlt[l],
            !cancel.contains(&l),
            "lane {l}: rows exchanged only where Z_00 cancels"
        );
    }
    for l in 0..LANES {
        let (x, y) = (
            &without_a[l * no * no..(l + 1) * no * no],
            &with_a[l * no * no..(l + 1) * no * no],
        );
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.norm()));
        for (p, q) in x.iter().zip(y) {
            // Both are backward stable solves of one well-conditioned system.
            assert!((p - q).norm() <= 1e-13 * scale, "lane {l}: {p} without A, {q} with A");
        }
        if ldlt[l] {
            for i in 0..no {
                for j in 0..i {
                    assert_eq!(
                        x[i * no + j],
                        x[j * no + i],
                        "lane {l} ({i}, {j}) reciprocal bit for bit"
                    );
                }
            }
        }
    }
    // Each lane alone in a batch (every lane holding its line) gets the mixed batch's bits.
    for l in 0..LANES {
        let alone: Vec<(Vec<Lanes>, Vec<Lanes>)> = blocks
            .iter()
            .map(|(re, im)| {
                (
                    re.iter().map(|v| [v[l]; LANES]).collect(),
                    im.iter().map(|v| [v[l]; LANES]).collect(),
                )
            })
            .collect();
        let out = solve(&mut ws, &[omegas[l]; LANES], &alone);
        assert_eq!(
            &out[..no * no],
            &without_a[l * no * no..(l + 1) * no * no],
            "lane {l} alone"
        );
    }
}

/// Random symmetric receptances on `dofs`, diagonally dominant, line by line.
fn symmetric_frf(grid: &FrequencyGrid, dofs: &DofSet, seed: &mut u64) -> FrfArray {
    let mut y = FrfArray::zeros(grid.clone(), dofs.clone(), dofs.clone());
    let n = dofs.len();
    for f in 0..grid.len() {
        let mut m = y.at_mut(f);
        for i in 0..n {
            for j in i..n {
                let d = if i == j { 2e-6 } else { 0.0 };
                let v = c64::new(d + 3e-7 * lcg(seed), 1e-7 * lcg(seed));
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
    }
    y
}

#[test]
fn outputs_without_a_do_not_depend_on_the_order_of_the_outputs() {
    // Two stage caches may list one stage's outputs in different orders; an entry's bits
    // must not depend on which of its two outputs comes first.
    let law = JointDirection::flexible(1e7, 30.0);
    let dofs0 = DofSet::of_points(&[1, 2, 10], &Direction::ALL, "a").unwrap();
    let dofs1 = DofSet::of_points(&[20], &Direction::ALL, "b").unwrap();
    let grid = FrequencyGrid::linear(200.0, 600.0, 2 * LANES + 3).unwrap();
    let mut seed = 29;
    let ys = [
        symmetric_frf(&grid, &dofs0, &mut seed),
        symmetric_frf(&grid, &dofs1, &mut seed),
    ];
    let outputs: Vec<OutputRef> = [1, 2]
        .iter()
        .flat_map(|&p| Dof::of_point(p, &Direction::ALL))
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let reversed: Vec<OutputRef> = outputs.iter().rev().cloned().collect();
    let pairs = vec![pair("p", 10, 20, Joint::axis_aligned("j", vec![law; 6]).unwrap())];
    // Without A (the L D Lᵀ outputs) and with it.
    for keep_a in [false, true] {
        let options = CouplingOptions {
            keep_a,
            ..CouplingOptions::default()
        };
        let couple = |outputs: &[OutputRef]| {
            let plan = CouplingPlan::new(&[&dofs0, &dofs1], &pairs, outputs).unwrap();
            let components = [Component::Symmetric(&ys[0]), Component::Symmetric(&ys[1])];
            plan.couple_components(&grid, &components, &options).unwrap().receptance
        };
        let (forward, backward) = (couple(&outputs), couple(&reversed));
        let mut differ = 0;
        for f in 0..grid.len() {
            for a in &outputs {
                for b in &outputs {
                    let (x, y) = (
                        forward.get_by_label(f, &a.dof, &b.dof).unwrap(),
                        backward.get_by_label(f, &a.dof, &b.dof).unwrap(),
                    );
                    differ += usize::from(x != y);
                }
            }
        }
        assert_eq!(differ, 0, "keep_a {keep_a}: entries that differ between the two orders");
    }
}
