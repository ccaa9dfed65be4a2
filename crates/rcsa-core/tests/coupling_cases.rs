//! Hand-derived coupling cases: closed-form two-oscillator coupling, the paper's eq. 21–22
//! reduction of the A matrix, and the errors a user gets for bad set-ups.

use faer::Mat;
use rcsa_core::*;

fn oscillator(name: &str, point: u64, m: f64, k: f64, zeta: f64) -> ModalModel {
    // One DOF, one mode: φ = 1/√m (mass-normalised), ω = √(k/m); k = 0 gives a rigid mass.
    let dofs = DofSet::of_points(&[point], &[Direction::Ux], name).unwrap();
    ModalModel::new(
        name,
        dofs,
        Mat::from_fn(1, 1, |_, _| 1.0 / m.sqrt()),
        vec![(k / m).sqrt()],
        vec![zeta],
        vec![1.0],
    )
    .unwrap()
}

fn ux(p: u64) -> Dof {
    Dof::new(p, Direction::Ux)
}

/// A 1-DOF joint in x only (y, z free).
fn x_joint(law: JointDirection) -> Joint {
    Joint::axis_aligned("j", vec![law, JointDirection::Free, JointDirection::Free]).unwrap()
}

fn pair(law: JointDirection) -> ContactPair {
    ContactPair {
        name: "j".into(),
        a: PointRef { component: 0, point: 1 },
        b: PointRef { component: 1, point: 2 },
        joint: x_joint(law),
    }
}

fn one_dof(model: &ModalModel, grid: &FrequencyGrid) -> FrfArray {
    // Pad the point to the 3 translations the joint addresses (uy, uz uncoupled).
    let p = model.dofs().get(0).point;
    let mut y = FrfArray::zeros(
        grid.clone(),
        DofSet::of_points(&[p], &Direction::TRANSLATIONS, "p").unwrap(),
        DofSet::of_points(&[p], &Direction::TRANSLATIONS, "p").unwrap(),
    );
    let x = model.receptance(grid, model.dofs().as_slice()).unwrap();
    for f in 0..grid.len() {
        for d in 0..3 {
            y.at_mut(f)[(d, d)] = x.get(f, 0, 0);
        }
    }
    y
}

/// Closed form: mass m1 on ground spring k1 (with damper c1) joined to a free mass m2 by a
/// spring–damper (kj, cj). The coupled driving-point receptance at m1 is the (0, 0) entry of
/// the inverse 2 × 2 dynamic stiffness.
#[test]
fn two_oscillators_match_closed_form() {
    let (m1, k1, m2, kj, cj): (f64, f64, f64, f64, f64) = (2.0, 4e6, 0.5, 1e6, 40.0);
    let zeta1 = 0.03;
    let c1 = 2.0 * zeta1 * (k1 * m1).sqrt();
    let grid = FrequencyGrid::linear(5.0, 800.0, 40).unwrap();
    let a = oscillator("ground", 1, m1, k1, zeta1);
    let b = oscillator("free", 2, m2, 0.0, 0.0);
    let (ya, yb) = (one_dof(&a, &grid), one_dof(&b, &grid));
    let plan = CouplingPlan::new(
        &[ya.outputs(), yb.outputs()],
        &[pair(JointDirection::flexible(kj, cj))],
        &[
            OutputRef {
                component: 0,
                dof: ux(1),
            },
            OutputRef {
                component: 1,
                dof: ux(2),
            },
        ],
    )
    .unwrap();
    let c = plan
        .couple(&[&ya, &yb], &CouplingOptions::default())
        .unwrap()
        .receptance;
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let kjc = c64::new(kj, w * cj);
        let z11 = c64::new(k1 - w * w * m1, w * c1) + kjc;
        let z22 = c64::new(-w * w * m2, 0.0) + kjc;
        let det = z11 * z22 - kjc * kjc;
        let (g11, g12, g22) = (z22 / det, kjc / det, z11 / det);
        for (i, j, g) in [(0, 0, g11), (0, 1, g12), (1, 0, g12), (1, 1, g22)] {
            let y = c.get(f, i, j);
            assert!(
                (y - g).norm() <= 1e-12 * g.norm(),
                "{} Hz ({i},{j}): {y} vs {g}",
                grid.hz()[f]
            );
        }
    }
}

