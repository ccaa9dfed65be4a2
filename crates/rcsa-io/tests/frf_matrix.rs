//! Measured receptance matrices from UFF 58 and CSV: round trips through rcsa's own writer,
//! the conversions (accelerance, negative directions, units) and the errors for bad files.

use std::fmt::Write as _;

use rcsa_core::{c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray};
use rcsa_io::{read_frf_matrix, write_uff58};

/// A scratch directory of one test, removed when the test ends (passed or failed).
fn dir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rcsa-frf-matrix-{name}-"))
        .tempdir()
        .unwrap()
}

/// A 2-DOF receptance-like array (not symmetric, so reciprocity filling shows).
fn sample() -> FrfArray {
    let grid = FrequencyGrid::linear(10.0, 400.0, 40).unwrap();
    let dofs = DofSet::new(vec![Dof::new(3, Direction::Ux), Dof::new(8, Direction::Uz)], "s").unwrap();
    let mut a = FrfArray::zeros(grid.clone(), dofs.clone(), dofs);
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let h = c64::new(1.0, 0.0) / c64::new(1e6 - 2.0 * w * w, 40.0 * w);
        let mut m = a.at_mut(f);
        m[(0, 0)] = h;
        m[(0, 1)] = h * 0.3;
        m[(1, 0)] = h * 0.3;
        m[(1, 1)] = h * 0.7 + c64::new(1e-9, 0.0);
    }
    a
}

fn worst(a: &FrfArray, b: &FrfArray, i: usize, j: usize) -> f64 {
    (0..a.grid().len())
        .map(|f| (a.get(f, i, j) - b.get(f, i, j)).norm() / b.get(f, i, j).norm())
        .fold(0.0, f64::max)
}

#[test]
fn uff58_round_trip_and_reciprocity() {
    let tmp = dir("uff");
    let d = tmp.path();
    let a = sample();
    let path = d.join("frfs.uff");
    write_uff58(&path, &a, ("Displacement", "m")).unwrap();
    let m = read_frf_matrix(&path).unwrap();
    assert_eq!(m.frf.outputs(), a.outputs());
    assert_eq!(m.measured_count(), 4);
    for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        // E20.12 keeps 13 significant digits.
        assert!(worst(&m.frf, &a, i, j) < 1e-11, "{i}/{j}");
    }
    // Only one of the cross pair written: the other is its reciprocal.
    let upper = a
        .select(&[Dof::new(3, Direction::Ux)], &[Dof::new(8, Direction::Uz)])
        .unwrap();
    let path = d.join("one_cross.uff");
    write_uff58(&path, &upper, ("Displacement", "m")).unwrap();
    let m = read_frf_matrix(&path).unwrap();
    assert_eq!(m.measured, vec![false, true, true, false]);
    assert_eq!(m.frf.get(5, 0, 1), m.frf.get(5, 1, 0));
}

#[test]
fn accelerance_negative_directions_and_units_convert_to_si_receptance() {
    let tmp = dir("conv");
    let d = tmp.path();
    let a = sample();
    // The same data as accelerance −ω²Y in mm/s²/N, with node 8's z DOF (as response and as
    // reference) along −z.
    let mut acc = a.clone();
    for f in 0..acc.grid().len() {
        let w = acc.grid().omega(f);
        let mut m = acc.at_mut(f);
        for i in 0..2 {
            for j in 0..2 {
                let sign = if (i == 1) != (j == 1) { -1.0 } else { 1.0 };
                m[(i, j)] *= -w * w * 1000.0 * sign;
            }
        }
    }
    let path = d.join("acc.uff");
    write_uff58(&path, &acc, ("Acceleration", "mm/s^2")).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::from("    -1\n   164\n         2mm (milli-newton)     2\n");
    out.push_str("  1.00000000000000E+03  1.00000000000000E+00  1.00000000000000E+00\n");
    out.push_str("  2.73150000000000E+02\n    -1\n");
    for line in text.lines() {
        // Record 9 kind 8 → 12 (acceleration); direction +3 → −3 at node 8.
        let l = line
            .replace(
                "         8    0    0    0 Acceleration",
                "        12    0    0    0 Acceleration",
            )
            .replace("         8   3", "         8  -3");
        let _ = writeln!(out, "{l}");
    }
    std::fs::write(&path, out).unwrap();
    let m = read_frf_matrix(&path).unwrap();
    for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        assert!(worst(&m.frf, &a, i, j) < 1e-10, "{i}/{j}: {}", worst(&m.frf, &a, i, j));
    }
}

