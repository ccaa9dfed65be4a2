//! Hand-derived and deterministic coupling cases (independent of the random strategies).

mod common;

use common::*;
use rcsa::core::*;
use rcsa::fe::*;

fn chain(base: u64, grounded: bool, damping: Damping) -> FeModel {
    let mut fe = FeModel::new(&format!("chain{base}"));
    for i in 0..2u64 {
        fe.add_node(base + i, [i as f64, 0.0, 0.0]).unwrap();
        fe.add_element(Element::Mass {
            node: base + i,
            mass: 1.0 + i as f64,
            inertia: [0.0; 3],
        })
        .unwrap();
    }
    fe.add_element(Element::Spring {
        a: base,
        b: Some(base + 1),
        frame: EYE,
        stiffness: vec![1e6, 2e6, 3e6],
        damping: vec![],
    })
    .unwrap();
    if grounded {
        fe.add_element(Element::Spring {
            a: base,
            b: None,
            frame: EYE,
            stiffness: vec![4e6; 3],
            damping: vec![],
        })
        .unwrap();
    }
    fe.set_damping(damping).unwrap();
    fe
}

fn system(damping: Damping, law: JointDirection) -> ToySystem {
    let parts = vec![chain(1000, true, damping), chain(2000, false, damping)];
    let modal = parts
        .iter()
        .map(|f| modal_analysis(f, &ModalOptions::default()).unwrap())
        .collect();
    let joints = vec![FeJoint {
        name: "j".into(),
        a: (0, Attachment::Node(1001)),
        b: (1, Attachment::Node(2000)),
        joint: Joint::isotropic("j", law).unwrap(),
    }];
    ToySystem {
        parts,
        modal,
        joints,
        outputs: vec![(0, Dof::new(1000, Direction::Ux)), (1, Dof::new(2001, Direction::Ux))],
    }
}

#[test]
fn two_chains_match_direct_assembly() {
    for damping in [
        Damping::None,
        Damping::Rayleigh { alpha: 0.0, beta: 1e-5 },
        Damping::Modal { zeta: 0.02 },
    ] {
        for law in [JointDirection::flexible(5e6, 30.0), JointDirection::Rigid] {
            let sys = system(damping, law);
            let grid = FrequencyGrid::linear(10.0, 400.0, 7).unwrap();
            let a = fbs(&sys, &full_modes(&sys), false, &grid);
            let b = direct(&sys, &grid);
            let err = rel_error(&a.receptance, &b);
            assert!(err < 1e-10, "{damping:?} {law:?}: {err:e}");
        }
    }
}