/// For two substructures the generalised A reduces to the paper's eq. 21–22:
/// A_paper = (Y^I_aa + Y^II_bb + K⁻¹)⁻¹ (−Y^I_a1) and G_11 = Y_11 + Y_1a A_paper. Our A is the
/// joint-force ratio in the signed-Boolean convention (gap u_b − u_a, B = −1 on a), which makes
/// (Y Bᵀ)_{1,a} = −Y_1a and so A = −A_paper; G_11 is the same.
#[test]
fn a_matrix_reduces_to_paper_eq_21() {
    let grid = FrequencyGrid::from_hz(vec![30.0, 120.0, 400.0]).unwrap();
    // Substructure I: two DOFs (tool 1 = output, 3 = interface), two modes.
    let dofs = DofSet::new(
        vec![ux(1), ux(3), Dof::new(3, Direction::Uy), Dof::new(3, Direction::Uz)],
        "I",
    )
    .unwrap();
    let shapes = Mat::from_fn(4, 2, |i, r| [[0.5, 0.3], [0.2, -0.4], [0.0, 0.0], [0.0, 0.0]][i][r]);
    let one = ModalModel::from_hz("I", dofs, shapes, &[80.0, 300.0], vec![0.02; 2], vec![1.0; 2]).unwrap();
    let two = oscillator("II", 2, 3.0, 5e6, 0.05);
    let y1 = one.receptance(&grid, one.dofs().as_slice()).unwrap();
    let y2 = one_dof(&two, &grid);
    let (k, c) = (2e6, 100.0);
    let p = ContactPair {
        a: PointRef { component: 0, point: 3 },
        ..pair(JointDirection::flexible(k, c))
    };
    let plan = CouplingPlan::new(
        &[y1.outputs(), y2.outputs()],
        &[p],
        &[OutputRef {
            component: 0,
            dof: ux(1),
        }],
    )
    .unwrap();
    let mut ws = plan.workspace();
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let blocks = [
            y1.select(plan.required_dofs(0), plan.required_dofs(0)).unwrap(),
            y2.select(plan.required_dofs(1), plan.required_dofs(1)).unwrap(),
        ];
        let mut out = Mat::<c64>::zeros(1, 1);
        plan.solve_line(w, &[blocks[0].at(f), blocks[1].at(f)], &mut ws, out.as_mut());
        let (y11, y1a, yaa) = (y1.get(f, 0, 0), y1.get(f, 0, 1), y1.get(f, 1, 1));
        let ybb = y2.get(f, 0, 0);
        let a_paper = -y1a / (yaa + ybb + c64::new(k, w * c).inv());
        assert!((ws.a()[(0, 0)] + a_paper).norm() <= 1e-12 * a_paper.norm());
        let g11 = y11 + y1a * a_paper;
        assert!((out[(0, 0)] - g11).norm() <= 1e-12 * g11.norm());
    }
}

#[test]
fn singular_interface_names_frequency_and_pair() {
    // A rigid joint between two points that cannot move (zero receptance) is singular.
    let grid = FrequencyGrid::from_hz(vec![10.0, 20.0]).unwrap();
    let dofs = |p| DofSet::of_points(&[p], &Direction::TRANSLATIONS, "p").unwrap();
    let ya = FrfArray::zeros(grid.clone(), dofs(1), dofs(1));
    let yb = FrfArray::zeros(grid.clone(), dofs(2), dofs(2));
    let plan = CouplingPlan::new(
        &[ya.outputs(), yb.outputs()],
        &[pair(JointDirection::Rigid)],
        &[OutputRef {
            component: 0,
            dof: ux(1),
        }],
    )
    .unwrap();
    let e = plan.couple(&[&ya, &yb], &CouplingOptions::default()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, CoreError::SingularInterface { index: 0, .. }), "{msg}");
    assert!(msg.contains("10 Hz") && msg.contains("pairs involved: j"), "{msg}");
}

