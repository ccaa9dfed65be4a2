//! Property (issue 3 §4): on random machine graphs — trees of small box substructures with
//! random linear axes, optionally closed by a loop contact — every valid staging, in random
//! order and grouping, gives the one-shot receptance to 1e-9, with or without the residual
//! flexibility of each body's dropped modes. Machines are built as schema values (no YAML),
//! validated like files.

use std::collections::BTreeMap;

use proptest::prelude::*;
use rcsa_core::FrequencyGrid;
use rcsa_machine::build::build_all;
use rcsa_machine::plan::plan;
use rcsa_machine::pose::couple_at_pose;
use rcsa_machine::schema::*;
use rcsa_machine::stages::StageCache;
use rcsa_machine::validate;
use rcsa_machine::Model;

/// Body i is a 0.3 × 0.3 × 0.1 m box stacked at height 0.1·i, keeping 12 modes and, with
/// `residual`, the residual flexibility of the others.
fn body(i: usize, residual: bool) -> SubstructureSpec {
    let fixed = (i == 0).then_some(RegionSpec {
        min: [0.0, 0.0, 0.0],
        max: [0.3, 0.3, 0.0],
    });
    SubstructureSpec {
        name: format!("b{i}"),
        fe: Some(FeSpec {
            material: MaterialSpec::Named("steel".into()),
            boxes: vec![BoxSpec {
                origin: [0.0, 0.0, 0.1 * i as f64],
                size: [0.3, 0.3, 0.1],
                divisions: [3, 3, 1],
                material: None,
            }],
            beams: vec![],
            links: vec![],
            fixed: fixed.into_iter().collect(),
        }),
        modal: None,
        frf: None,
        matrices: None,
        file_frame: None,
        modes: Some(ModeSelection {
            count: Some(12),
            up_to_hz: None,
            residual,
        }),
        modal_damping: None,
    }
}

/// Body i's bottom face on body j's top face; the window spans the gap between them.
fn contact(name: String, i: usize, j: usize, k: f64, dofs: u8) -> ContactSpec {
    let law = |v: f64| DirectionLaw::Flexible {
        stiffness: v,
        damping: None,
        damping_ratio: Some(0.05),
        reference_mass: None,
    };
    let mut directions = vec![law(k), law(k), law(2.0 * k)];
    if dofs == 6 {
        directions.extend([law(0.01 * k), law(0.01 * k), law(0.01 * k)]);
    }
    let (zi, zj) = (0.1 * i as f64, 0.1 * (j + 1) as f64);
    ContactSpec {
        name,
        carriage: SideSpec {
            substructure: format!("b{i}"),
            region: RegionSpec {
                min: [0.0, 0.0, zi],
                max: [0.3, 0.3, zi],
            },
        },
        track: SideSpec {
            substructure: format!("b{j}"),
            region: RegionSpec {
                min: [0.0, 0.0, zj],
                max: [0.3, 0.3, zj],
            },
        },
        window: RegionSpec {
            min: [0.05, 0.05, zj.min(zi)],
            max: [0.25, 0.25, zj.max(zi)],
        },
        dofs,
        joint: JointSpec {
            frame: None,
            directions,
        },
    }
}

#[derive(Debug, Clone)]
struct Case {
    parents: Vec<usize>,
    axes: Vec<Option<usize>>,
    loop_to: Option<usize>,
    stiffness: Vec<f64>,
    dofs: u8,
    order: Vec<usize>,
    cuts: Vec<bool>,
    values: Vec<f64>,
    residual: Vec<bool>,
}

fn case() -> impl Strategy<Value = Case> {
    (3usize..5).prop_flat_map(|n| {
        let parents = (1..n).map(|i| 0..i).collect::<Vec<_>>();
        let axes = proptest::collection::vec(proptest::option::of(0usize..2), n - 1);
        let stiffness = proptest::collection::vec(1e8f64..1e9, n);
        (
            parents,
            axes,
            proptest::option::of(0usize..n - 2),
            stiffness,
            prop_oneof![Just(3u8), Just(6u8)],
            Just((0..n).collect::<Vec<usize>>()).prop_shuffle(),
            proptest::collection::vec(any::<bool>(), n),
            proptest::collection::vec(-1.0f64..1.0, n),
            proptest::collection::vec(any::<bool>(), n),
        )
            .prop_map(
                |(parents, axes, loop_to, stiffness, dofs, order, cuts, values, residual)| Case {
                    parents,
                    axes,
                    loop_to,
                    stiffness,
                    dofs,
                    order,
                    cuts,
                    values,
                    residual,
                },
            )
    })
}

