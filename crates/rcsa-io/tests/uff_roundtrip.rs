//! UFF write–read round trips: a modal model through datasets 2411 + 55, FRF arrays on linear
//! and logarithmic grids through dataset 58; values agree to the precision of each format.

use faer::Mat;
use rcsa_core::{Direction, Dof, DofSet, FrequencyGrid, FrfArray, ModalModel};
use rcsa_io::uff::{read_uff, DatasetData};
use rcsa_io::{write_uff55, write_uff58};

/// A scratch directory of one test, removed when the test ends (passed or failed).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rcsa-uff-{name}-"))
        .tempdir()
        .unwrap()
}

#[test]
fn modal_model_round_trips_through_55() {
    let nodes = vec![
        (7u64, [0.1, -0.25, 1.5]),
        (3, [1.0 / 3.0, 0.0, 2.0]),
        (11, [0.0, 0.3, -0.7]),
    ];
    let ids: Vec<u64> = nodes.iter().map(|n| n.0).collect();
    for dirs in [&Direction::TRANSLATIONS[..], &Direction::ALL[..]] {
        let dofs = DofSet::of_points(&ids, dirs, "m").unwrap();
        let n = dofs.len();
        let shapes = Mat::from_fn(n, 3, |i, r| ((i * 5 + r * 7) as f64 * 0.37).sin() * 0.2);
        let m = ModalModel::from_hz(
            "m",
            dofs,
            shapes,
            &[0.0, 123.456, 789.25],
            vec![0.0, 0.02, 0.05],
            vec![1.0, 2.0, 0.5],
        )
        .unwrap();
        let tmp = scratch("55");
        let dir = tmp.path();
        let path = dir.join("modes.uff");
        write_uff55(&path, &m, &nodes).unwrap();
        let sets = read_uff(&path).unwrap();
        assert_eq!(sets.iter().map(|d| d.kind).collect::<Vec<_>>(), [2411, 55, 55, 55]);
        let DatasetData::Nodes(read_nodes) = &sets[0].data else {
            panic!("2411 first")
        };
        for (a, b) in read_nodes.iter().zip(&nodes) {
            assert_eq!(a.label as u64, b.0);
            for k in 0..3 {
                // D25.16 keeps 17 digits.
                assert!((a.xyz[k] - b.1[k]).abs() <= 1e-15 * b.1[k].abs().max(1.0));
            }
        }
        for r in 0..3 {
            let DatasetData::DataAtNodes(d) = &sets[1 + r].data else {
                panic!("55")
            };
            assert_eq!(d.analysis_type, 2);
            assert_eq!(d.data_characteristic, if dirs.len() == 6 { 3 } else { 2 });
            let hz = m.omega()[r] / (2.0 * std::f64::consts::PI);
            // E13.5: six significant digits.
            assert!((d.frequency_hz.unwrap() - hz).abs() <= 5e-6 * hz.max(1e-30));
            assert!((d.modal_mass.unwrap() - m.modal_mass()[r]).abs() <= 5e-6 * m.modal_mass()[r]);
            assert!((d.viscous_damping.unwrap() - m.zeta()[r]).abs() <= 5e-6 * m.zeta()[r].max(1e-30));
            for (k, nv) in d.nodes.iter().enumerate() {
                assert_eq!(nv.label as u64, nodes[k].0);
                for (j, &dir_) in dirs.iter().enumerate() {
                    let want = m.shapes()[(m.dofs().position(&Dof::new(nodes[k].0, dir_)).unwrap(), r)];
                    assert!(
                        (nv.values[j].re - want).abs() <= 5e-6 * want.abs().max(1e-6),
                        "mode {r} node {k} {dir_}"
                    );
                }
            }
        }
    }
}

#[test]
fn frf_round_trips_through_58_on_linear_and_log_grids() {
    for (label, grid) in [
        ("linear", FrequencyGrid::linear(2.0, 500.0, 37).unwrap()),
        ("log", FrequencyGrid::logarithmic(2.0, 500.0, 37).unwrap()),
    ] {
        let outs = DofSet::new(
            vec![Dof::new(1, Direction::Ux), Dof::new(2_000_000, Direction::Rz)],
            "o",
        )
        .unwrap();
        let ins = DofSet::new(vec![Dof::new(5, Direction::Uy)], "i").unwrap();
        let data: Vec<rcsa_core::c64> = (0..grid.len() * 2)
            .map(|k| rcsa_core::c64::new((k as f64 * 0.71).sin() * 1e-7, (k as f64 * 0.37).cos() * -3e-8))
            .collect();
        let frf = FrfArray::from_data(grid.clone(), outs.clone(), ins.clone(), data).unwrap();
        let tmp = scratch(label);
        let dir = tmp.path();
        let path = dir.join("frf.uff");
        write_uff58(&path, &frf, ("Receptance", "m/N")).unwrap();
        let sets = read_uff(&path).unwrap();
        assert_eq!(sets.len(), 2, "{label}");
        for (o, set) in sets.iter().enumerate() {
            let DatasetData::Function(f) = &set.data else {
                panic!("58")
            };
            assert_eq!(f.function_type, 4);
            assert_eq!(f.ordinate_type, 6);
            let out = outs.get(o);
            assert_eq!(f.response, (out.point as i64, out.dir.index() as i64 + 1), "{label}");
            assert_eq!(f.reference, (5, 2));
            assert_eq!(f.ordinate.len(), grid.len());
            for k in 0..grid.len() {
                let want = frf.get(k, o, 0);
                // E20.12: 13 significant digits.
                assert!((f.ordinate[k] - want).norm() <= 1e-12 * want.norm(), "{label} line {k}");
                // Linear: min + k·step at 6 digits each; log: explicit E13.5 frequencies.
                assert!(
                    (f.abscissa[k] - grid.hz()[k]).abs() <= 1e-5 * grid.hz()[k],
                    "{label} f[{k}]"
                );
            }
        }
    }
}