#[test]
fn csv_reads_and_bad_files_name_the_culprit() {
    let tmp = dir("csv");
    let d = tmp.path();
    let a = sample();
    let mut csv = String::from("frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im\n");
    for (i, o) in a.outputs().iter().enumerate() {
        for (j, r) in a.inputs().iter().enumerate() {
            for f in 0..a.grid().len() {
                let v = a.get(f, i, j);
                let _ = writeln!(
                    csv,
                    "{},{},{},{},{},{:e},{:e}",
                    a.grid().hz()[f],
                    o.point,
                    o.dir,
                    r.point,
                    r.dir,
                    v.re,
                    v.im
                );
            }
        }
    }
    let path = d.join("frfs.csv");
    std::fs::write(&path, &csv).unwrap();
    let m = read_frf_matrix(&path).unwrap();
    for (i, j) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        assert!(worst(&m.frf, &a, i, j) < 1e-15, "{i}/{j}");
    }
    let error = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        read_frf_matrix(&p).unwrap_err().to_string()
    };
    let e = error("header.csv", "f,a,b\n1,2,3\n");
    assert!(
        e.contains("header.csv") && e.contains("line 1") && e.contains("header must be"),
        "{e}"
    );
    let e = error("dir.csv", &csv.replacen(",uz,", ",uw,", 1));
    assert!(e.contains("`uw` is not ux"), "{e}");
    // The last FRF one line short.
    let short: String = csv.lines().take(csv.lines().count() - 1).collect::<Vec<_>>().join("\n") + "\n";
    let e = error("short.csv", &short);
    assert!(e.contains("every FRF must share one grid"), "{e}");
    // A frequency repeated within one FRF is not a grid.
    let dup = format!("{csv}{}\n", csv.lines().nth(1).unwrap());
    let e = error("dup.csv", &dup);
    assert!(e.contains("dup.csv") && e.contains("share one grid"), "{e}");
    // A NaN: the writer refuses it, and a UFF file carrying one (hand-edited) is refused on
    // reading, naming the FRF and the dataset.
    let mut nan = a.clone();
    nan.at_mut(0)[(1, 1)] = c64::new(f64::NAN, 0.0);
    let e = write_uff58(&d.join("nan.uff"), &nan, ("Displacement", "m"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("FRF 8:uz/8:uz") && e.contains("not finite at 10 Hz"), "{e}");
    assert!(!d.join("nan.uff").exists());
    let p = d.join("ok.uff");
    write_uff58(&p, &a, ("Displacement", "m")).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let last_record = text.rfind("    58\n").unwrap();
    let data_at = last_record + text[last_record..].match_indices('\n').nth(11).unwrap().0 + 1;
    let mut broken = text.clone();
    broken.replace_range(data_at..data_at + 20, &format!("{:>20}", "NaN"));
    let e = error("nan.uff", &broken);
    assert!(
        e.contains("nan.uff") && e.contains("dataset 58") && e.contains("8:uz/8:uz is not finite at 10 Hz"),
        "{e}"
    );
    // The same FRF twice in a UFF file.
    let p = d.join("once.uff");
    write_uff58(&p, &a, ("Displacement", "m")).unwrap();
    let once = std::fs::read_to_string(&p).unwrap();
    let e = error("twice.uff", &format!("{once}{once}"));
    assert!(
        e.contains("twice.uff") && e.contains("FRF 3:ux/3:ux given twice (first at line"),
        "{e}"
    );
    // Many FRFs between distinct DOFs: a small file asking for a huge square matrix.
    let mut many = String::from("frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im\n");
    for k in 0..30_000 {
        for hz in [1.0, 2.0, 3.0, 4.0] {
            let _ = writeln!(many, "{hz},{k},ux,{},uy,1e-6,0", k + 1_000_000);
        }
    }
    let e = error("many.csv", &many);
    assert!(
        e.contains("many.csv") && e.contains("60000 DOFs") && e.contains("limit 8 GB"),
        "{e}"
    );
    let e = error("frfs.txt", "x");
    assert!(e.contains("must end in .uff"), "{e}");
    // A UFF whose record 10 is not force.
    let p = d.join("bad.uff");
    write_uff58(&p, &a, ("Displacement", "m")).unwrap();
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("        13    0    0    0 Force", "        14    0    0    0 Force");
    let e = error("bad.uff", &text);
    assert!(
        e.contains("bad.uff") && e.contains("dataset 58") && e.contains("not force (13)"),
        "{e}"
    );
}