fn machine(c: &Case) -> MachineFile {
    let n = c.parents.len() + 1;
    let mut contacts: Vec<ContactSpec> = (1..n)
        .map(|i| contact(format!("c{i}"), i, c.parents[i - 1], c.stiffness[i], c.dofs))
        .collect();
    // A loop: the last body also rests on a body that is not its parent.
    if let Some(j) = c.loop_to {
        if j != c.parents[n - 2] && j < n - 1 {
            contacts.push(contact("loop".into(), n - 1, j, c.stiffness[0], c.dofs));
        }
    }
    let axes: Vec<AxisSpec> = (1..n)
        .filter_map(|i| {
            c.axes[i - 1].map(|d| {
                let mut direction = [0.0; 3];
                direction[d] = 1.0;
                AxisSpec {
                    name: format!("a{i}"),
                    linear: Some(LinearAxisSpec {
                        direction,
                        stroke: [-0.02, 0.02],
                    }),
                    rotary: None,
                }
            })
        })
        .collect();
    let kinematics = (0..n)
        .map(|i| PlacementSpec {
            substructure: format!("b{i}"),
            parent: (i > 0).then(|| format!("b{}", c.parents[i - 1])),
            axis: (i > 0 && c.axes[i - 1].is_some()).then(|| format!("a{i}")),
            offset: [0.0; 3],
        })
        .collect();
    // Random stages: contacts in a random order, cut into random groups.
    let names: Vec<String> = contacts.iter().map(|c| c.name.clone()).collect();
    let order: Vec<usize> = c.order.iter().copied().filter(|&k| k < names.len()).collect();
    let mut stages = vec![StageSpec { contacts: vec![] }];
    for (idx, &k) in order.iter().enumerate() {
        stages.last_mut().unwrap().contacts.push(names[k].clone());
        if c.cuts[idx] && idx + 1 < order.len() {
            stages.push(StageSpec { contacts: vec![] });
        }
    }
    MachineFile {
        name: "random".into(),
        frequency: FrequencySpec {
            start_hz: 100.0,
            stop_hz: 2000.0,
            lines: 2,
            spacing: Spacing::Linear,
        },
        modal_damping: 0.02,
        substructures: (0..n).map(|i| body(i, c.residual[i])).collect(),
        axes,
        kinematics,
        points: vec![PointSpec {
            name: "top".into(),
            substructure: format!("b{}", n - 1),
            node: None,
            near: Some(NearSpec {
                at: [0.3, 0.3, 0.1 * n as f64],
                tolerance: 1e-6,
            }),
            patch: None,
        }],
        contacts,
        outputs: vec![OutputSpec {
            name: "top".into(),
            point: "top".into(),
            directions: vec!["x".into(), "y".into(), "z".into()],
            excitation: None,
            relative_to: None,
        }],
        positions: PositionsSpec {
            grid: None,
            list: Some(vec![]),
            csv: None,
        },
        stages: Some(stages),
        cutting_coefficient: None,
    }
}

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    // Fixed so CI is reproducible; `PROPTEST_RNG_SEED` explores other cases.
    let seed = std::env::var("PROPTEST_RNG_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed_0003);
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn every_staging_equals_one_shot(c in case()) {
        let file = machine(&c);
        let m = validate(file, "", "random").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let subs = build_all(&m).unwrap();
        let p = plan(&m).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let pose: BTreeMap<String, f64> = m.file().axes.iter().enumerate().map(|(i, a)| (a.name.clone(), 0.02 * c.values[i % c.values.len()])).collect();
        let grid = FrequencyGrid::from_hz(vec![150.0, 1200.0]).unwrap();
        let one = couple_at_pose(&m, &subs, &pose, &grid).unwrap();
        let model = Model::new(m.clone(), subs.clone(), p.clone(), grid.clone()).unwrap();
        let staged = model.couple(&pose, &StageCache::default()).unwrap();
        let (staged, named) = (staged.receptance, staged.named);
        for f in 0..grid.len() {
            let scale = staged.at(f).norm_max();
            for a in named.iter().flat_map(|n| n.labels) {
                for b in named.iter().flat_map(|n| n.labels) {
                    let (u, v) = (staged.get_by_label(f, &a, &b).unwrap(), one.coupled.receptance.get_by_label(f, &a, &b).unwrap());
                    prop_assert!((u - v).norm() <= 1e-9 * scale, "{}: staged {u} vs one-shot {v}", p.to_text());
                }
            }
        }
    }
}