#[test]
fn bad_setups_are_reported_by_name() {
    let grid = FrequencyGrid::from_hz(vec![10.0]).unwrap();
    let dofs = |p| DofSet::of_points(&[p], &Direction::TRANSLATIONS, "p").unwrap();
    let ya = FrfArray::zeros(grid.clone(), dofs(1), dofs(1));
    let yb = FrfArray::zeros(grid, dofs(2), dofs(2));
    let sets = [ya.outputs(), yb.outputs()];
    // A 6-DOF joint on 3-DOF points names the missing rotation.
    let six = ContactPair {
        joint: Joint::axis_aligned("j6", vec![JointDirection::Rigid; 6]).unwrap(),
        ..pair(JointDirection::Rigid)
    };
    let e = CouplingPlan::new(&sets, &[six], &[]).unwrap_err().to_string();
    assert!(e.contains("1:rx") || e.contains("2:rx"), "{e}");
    // Unknown component.
    let bad = ContactPair {
        b: PointRef { component: 5, point: 2 },
        ..pair(JointDirection::Rigid)
    };
    assert!(CouplingPlan::new(&sets, &[bad], &[])
        .unwrap_err()
        .to_string()
        .contains("component 5"));
    // Same label as output from two components.
    let ya2 = FrfArray::zeros(FrequencyGrid::from_hz(vec![10.0]).unwrap(), dofs(1), dofs(1));
    let e = CouplingPlan::new(
        &[ya.outputs(), ya2.outputs()],
        &[],
        &[
            OutputRef {
                component: 0,
                dof: ux(1),
            },
            OutputRef {
                component: 1,
                dof: ux(1),
            },
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("1:ux"), "{e}");
    // Self-pair on one point.
    let selfp = ContactPair {
        b: PointRef { component: 0, point: 1 },
        ..pair(JointDirection::Rigid)
    };
    assert!(CouplingPlan::new(&sets, &[selfp], &[])
        .unwrap_err()
        .to_string()
        .contains("to itself"));
}

/// `couple` solves lines in batches of `LANES` (the last one partial); every line must match
/// the one-line path exactly in value, condition estimate and A.
#[test]
fn batched_lines_match_one_line_solves() {
    let grid = FrequencyGrid::linear(5.0, 800.0, 2 * batch_lu::LANES + 3).unwrap();
    let a = oscillator("ground", 1, 2.0, 4e6, 0.03);
    let b = oscillator("free", 2, 0.5, 0.0, 0.0);
    let (ya, yb) = (one_dof(&a, &grid), one_dof(&b, &grid));
    let outputs = [
        OutputRef {
            component: 0,
            dof: ux(1),
        },
        OutputRef {
            component: 1,
            dof: ux(2),
        },
    ];
    let plan = CouplingPlan::new(
        &[ya.outputs(), yb.outputs()],
        &[pair(JointDirection::flexible(1e6, 40.0))],
        &outputs,
    )
    .unwrap();
    let options = CouplingOptions {
        keep_a: true,
        ..Default::default()
    };
    let batched = plan.couple(&[&ya, &yb], &options).unwrap();
    let stored_a = batched.a.as_ref().unwrap();
    let mut ws = plan.workspace();
    let (sa, sb) = (
        ya.select(plan.required_dofs(0), plan.required_dofs(0)).unwrap(),
        yb.select(plan.required_dofs(1), plan.required_dofs(1)).unwrap(),
    );
    for f in 0..grid.len() {
        let mut out = Mat::<c64>::zeros(2, 2);
        let rcond = plan.solve_line(grid.omega(f), &[sa.at(f), sb.at(f)], &mut ws, out.as_mut());
        assert_eq!(rcond, batched.rcond[f], "line {f}");
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(out[(i, j)], batched.receptance.get(f, i, j), "line {f} ({i},{j})");
            }
            assert_eq!(ws.a()[(0, i)], stored_a[f * 2 + i], "line {f} A");
        }
    }
}

