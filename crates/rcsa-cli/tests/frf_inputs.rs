//! The issue-32 rows about FRF files, through the CLI: a grid unequal to the run's, lines
//! outside the data with `interpolate: true`, a missing cross pair. `validate` must refuse each
//! (exit 2) with the message `run` would give, and accept the complete file.

mod common;

use std::path::Path;

use common::{rcsa, scratch, text};
use rcsa_core::{c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray};

/// A 0.4 m steel block clamped at its base, with a measured probe (one node, 50 mm above the
/// block's top face) held on the top face by a stiff joint. The probe's receptance is a 2 kg
/// mass on 1e7 N/m per direction, 2 % damped.
fn machine(frf_line: &str) -> String {
    format!(
        r#"
name: block with a measured probe
frequency: {{ start_hz: 10, stop_hz: 1000, lines: 100 }}
modal_damping: 0.02
substructures:
  - name: block
    fe:
      material: steel
      boxes:
        - {{ origin: [0, 0, 0], size: [0.4, 0.4, 0.4], divisions: [2, 2, 2] }}
      fixed:
        - {{ min: [0, 0, 0], max: [0.4, 0.4, 0] }}
    modes: {{ up_to_hz: 20000, residual: true }}
  - name: probe
{frf_line}
axes: []
kinematics:
  - {{ substructure: block }}
  - {{ substructure: probe, parent: block }}
points:
  - {{ name: tip, substructure: probe, near: {{ at: [0.2, 0.2, 0.45], tolerance: 0.001 }} }}
contacts:
  - name: mount
    carriage: {{ substructure: probe, region: {{ min: [0.2, 0.2, 0.45], max: [0.2, 0.2, 0.45] }} }}
    track: {{ substructure: block, region: {{ min: [0, 0, 0.4], max: [0.4, 0.4, 0.4] }} }}
    window: {{ min: [0, 0, 0.4], max: [0.4, 0.4, 0.4] }}
    joint: {{ directions: [{{ stiffness: 1.0e9 }}, {{ stiffness: 1.0e9 }}, {{ stiffness: 1.0e9 }}] }}
outputs:
  - {{ name: tip, point: tip, directions: [x, y, z] }}
positions:
  list: [{{}}]
"#
    )
}

const PROBE: &str = "    frf: { file: probe.uff, nodes: probe_nodes.csv }";
const PROBE_INTERPOLATED: &str = "    frf: { file: probe.uff, nodes: probe_nodes.csv, interpolate: true }";

/// Writes the probe's receptance on `grid` (every pair, or the diagonal only) and its node.
fn write_probe(dir: &Path, grid: &FrequencyGrid, diagonal_only: bool) {
    let dofs = Dof::of_point(7, &Direction::TRANSLATIONS);
    let set = DofSet::new(dofs.clone(), "probe").unwrap();
    let mut y = FrfArray::zeros(grid.clone(), set.clone(), set);
    let (m, k, zeta) = (2.0, 1.0e7, 0.02);
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let h = c64::new(k - w * w * m, 2.0 * zeta * w * (k * m).sqrt()).inv();
        for d in 0..3 {
            y.at_mut(f)[(d, d)] = h;
        }
    }
    let path = dir.join("probe.uff");
    if diagonal_only {
        let mut all = String::new();
        for d in &dofs {
            let one = y.select(&[*d], &[*d]).unwrap();
            rcsa_io::write_uff58(&path, &one, ("Displacement", "m")).unwrap();
            all.push_str(&std::fs::read_to_string(&path).unwrap());
        }
        std::fs::write(&path, all).unwrap();
    } else {
        rcsa_io::write_uff58(&path, &y, ("Displacement", "m")).unwrap();
    }
    std::fs::write(dir.join("probe_nodes.csv"), "node,x,y,z\n7,0.2,0.2,0.45\n").unwrap();
}

/// `rcsa validate` of `yaml` in `dir`: exit code and output.
fn validate(dir: &Path, yaml: &str) -> (Option<i32>, String) {
    let path = dir.join("probe.yaml");
    std::fs::write(&path, yaml).unwrap();
    let o = rcsa(&["validate", path.to_str().unwrap()], dir);
    let t = text(&o);
    assert!(!t.contains("panicked"), "{t}");
    (o.status.code(), t)
}

#[test]
fn validate_checks_an_frf_files_grid_range_and_pairs() {
    let tmp = scratch("frf-inputs");
    let dir = tmp.path();
    let run_grid = FrequencyGrid::linear(10.0, 1000.0, 100).unwrap();
    // The complete file on the run's grid is valid.
    write_probe(dir, &run_grid, false);
    let (code, t) = validate(dir, &machine(PROBE));
    assert_eq!(code, Some(0), "{t}");
    assert!(t.contains("probe (FRFs at 3 DOFs, 100 lines)"), "{t}");
    // Held at one point in three translations, the probe may turn about that point, and only that.
    assert!(
        t.contains("substructure `probe` floats in rx, ry, rz: no contact holds these rigid motions (about its contacts' centre (0.2, 0.2, 0.45)"),
        "{t}"
    );
    // Another grid: named, with the way out.
    write_probe(dir, &FrequencyGrid::linear(10.0, 1000.0, 50).unwrap(), false);
    let (code, t) = validate(dir, &machine(PROBE));
    assert_eq!(code, Some(2), "{t}");
    for m in ["substructures[1].frf", "50 lines from 10 to 1000", "interpolate: true"] {
        assert!(t.contains(m), "expected `{m}` in: {t}");
    }
    // Interpolated, but the run's lines reach below the data.
    write_probe(dir, &FrequencyGrid::linear(20.0, 1000.0, 50).unwrap(), false);
    let (code, t) = validate(dir, &machine(PROBE_INTERPOLATED));
    assert_eq!(code, Some(2), "{t}");
    for m in ["substructures[1].frf.interpolate", "10 Hz lies outside"] {
        assert!(t.contains(m), "expected `{m}` in: {t}");
    }
    // The diagonal alone: the first missing cross pair is named, with the way out.
    write_probe(dir, &run_grid, true);
    let (code, t) = validate(dir, &machine(PROBE));
    assert_eq!(code, Some(2), "{t}");
    for m in ["has no FRF between", "7:ux", "7:uy", "cross_estimate"] {
        assert!(t.contains(m), "expected `{m}` in: {t}");
    }
}
