//! Issue 3 check (b): FBS with each file's retained modes alone against direct assembly of the
//! full-order models with the same idealisation, per output direction and frequency band; the
//! error must fall when the retained modes are doubled (truncation is the only difference), and
//! fall further with the file's modes and the residual flexibility of the others, as the files
//! ask (`modes: { …, residual: true }`). Run with `--nocapture` to print the table recorded in
//! docs/verification.md.

use std::path::Path;

use rcsa_core::FrequencyGrid;
use rcsa_machine::build::build_all;
use rcsa_machine::load_machine;
use rcsa_machine::pose::couple_at_pose;
use rcsa_machine::verify::direct_at_pose;

#[test]
fn truncation_error_falls_with_doubled_modes_and_with_residual_flexibility() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines");
    let bands = [
        ("5–300 Hz", 5.0, 300.0),
        ("300–1000 Hz", 300.0, 1000.0),
        ("1000–2000 Hz", 1000.0, 2000.0),
    ];
    let grid = FrequencyGrid::from_hz(vec![40.0, 120.0, 250.0, 450.0, 700.0, 950.0, 1300.0, 1800.0]).unwrap();
    println!("| machine | pose | band | the file's modes alone (x / y / z) | doubled (x / y / z) | the file's modes + residual, as the file asks (x / y / z) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for name in ["three_axis_column.yaml", "five_axis_trunnion.yaml", "gantry.yaml"] {
        let residual_text = std::fs::read_to_string(dir.join(name)).unwrap();
        // The same file with its modes alone.
        let text = residual_text.replace(", residual: true }", " }");
        let m = load_machine(&text, name).unwrap();
        let base: Vec<_> = build_all(&m).unwrap();
        assert_eq!(
            residual_text.matches("modes: { up_to_hz:").count(),
            m.file().substructures.len(),
            "{name}: every substructure selects its modes by `up_to_hz`"
        );
        let with_residual = build_all(&load_machine(&residual_text, name).unwrap()).unwrap();
        assert!(
            with_residual.iter().all(|s| s.modal.residual().is_some()),
            "{name}: every substructure asks for residual flexibility"
        );
        let mut doubled = base.clone();
        for (s, spec) in doubled.iter_mut().zip(&m.file().substructures) {
            let limit = spec
                .modes
                .as_ref()
                .and_then(|x| x.up_to_hz)
                .expect("examples select modes by frequency");
            s.modal = s.full_modal.modes_up_to_hz(2.0 * limit);
        }
        for t in [0.0, 1.0] {
            // Every axis at the same end of its range, rotary ones included.
            let pose = rcsa_machine::pose::pose_at(&m, t);
            let direct = direct_at_pose(&m, &base, &pose, &grid, m.named_ids().next().unwrap()).unwrap();
            let err = |subs: &[_]| {
                let c = couple_at_pose(&m, subs, &pose, &grid).unwrap();
                let labels = c.point_dofs[0];
                bands.map(|(_, lo, hi)| {
                    [0, 1, 2].map(|d| {
                        (0..grid.len())
                            .filter(|&f| grid.hz()[f] >= lo && grid.hz()[f] < hi)
                            .map(|f| {
                                let (a, b) = (
                                    c.coupled.receptance.get_by_label(f, &labels[d], &labels[d]).unwrap(),
                                    direct.get(f, d, d),
                                );
                                (a - b).norm() / b.norm()
                            })
                            .fold(0.0, f64::max)
                    })
                })
            };
            let (e1, e2, e3) = (err(&base), err(&doubled), err(&with_residual));
            for (b, (band, _, _)) in bands.iter().enumerate() {
                let fmt = |e: [f64; 3]| format!("{:.1e} / {:.1e} / {:.1e}", e[0], e[1], e[2]);
                println!(
                    "| {name} | {} | {band} | {} | {} | {} |",
                    if t == 0.0 { "axes at min" } else { "axes at max" },
                    fmt(e1[b]),
                    fmt(e2[b]),
                    fmt(e3[b])
                );
            }
            let worst = |e: [[f64; 3]; 3]| e.iter().flatten().copied().fold(0.0, f64::max);
            assert!(
                worst(e2) < worst(e1),
                "{name} at {pose:?}: doubling the modes did not reduce the error ({:e} → {:e})",
                worst(e1),
                worst(e2)
            );
            // The residual makes the static compliance of the dropped modes exact; what is left
            // is their dynamic share, (ω/ω_r)² of it, at most (2 kHz / 5 kHz)² = 0.16 of their
            // share of |G|, and in these models a few per cent at most (3.7e-2 measured).
            assert!(
                worst(e3) < worst(e2) && worst(e3) < 0.1,
                "{name} at {pose:?}: the residual flexibility did not reduce the error below the doubled \
                 modes' ({:e} with the residual, {:e} doubled)",
                worst(e3),
                worst(e2)
            );
        }
    }
}
