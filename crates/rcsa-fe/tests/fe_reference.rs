//! FE element and modal-analysis checks against analytic solutions.

use faer::Mat;
use rcsa_core::{Direction, Dof};
use rcsa_fe::*;

const EYE: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn cantilever(section: Section, n: usize) -> FeModel {
    let mut fe = FeModel::new("cantilever");
    let line = BeamLine::new([0.0; 3], [1.0, 0.0, 0.0], n, 1);
    fe.add_beam_line(&line, Material::steel(), section, [0.0, 1.0, 0.0])
        .unwrap();
    fe.fix(&[1], &Direction::ALL).unwrap();
    fe
}

#[test]
fn euler_bernoulli_cantilever_frequencies() {
    let sec = Section::circle(0.05).euler_bernoulli();
    let modal = modal_analysis(&cantilever(sec, 20), &ModalOptions::default()).unwrap();
    let mat = Material::steel();
    let base = (mat.youngs_modulus * sec.iz / (mat.density * sec.area)).sqrt();
    // β_n L of a clamped-free beam; each bending frequency appears twice (y and z).
    for (k, bl) in [1.875104068711961f64, 4.694091132974175].iter().enumerate() {
        let exact = bl * bl * base;
        let w = modal.omega()[2 * k];
        // 20 cubic elements: the consistent-mass discretisation error is O((βh)⁴), measured
        // 1e-8 (mode 1) and 2e-6 (mode 2); 1e-5 still catches any wrong matrix entry.
        assert!((w - exact).abs() < 1e-5 * exact, "mode {k}: {w} vs {exact}");
        assert!((modal.omega()[2 * k + 1] - exact).abs() < 1e-5 * exact);
    }
}

#[test]
fn timoshenko_tip_deflection_is_exact() {
    let sec = Section::rectangle(0.04, 0.08);
    let fe = cantilever(sec, 3);
    let asm = fe.assemble().unwrap();
    let k = asm.k_dense();
    let tip = asm.free.require(&Dof::new(4, Direction::Uy), "t").unwrap();
    let mut f = Mat::<f64>::zeros(asm.nfree(), 1);
    f[(tip, 0)] = 1000.0;
    let u = k.partial_piv_lu().solve(&f);
    let mat = Material::steel();
    let exact = 1000.0 / (3.0 * mat.youngs_modulus * sec.iz)
        + 1000.0 / (sec.shear_factor.unwrap() * mat.shear_modulus() * sec.area);
    assert!(
        (u[(tip, 0)] - exact).abs() < 1e-10 * exact,
        "{} vs {exact}",
        u[(tip, 0)]
    );
    use faer::linalg::solvers::Solve;
}

#[test]
fn spring_mass_chain_matches_analytic() {
    let mut fe = FeModel::new("chain");
    fe.add_node(1, [0.0; 3]).unwrap();
    fe.add_node(2, [1.0, 0.0, 0.0]).unwrap();
    let k = 1e6;
    let m = 2.0;
    for n in [1, 2] {
        fe.add_element(Element::Mass {
            node: n,
            mass: m,
            inertia: [0.0; 3],
        })
        .unwrap();
    }
    fe.add_element(Element::Spring {
        a: 1,
        b: None,
        frame: EYE,
        stiffness: vec![k; 3],
        damping: vec![],
    })
    .unwrap();
    fe.add_element(Element::Spring {
        a: 1,
        b: Some(2),
        frame: EYE,
        stiffness: vec![k; 3],
        damping: vec![],
    })
    .unwrap();
    let modal = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let lo = (k / m * (3.0 - 5f64.sqrt()) / 2.0).sqrt();
    let hi = (k / m * (3.0 + 5f64.sqrt()) / 2.0).sqrt();
    for d in 0..3 {
        assert!((modal.omega()[d] - lo).abs() < 1e-12 * lo);
        assert!((modal.omega()[3 + d] - hi).abs() < 1e-12 * hi);
    }
    // Mass normalisation: φᵀ M φ = 1.
    let s = modal.shapes();
    let mm: f64 = (0..6).map(|i| m * s[(i, 0)] * s[(i, 0)]).sum();
    assert!((mm - 1.0).abs() < 1e-12);
}

#[test]
fn free_free_box_has_six_rigid_modes_and_rejects_mass_damping() {
    let mut fe = FeModel::new("box");
    fe.add_box(
        &BoxMesh::new([0.0; 3], [0.2, 0.1, 0.1], [2, 1, 1], 1),
        Material::steel(),
    )
    .unwrap();
    let modal = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    assert_eq!(modal.rigid_mode_count(), 6);
    assert!(modal.omega()[6] > 2.0 * std::f64::consts::PI * 1000.0);
    fe.set_damping(Damping::Rayleigh { alpha: 1.0, beta: 0.0 }).unwrap();
    let e = modal_analysis(&fe, &ModalOptions::default()).unwrap_err();
    assert!(e.to_string().contains("rigid-body mode"), "{e}");
}