/// A rigid point projected about one centre and coupled through a [`PointMap`] to the joint
/// location gives what projecting about the joint location gives, to round-off. Two random
/// 6-DOF modal components (a 4-node patch on component 0, a point on component 1) are joined by
/// a 6-DOF flexible joint with one free direction.
#[test]
fn point_map_equals_projection_about_the_joint() {
    let patch = [
        (1, [0.0, 0.0, 0.0]),
        (2, [0.2, 0.0, 0.01]),
        (3, [0.2, 0.15, 0.0]),
        (4, [0.0, 0.15, -0.02]),
    ];
    let (stored, joint_at) = ([0.1, 0.075, 0.0], [0.13, 0.02, 0.05]);
    let vp = |c| VirtualPoint::new("track", 10, c, PointKind::Rigid, &patch, None).unwrap();
    let mut labels = vp(stored).nodal_dofs();
    labels.push(Dof::new(7, Direction::Uz));
    let nodal = DofSet::new(labels, "track nodes").unwrap();
    let track = ModalModel::from_hz(
        "track",
        nodal.clone(),
        Mat::from_fn(13, 7, |i, r| ((i * 3 + r * 7) as f64 * 0.41).sin()),
        &[0.0, 60.0, 140.0, 260.0, 410.0, 700.0, 1100.0],
        vec![0.0, 0.02, 0.02, 0.03, 0.02, 0.01, 0.02],
        vec![2.0; 7],
    )
    .unwrap();
    let carriage_dofs = DofSet::of_points(&[20], &Direction::ALL, "carriage").unwrap();
    let carriage = ModalModel::from_hz(
        "carriage",
        carriage_dofs.clone(),
        Mat::from_fn(6, 6, |i, r| 0.3 + ((i * 5 + r * 2) as f64 * 0.77).cos()),
        &[0.0, 0.0, 90.0, 180.0, 330.0, 520.0],
        vec![0.0, 0.0, 0.02, 0.02, 0.02, 0.02],
        vec![1.5; 6],
    )
    .unwrap();
    let grid = FrequencyGrid::linear(20.0, 900.0, 41).unwrap();
    let keep = [Dof::new(7, Direction::Uz)];
    let projected = |c| {
        let t = track.project(&[&vp(c)], &keep).unwrap();
        t.receptance(&grid, t.dofs().as_slice()).unwrap()
    };
    let (about_stored, about_joint) = (projected(stored), projected(joint_at));
    let carriage_y = carriage.receptance(&grid, carriage_dofs.as_slice()).unwrap();
    let k = |s: f64| JointDirection::with_damping_ratio(s, 0.05, 1.0);
    let joint = Joint::axis_aligned("j", vec![k(2e8), JointDirection::Free, k(4e8), k(3e6), k(2e6), k(5e6)]).unwrap();
    let pairs = [ContactPair {
        name: "guide".into(),
        a: PointRef {
            component: 0,
            point: 10,
        },
        b: PointRef {
            component: 1,
            point: 20,
        },
        joint,
    }];
    let outputs = [
        OutputRef {
            component: 0,
            dof: Dof::new(7, Direction::Uz),
        },
        OutputRef {
            component: 1,
            dof: Dof::new(20, Direction::Ux),
        },
        OutputRef {
            component: 1,
            dof: Dof::new(20, Direction::Rz),
        },
    ];
    let couple = |plan: CouplingPlan, track_y: &FrfArray| {
        plan.couple(&[track_y, &carriage_y], &CouplingOptions::default())
            .unwrap()
            .receptance
    };
    let sets = [about_stored.outputs(), carriage_y.outputs()];
    let reference = couple(
        CouplingPlan::new(&[about_joint.outputs(), carriage_y.outputs()], &pairs, &outputs).unwrap(),
        &about_joint,
    );
    let map = PointMap {
        point: PointRef {
            component: 0,
            point: 10,
        },
        map: rigid_transfer(stored, joint_at),
    };
    let mapped = couple(
        CouplingPlan::with_point_maps(&sets, &pairs, &outputs, &[map]).unwrap(),
        &about_stored,
    );
    let mut moved_y = about_stored.clone();
    moved_y.transform_point(10, &map.map).unwrap();
    let moved = couple(CouplingPlan::new(&sets, &pairs, &outputs).unwrap(), &moved_y);
    for f in 0..grid.len() {
        let scale = reference.at(f).norm_max();
        for i in 0..3 {
            for j in 0..3 {
                let r = reference.get(f, i, j);
                for (what, v) in [
                    ("point map", mapped.get(f, i, j)),
                    ("moved receptances", moved.get(f, i, j)),
                ] {
                    assert!((v - r).norm() <= 1e-11 * scale, "{what}, line {f}, {i}/{j}: {v} vs {r}");
                }
            }
        }
    }
}