/// A modal model written as UFF and read back as a substructure model (SI), and the same
/// file in millimetres (dataset 164, factor 1000 for length and force): coordinates and shapes
/// come back in SI.
#[test]
fn uff_modal_model_reads_back_in_si_units() {
    use rcsa_io::read_uff_modal;
    let nodes = vec![(1u64, [0.1, 0.0, 0.2]), (2, [0.3, 0.1, 0.0]), (4, [0.0, 0.5, 0.5])];
    let dofs = DofSet::of_points(&[1, 2, 4], &Direction::TRANSLATIONS, "m").unwrap();
    let shapes = Mat::from_fn(9, 2, |i, r| ((i + 3 * r) as f64 * 0.9).cos() * 0.1);
    let m = ModalModel::from_hz("m", dofs, shapes, &[55.5, 321.0], vec![0.01, 0.03], vec![1.0, 1.0]).unwrap();
    let tmp = scratch("modal");
    let dir = tmp.path();
    let si = dir.join("si.uff");
    write_uff55(&si, &m, &nodes).unwrap();
    let back = read_uff_modal(&si, "m", 0.02).unwrap();
    assert_eq!(back.model.dofs(), m.dofs());
    for (a, b) in back.nodes.iter().zip(&nodes) {
        assert_eq!(a.0, b.0);
        assert!((0..3).all(|k| (a.1[k] - b.1[k]).abs() < 1e-14));
    }
    for r in 0..2 {
        assert!((back.model.omega()[r] - m.omega()[r]).abs() <= 5e-6 * m.omega()[r]);
        assert!((back.model.zeta()[r] - m.zeta()[r]).abs() <= 5e-6 * m.zeta()[r]);
        for i in 0..9 {
            let (a, b) = (back.model.shapes()[(i, r)], m.shapes()[(i, r)]);
            assert!((a - b).abs() <= 5e-6 * b.abs().max(1e-6), "mode {r} row {i}");
        }
    }
    // Millimetres with millinewtons (mass unit kg) and with newtons (mass unit tonne): the
    // file holds coordinates × f_L, shapes × f_L·√(f_L/f_F), modal masses / (f_L/f_F).
    for (fl, ff) in [(1000.0f64, 1000.0f64), (1000.0, 1.0)] {
        let mass_scale = fl / ff;
        let file_nodes: Vec<(u64, [f64; 3])> = nodes.iter().map(|&(id, x)| (id, x.map(|v| v * fl))).collect();
        let file_model = ModalModel::new(
            "m",
            m.dofs().clone(),
            Mat::from_fn(9, 2, |i, r| m.shapes()[(i, r)] * fl * mass_scale.sqrt()),
            m.omega().to_vec(),
            m.zeta().to_vec(),
            vec![2.0 / mass_scale, 0.5 / mass_scale],
        )
        .unwrap();
        let path = dir.join(format!("units_{ff}.uff"));
        write_uff55(&path, &file_model, &file_nodes).unwrap();
        let units = format!(
            "    -1\n   164\n         5mm                           2\n{:>25.16E}{:>25.16E}{:>25.16E}\n    2.7315E+02\n    -1\n",
            fl, ff, 1.0
        );
        let body = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, format!("{units}{body}")).unwrap();
        let back = read_uff_modal(&path, "m", 0.02).unwrap();
        for (a, b) in back.nodes.iter().zip(&nodes) {
            assert!((0..3).all(|k| (a.1[k] - b.1[k]).abs() < 1e-12), "{a:?} vs {b:?}");
        }
        assert!((back.model.modal_mass()[0] - 2.0).abs() <= 1e-5 && (back.model.modal_mass()[1] - 0.5).abs() <= 1e-5);
        for r in 0..2 {
            for i in 0..9 {
                let (a, b) = (back.model.shapes()[(i, r)], m.shapes()[(i, r)]);
                assert!(
                    (a - b).abs() <= 5e-6 * b.abs().max(1e-6),
                    "f_L {fl}, f_F {ff}: mode {r} row {i}: {a} vs {b}"
                );
            }
        }
    }
}