#[test]
fn massless_rotation_is_reported() {
    let mut fe = FeModel::new("bad");
    fe.add_node(1, [0.0; 3]).unwrap();
    fe.add_element(Element::Spring {
        a: 1,
        b: None,
        frame: EYE,
        stiffness: vec![1.0; 6],
        damping: vec![],
    })
    .unwrap();
    fe.add_element(Element::Mass {
        node: 1,
        mass: 1.0,
        inertia: [0.0; 3],
    })
    .unwrap();
    let e = modal_analysis(&fe, &ModalOptions::default()).unwrap_err();
    assert!(e.to_string().contains("1:rx"), "{e}");
}

#[test]
fn invalid_inputs_name_the_culprit() {
    let mut fe = FeModel::new("m");
    fe.add_node(1, [0.0; 3]).unwrap();
    assert!(fe.add_node(1, [1.0; 3]).unwrap_err().to_string().contains("node 1"));
    let e = fe
        .add_element(Element::Mass {
            node: 7,
            mass: 1.0,
            inertia: [0.0; 3],
        })
        .unwrap_err();
    assert!(e.to_string().contains("unknown node 7"), "{e}");
    assert!(Material::new(-1.0, 0.3, 1.0).is_err());
    assert!(fe.set_damping(Damping::Modal { zeta: 1.5 }).is_err());
}

/// Regression: faer 0.24's default divide-and-conquer eigensolver (n ≥ 128) returned eigenpairs
/// with 1e-4 relative residuals; modal analysis must be accurate to round-off at any size.
#[test]
fn modal_analysis_is_accurate_beyond_128_dofs() {
    let mut fe = FeModel::new("column");
    let mesh = BoxMesh::new([0.0; 3], [0.4, 0.4, 1.2], [3, 3, 8], 1);
    fe.add_box(&mesh, Material::cast_iron()).unwrap();
    let base: Vec<u64> = mesh.face(Face::ZMin).iter().map(|n| n.0).collect();
    fe.fix(&base, &Direction::TRANSLATIONS).unwrap();
    let modal = modal_analysis(&fe, &ModalOptions::default()).unwrap();
    let asm = fe.assemble().unwrap();
    assert!(asm.nfree() > 300);
    let phi = modal.restricted(asm.free.as_slice()).unwrap();
    let (k, m) = (asm.k_dense(), asm.m_dense());
    let (kp, mp) = (&k * phi.shapes(), &m * phi.shapes());
    for r in 0..modal.nmodes() {
        let l = modal.omega()[r].powi(2);
        let scale = (0..asm.nfree()).map(|i| kp[(i, r)].abs()).fold(0.0, f64::max);
        let res = (0..asm.nfree())
            .map(|i| (kp[(i, r)] - l * mp[(i, r)]).abs())
            .fold(0.0, f64::max);
        // Backward error of a stable symmetric solver: O(n ε κ(M)); 1e-9 leaves a wide margin.
        assert!(res <= 1e-9 * scale, "mode {r}: residual {:e}", res / scale);
    }
    // And the modal receptance equals the direct solve of the same model.
    let grid = rcsa_core::FrequencyGrid::from_hz(vec![40.0, 300.0, 1500.0]).unwrap();
    let dof = Dof::new(mesh.nearest([0.4, 0.4, 1.2]).0, Direction::Uy);
    let y = modal.receptance(&grid, &[dof]).unwrap();
    let direct = CoupledFeSystem::new(
        "column",
        &[Part::new(&fe).with_modal(&modal)],
        &[],
        &[],
        &DirectOptions::default(),
    )
    .unwrap()
    .frf(&grid, &[(0, dof)], &[(0, dof)])
    .unwrap();
    for f in 0..grid.len() {
        let (a, b) = (y.get(f, 0, 0), direct.get(f, 0, 0));
        assert!((a - b).norm() <= 1e-9 * b.norm(), "{} Hz: {a} vs {b}", grid.hz()[f]);
    }
}

#[test]
fn dashpot_enters_the_direct_reference_and_is_refused_by_modal_analysis() {
    let (m, k, c) = (3.0, 2e6, 150.0);
    let mut fe = FeModel::new("sdof");
    fe.add_node(1, [0.0; 3]).unwrap();
    fe.add_element(Element::Mass {
        node: 1,
        mass: m,
        inertia: [0.0; 3],
    })
    .unwrap();
    fe.add_element(Element::Spring {
        a: 1,
        b: None,
        frame: EYE,
        stiffness: vec![k; 3],
        damping: vec![c; 3],
    })
    .unwrap();
    let e = modal_analysis(&fe, &ModalOptions::default()).unwrap_err();
    assert!(e.to_string().contains("non-proportional"), "{e}");
    let grid = rcsa_core::FrequencyGrid::linear(10.0, 300.0, 9).unwrap();
    let dof = Dof::new(1, Direction::Uy);
    let sys = CoupledFeSystem::new("sdof", &[Part::new(&fe)], &[], &[], &DirectOptions::default()).unwrap();
    let y = sys.frf(&grid, &[(0, dof)], &[(0, dof)]).unwrap();
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let exact = rcsa_core::c64::new(k - w * w * m, w * c).inv();
        assert!((y.get(f, 0, 0) - exact).norm() <= 1e-12 * exact.norm());
    }
    let bad = Element::Spring {
        a: 1,
        b: None,
        frame: EYE,
        stiffness: vec![k; 3],
        damping: vec![c; 2],
    };
    assert!(fe.add_element(bad).unwrap_err().to_string().contains("dashpot"));
}