/// `CouplingOptions::condition_estimate`: the first-probe estimate changes no coupled
/// receptance (bit for bit), is never below Hager–Higham's reciprocal condition (it estimates
/// ‖Z⁻¹‖ by one of the columns the full iteration also looks at first), equals it on most lines
/// of a 9 × 9 interface, and a singular interface is still refused.
#[test]
fn first_probe_estimate_changes_only_rcond() {
    let grid = FrequencyGrid::linear(5.0, 900.0, 5 * batch_lu::LANES + 3).unwrap();
    let points = [1, 2, 3];
    let component = |name: &str, offset: u64, seed: f64| {
        let ids: Vec<u64> = points.iter().map(|p| p + offset).collect();
        let dofs = DofSet::of_points(&ids, &Direction::TRANSLATIONS, name).unwrap();
        let modes = 12;
        let hz: Vec<f64> = (0..modes).map(|r| 40.0 * (1.0 + r as f64).powf(1.4)).collect();
        let shapes = Mat::from_fn(9, modes, |i, r| ((i * 5 + r * 3) as f64 * 0.37 + seed).sin());
        let model = ModalModel::from_hz(name, dofs.clone(), shapes, &hz, vec![0.02; modes], vec![1.0; modes]).unwrap();
        model.receptance(&grid, dofs.as_slice()).unwrap()
    };
    let (ya, yb) = (component("a", 0, 0.1), component("b", 10, 1.3));
    let law = JointDirection::flexible(2e7, 300.0);
    let pairs: Vec<ContactPair> = points
        .iter()
        .map(|&p| ContactPair {
            name: format!("j{p}"),
            a: PointRef { component: 0, point: p },
            b: PointRef {
                component: 1,
                point: p + 10,
            },
            joint: Joint::axis_aligned("j", vec![law; 3]).unwrap(),
        })
        .collect();
    let outputs = [OutputRef {
        component: 0,
        dof: ux(1),
    }];
    let plan = CouplingPlan::new(&[ya.outputs(), yb.outputs()], &pairs, &outputs).unwrap();
    let hager = plan.couple(&[&ya, &yb], &CouplingOptions::default()).unwrap();
    let options = CouplingOptions {
        condition_estimate: ConditionEstimate::FirstProbe,
        ..Default::default()
    };
    let first = plan.couple(&[&ya, &yb], &options).unwrap();
    let mut equal = 0;
    for f in 0..grid.len() {
        assert_eq!(first.receptance.get(f, 0, 0), hager.receptance.get(f, 0, 0), "line {f}");
        assert!(first.rcond[f] >= hager.rcond[f], "line {f}");
        equal += usize::from(first.rcond[f] == hager.rcond[f]);
    }
    assert!(2 * equal > grid.len(), "equal on {equal} of {} lines", grid.len());

    // The singular case of `singular_interface_names_frequency_and_pair`, first probe only.
    let two = FrequencyGrid::from_hz(vec![10.0, 20.0]).unwrap();
    let dofs = |p| DofSet::of_points(&[p], &Direction::TRANSLATIONS, "p").unwrap();
    let (za, zb) = (
        FrfArray::zeros(two.clone(), dofs(1), dofs(1)),
        FrfArray::zeros(two.clone(), dofs(2), dofs(2)),
    );
    let rigid = CouplingPlan::new(&[za.outputs(), zb.outputs()], &[pair(JointDirection::Rigid)], &outputs).unwrap();
    let e = rigid.couple(&[&za, &zb], &options).unwrap_err();
    assert!(matches!(e, CoreError::SingularInterface { index: 0, .. }), "{e}");
}
