//! Substructures from files: the example's column exported from its FE model as the JSON
//! modal format, as UFF (2411 + 55) and as Matrix Market stiffness and mass (also meshed finely
//! enough for the sparse solver, turned into another frame, with residual flexibility), then
//! referenced from the YAML, gives the same machine response as the FE-sourced column; bad
//! references name the YAML path and the data file.

mod common;

use common::{worst_difference_at, worst_entry_difference};
use std::path::Path;

use rcsa_core::FrequencyGrid;
use rcsa_machine::build::{build_all, Substructure};
use rcsa_machine::plan::plan;
use rcsa_machine::pose::pose_at;
use rcsa_machine::stages::StageCache;
use rcsa_machine::Model;
use rcsa_machine::{load_machine, Machine};

/// A machine written to `dir/file` and built from there (so relative data paths resolve).
struct Built {
    m: Machine,
    subs: Vec<Substructure>,
    name: String,
}

fn build_at(dir: &Path, file: &str, text: &str) -> Built {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let name = path.to_str().unwrap().to_string();
    let m = load_machine(text, &name).unwrap();
    let subs = build_all(&m).unwrap();
    Built { m, subs, name }
}

/// Worst difference between two machines' named-point receptances at pose fraction `t`,
/// relative to the first's largest entry per line.
fn worst_difference(a: &Built, b: &Built, t: f64) -> f64 {
    let grid = FrequencyGrid::from_hz(vec![40.0, 250.0, 900.0]).unwrap();
    let run = |x: &Built| {
        let pose = pose_at(&x.m, t);
        Model::new(x.m.clone(), x.subs.to_vec(), plan(&x.m).unwrap(), grid.clone())
            .and_then(|model| model.couple(&pose, &StageCache::default()))
            .map(|s| (s.receptance, s.named))
            .unwrap()
    };
    let ((ga, named), (gb, _)) = (run(a), run(b));
    let labels: Vec<_> = named.iter().flat_map(|n| n.labels).collect();
    worst_difference_at(&gb, &ga, &labels)
}

const COLUMN_FE: &str = "    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [4, 2, 12] }
    modes: { up_to_hz: 6000 }";

/// The three-axis example with its modes alone: these tests compare file-sourced columns with
/// the FE one, mode for mode, and turn residual flexibility on where they test it.
fn example() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace(", residual: true }", " }");
    assert!(
        text.contains(COLUMN_FE),
        "the example's column changed; update this test"
    );
    text
}

/// A scratch directory of one test, removed when the test ends (passed or failed).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rcsa-modal-file-{name}-"))
        .tempdir()
        .unwrap()
}

#[test]
fn exported_column_reproduces_the_fe_column() {
    let tmp = scratch("roundtrip");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example());
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    // Export every mode of the FE column; the YAML's selection picks the same ones again.
    rcsa_io::write_modal_json(&dir.join("column.modal.json"), &column.full_modal, &column.nodes).unwrap();
    let text = example().replace(
        COLUMN_FE,
        "    modal: { json: column.modal.json }\n    modes: { up_to_hz: 6000 }",
    );
    let file = build_at(dir, "file.yaml", &text);
    let column2 = file.subs.iter().find(|s| s.name == "column").unwrap();
    assert!(column2.fe.is_none());
    assert_eq!(column2.modal.nmodes(), column.modal.nmodes());
    for t in [0.0, 1.0] {
        // Shapes round-trip exactly; frequencies through Hz by a few ulps.
        let worst = worst_difference(&fe, &file, t);
        assert!(worst <= 1e-11, "t = {t}: {worst:e}");
    }
}

#[test]
fn bad_modal_references_name_the_path() {
    let tmp = scratch("errors");
    let dir = tmp.path();
    let yaml = dir.join("m.yaml");
    let name = yaml.to_str().unwrap().to_string();
    let build = |source: &str| {
        let text = example().replace(COLUMN_FE, source);
        match load_machine(&text, &name) {
            Err(e) => e.to_string(),
            Ok(m) => build_all(&m).err().map(|e| e.to_string()).unwrap_or_default(),
        }
    };
    let e = build("    modal: { json: missing.json }");
    assert!(
        e.contains("substructures[1].modal.json") && e.contains("missing.json"),
        "{e}"
    );
    std::fs::write(dir.join("short.json"), r#"{"format": "rcsa-modal-1", "dofs_per_node": 3, "nodes": [{"id": 1, "position": [0, 0, 0]}], "modes": [{"frequency_hz": 10, "shape": [1, 0]}]}"#).unwrap();
    let e = build("    modal: { json: short.json }");
    assert!(
        e.contains("substructures[1].modal.json") && e.contains("short.json") && e.contains("modes[0].shape"),
        "{e}"
    );
    let e = build("    modal: { json: short.json }\n    modes: { count: 5 }");
    assert!(e.contains("substructures[1].modal.json"), "{e}");
    std::fs::write(
        dir.join("one.json"),
        r#"{"format": "rcsa-modal-1", "dofs_per_node": 3, "nodes": [{"id": 1, "position": [0, 0, 0]}], "modes": [{"frequency_hz": 10, "shape": [1, 0, 0]}]}"#,
    )
    .unwrap();
    let e = build("    modal: { json: one.json }\n    modes: { count: 5 }");
    assert!(
        e.contains("substructures[1].modes.count") && e.contains("asks for 5 modes") && e.contains("has 1"),
        "{e}"
    );
    let both = format!("{COLUMN_FE}\n    modal: {{ json: one.json }}");
    let e = build(&both);
    assert!(e.contains("substructures[1].modal") && e.contains("not both"), "{e}");
    let e = build("    modal: { uff: a.uff, json: b.json }");
    assert!(
        e.contains("substructures[1].modal") && e.contains("`uff: PATH` or `json: PATH` (one)"),
        "{e}"
    );
    let e = build("    modes: { up_to_hz: 6000 }");
    assert!(
        e.contains("substructures[1]") && e.contains("needs a source: `fe`, `modal`, `matrices` or `frf`"),
        "{e}"
    );
}

/// The same column through UFF (datasets 2411 + 55, written by `rcsa_io::write_uff55`): the
/// machine response matches the FE-sourced one to the six digits UFF 55 keeps.
#[test]
fn column_from_uff_reproduces_the_fe_column() {
    let tmp = scratch("uff");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example());
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    rcsa_io::write_uff55(&dir.join("column.uff"), &column.full_modal, &column.nodes).unwrap();
    let text = example().replace(
        COLUMN_FE,
        "    modal: { uff: column.uff }\n    modes: { up_to_hz: 6000 }",
    );
    let uff = build_at(dir, "uff.yaml", &text);
    assert_eq!(uff.subs[1].modal.nmodes(), column.modal.nmodes());
    // E13.5 keeps 6 significant digits of shapes and frequencies.
    let worst = worst_difference(&fe, &uff, 0.5);
    assert!(worst <= 1e-4, "UFF column vs FE column: {worst:e}");
}

/// The column's own stiffness and mass exported as Matrix Market files with a DOF map and node
/// coordinates (as ANSYS or Abaqus would hand them over), referenced with `matrices:`: the same
/// modal analysis runs on them, so the machine response equals the FE-sourced one to round-off;
/// broken matrix inputs name the YAML path and the file.
/// Writes `asm`'s stiffness and mass as `K.mtx` and `M.mtx` (Matrix Market, symmetric lower
/// triangle, duplicates summed), its free DOFs as `dofs.csv` and `nodes` as `nodes.csv`.
fn write_matrices(dir: &Path, asm: &rcsa_fe::Assembled, nodes: &[(u64, [f64; 3])]) {
    use std::fmt::Write as _;
    let n = asm.nfree();
    let mtx = |t: &[(usize, usize, f64)]| {
        let mut map = std::collections::BTreeMap::new();
        for &(i, j, v) in t {
            if i >= j {
                *map.entry((j, i)).or_insert(0.0) += v;
            }
        }
        let mut s = format!(
            "%%MatrixMarket matrix coordinate real symmetric\n% exported for a test\n{n} {n} {}\n",
            map.len()
        );
        for ((j, i), v) in map {
            let _ = writeln!(s, "{} {} {v:e}", i + 1, j + 1);
        }
        s
    };
    std::fs::write(dir.join("K.mtx"), mtx(&asm.k)).unwrap();
    std::fs::write(dir.join("M.mtx"), mtx(&asm.m)).unwrap();
    let mut dofs = String::from("row,node,direction\n");
    for (r, d) in asm.free.iter().enumerate() {
        let _ = writeln!(dofs, "{},{},{}", r + 1, d.point, d.dir);
    }
    std::fs::write(dir.join("dofs.csv"), dofs).unwrap();
    let mut text = String::from("node,x,y,z\n");
    for (id, x) in nodes {
        let _ = writeln!(text, "{id},{:e},{:e},{:e}", x[0], x[1], x[2]);
    }
    std::fs::write(dir.join("nodes.csv"), text).unwrap();
}

#[test]
fn column_from_matrix_market_reproduces_the_fe_column() {
    let tmp = scratch("mtx");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example());
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    let asm = column.fe.as_ref().unwrap().assemble().unwrap();
    let n = asm.nfree();
    write_matrices(dir, &asm, &column.nodes);
    let source = "    matrices: { stiffness: K.mtx, mass: M.mtx, dofs: dofs.csv, nodes: nodes.csv }\n    modes: { up_to_hz: 6000 }";
    let text = example().replace(COLUMN_FE, source);
    let mtx = build_at(dir, "mtx.yaml", &text);
    assert_eq!(mtx.subs[1].modal.nmodes(), column.modal.nmodes());
    // Same matrices and solver; only eigenvector signs and the order of equal sums differ.
    let worst = worst_difference(&fe, &mtx, 0.5);
    assert!(worst <= 1e-9, "matrix-market column vs FE column: {worst:e}");
    // Both with the residual flexibility of the modes above 6 kHz (the matrices are solved
    // densely, so every mode left out is known).
    let residual = |text: &str| {
        text.replace(
            "    modes: { up_to_hz: 6000 }",
            "    modes: { up_to_hz: 6000, residual: true }",
        )
    };
    let fe_r = build_at(dir, "fe_r.yaml", &residual(&example()));
    let mtx_r = build_at(dir, "mtx_r.yaml", &residual(&text));
    assert!(mtx_r.subs[1].modal.residual().is_some());
    let worst = worst_difference(&fe_r, &mtx_r, 0.5);
    assert!(
        worst <= 1e-9,
        "matrix-market column vs FE column, with residuals: {worst:e}"
    );
    let name = mtx.name.as_str();

    // Broken inputs.
    let broken = |file: &str, content: &str, expect: &str| {
        std::fs::write(dir.join(file), content).unwrap();
        let e = build_all(&load_machine(&text, name).unwrap())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains(expect) && e.contains(file),
            "{file}: expected `{expect}` in: {e}"
        );
    };
    let k_text = std::fs::read_to_string(dir.join("K.mtx")).unwrap();
    broken(
        "K.mtx",
        "%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n",
        "only `coordinate`",
    );
    broken(
        "K.mtx",
        &k_text.replacen(&format!("{n} {n} "), &format!("{n} {n} 1"), 1),
        "announces",
    );
    std::fs::write(dir.join("K.mtx"), &k_text).unwrap();
    broken("dofs.csv", "row,node,direction\n1,1,ux\n", "has no DOF");
    // A size line of 10¹² rows: refused from the DOF map's length, before anything of that
    // size is allocated (this aborted the process before).
    let m_text = std::fs::read_to_string(dir.join("M.mtx")).unwrap();
    let huge = "%%MatrixMarket matrix coordinate real symmetric\n1000000000000 1000000000000 1\n1 1 1.0\n";
    std::fs::write(dir.join("K.mtx"), huge).unwrap();
    std::fs::write(dir.join("M.mtx"), huge).unwrap();
    broken("dofs.csv", "row,node,direction\n1,1,ux\n", "matrix row 2 has no DOF");
    broken(
        "dofs.csv",
        "row,node,direction\n1,1,ux\n2,1,uy\n1,1,uz\n",
        "line 4: row 1 mapped twice",
    );
    std::fs::write(dir.join("K.mtx"), &k_text).unwrap();
    std::fs::write(dir.join("M.mtx"), &m_text).unwrap();
}

/// Data written in another frame and numbering (rotated 90° about z, shifted, node ids as the
/// file has them) placed back with `file_frame` (rotation, translation, node-id offset): the
/// machine response equals the FE-sourced one; a matrix that is not a rotation is refused.
#[test]
fn file_frame_places_data_from_another_frame() {
    use faer::Mat;
    use rcsa_core::ModalModel;
    let tmp = scratch("frame");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example());
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    // Substructure frame = R · file frame + t, so the file holds Rᵀ (x − t) and Rᵀ u.
    let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let t = [0.5, -0.25, 0.1];
    let to_file = |v: [f64; 3]| [0, 1, 2].map(|i| (0..3).map(|k| r[k][i] * v[k]).sum::<f64>());
    let nodes: Vec<(u64, [f64; 3])> = column
        .nodes
        .iter()
        .map(|&(id, x)| (id, to_file([x[0] - t[0], x[1] - t[1], x[2] - t[2]])))
        .collect();
    let full = &column.full_modal;
    let dofs = full.dofs();
    let shapes = Mat::from_fn(dofs.len(), full.nmodes(), |i, mode| {
        let d = dofs.get(i);
        let base = if d.dir.is_rotation() { 3 } else { 0 };
        let v = [0, 1, 2].map(|b| {
            let label = rcsa_core::Dof::new(d.point, rcsa_core::Direction::from_index(base + b).unwrap());
            dofs.position(&label).map_or(0.0, |row| full.shapes()[(row, mode)])
        });
        to_file(v)[d.dir.index() - base]
    });
    let in_file = ModalModel::new(
        "column",
        dofs.clone(),
        shapes,
        full.omega().to_vec(),
        full.zeta().to_vec(),
        full.modal_mass().to_vec(),
    )
    .unwrap();
    rcsa_io::write_modal_json(&dir.join("turned.json"), &in_file, &nodes).unwrap();
    let source = "    modal: { json: turned.json }\n    file_frame: { rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]], translation: [0.5, -0.25, 0.1], node_offset: 5000 }\n    modes: { up_to_hz: 6000 }";
    let placed = build_at(dir, "placed.yaml", &example().replace(COLUMN_FE, source));
    assert!(placed.subs[1].nodes.iter().all(|n| n.0 > 5000));
    let worst = worst_difference(&fe, &placed, 0.5);
    assert!(worst <= 1e-10, "placed column vs FE column: {worst:e}");
    // With the residual flexibility of the modes above 6 kHz on both: formed from the file's
    // modes in the file's frame, it is turned into the machine's with the shapes.
    let with_residual = |text: String| {
        text.replace(
            "    modes: { up_to_hz: 6000 }",
            "    modes: { up_to_hz: 6000, residual: true }",
        )
    };
    let fe_r = build_at(dir, "fe_r.yaml", &with_residual(example()));
    let placed_r = build_at(
        dir,
        "placed_r.yaml",
        &with_residual(example().replace(COLUMN_FE, source)),
    );
    assert!(placed_r.subs[1].modal.residual().is_some());
    let worst = worst_difference(&fe_r, &placed_r, 0.5);
    assert!(worst <= 1e-10, "placed column vs FE column, with residuals: {worst:e}");
    // And the residual does change the response (it is not lost on the way).
    let change = worst_difference(&fe, &fe_r, 0.5);
    assert!(change > 1e-3, "the residual changed the response by only {change:e}");

    let bad = example().replace(
        COLUMN_FE,
        &source.replace(
            "[[0, -1, 0], [1, 0, 0], [0, 0, 1]]",
            "[[1, 1, 0], [0, 1, 0], [0, 0, 1]]",
        ),
    );
    let e = load_machine(&bad, "bad.yaml").unwrap_err().to_string();
    assert!(
        e.contains("substructures[1].file_frame.rotation") && e.contains("not a rotation"),
        "{e}"
    );
}

/// A column fine enough for the sparse eigensolver, exported as Matrix Market in another frame
/// and numbering (K and M turned by Rᵀ per node, coordinates Rᵀ (x − t)) and placed back with
/// `file_frame`: with `residual: true` its residual is formed by static solves in the file's
/// frame at the nodes the contacts use in the machine's, and turned with the shapes; the
/// machine response equals the FE-sourced fine column's with its residual.
#[test]
fn sparse_matrix_market_column_with_residual_through_file_frame() {
    let tmp = scratch("sparse-mtx");
    let dir = tmp.path();
    let fine = |text: String| {
        text.replace(
            "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000 }",
            "divisions: [4, 2, 24] }\n    modes: { up_to_hz: 6000, residual: true }",
        )
    };
    let fe = build_at(dir, "fe.yaml", &fine(example()));
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    let asm = column.fe.as_ref().unwrap().assemble().unwrap();
    assert!(asm.nfree() >= rcsa_fe::SPARSE_FROM);
    assert!(column.modal.residual().is_some());
    let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let t = [0.5, -0.25, 0.1];
    // u_body = R u_file per node, so K_file = Rᵀ K R block by block.
    let row = |point: u64, dir: usize| {
        asm.free
            .position(&rcsa_core::Dof::new(
                point,
                rcsa_core::Direction::from_index(dir).unwrap(),
            ))
            .unwrap()
    };
    let turn = |trip: &[(usize, usize, f64)]| {
        let mut out = Vec::with_capacity(9 * trip.len());
        for &(i, j, v) in trip {
            let (di, dj) = (asm.free.get(i), asm.free.get(j));
            let (a, b) = (di.dir.index(), dj.dir.index());
            for c in 0..3 {
                for d in 0..3 {
                    let w = r[a][c] * v * r[b][d];
                    if w != 0.0 {
                        out.push((row(di.point, c), row(dj.point, d), w));
                    }
                }
            }
        }
        out
    };
    let turned = rcsa_fe::Assembled {
        k: turn(&asm.k),
        m: turn(&asm.m),
        ..asm.clone()
    };
    let to_file = |v: [f64; 3]| [0, 1, 2].map(|i| (0..3).map(|k| r[k][i] * v[k]).sum::<f64>());
    let nodes: Vec<(u64, [f64; 3])> = column
        .nodes
        .iter()
        .map(|&(id, x)| (id, to_file([x[0] - t[0], x[1] - t[1], x[2] - t[2]])))
        .collect();
    write_matrices(dir, &turned, &nodes);
    let fe_column = "    fe:\n      material: cast_iron\n      boxes:\n        - { origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [4, 2, 24] }\n    modes: { up_to_hz: 6000, residual: true }";
    let source = "    matrices: { stiffness: K.mtx, mass: M.mtx, dofs: dofs.csv, nodes: nodes.csv }\n    file_frame: { rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]], translation: [0.5, -0.25, 0.1], node_offset: 5000 }\n    modes: { up_to_hz: 6000, residual: true }";
    let text = fine(example());
    assert!(text.contains(fe_column));
    let placed = build_at(dir, "placed.yaml", &text.replace(fe_column, source));
    let column_placed = &placed.subs[1];
    assert_eq!(column_placed.modal.dofs().len(), column.modal.dofs().len());
    assert!(column_placed.modal.dofs().iter().all(|d| d.point > 5000));
    for t in [0.0, 1.0] {
        // The same matrices in turned coordinates, solved sparse again: the modes and residuals
        // agree to the solver's accuracy (as in sparse_substructure.rs; measured 8.4e-11).
        let worst = worst_difference(&fe, &placed, t);
        assert!(worst <= 1e-8, "placed sparse column vs FE column at t = {t}: {worst:e}");
    }
}

/// A modal file of more DOFs than a residual may be formed at densely (here 8 019, against
/// `RESIDUAL_DOF_LIMIT` = 6 000): keeping part of its modes with `residual: true` forms the
/// residual of the others at the contacts' DOFs only, which equals the sum over those modes.
#[test]
fn large_modal_file_keeps_part_of_its_modes_with_a_residual() {
    let tmp = scratch("large");
    let dir = tmp.path();
    let fine = example().replace(
        "divisions: [4, 2, 12] }\n    modes: { up_to_hz: 6000 }",
        "divisions: [8, 8, 32] }\n    modes: { count: 80 }",
    );
    let fe = build_at(dir, "fe.yaml", &fine);
    let column = fe.subs.iter().find(|s| s.name == "column").unwrap();
    let n = column.full_modal.dofs().len();
    assert!(n > rcsa_machine::build::RESIDUAL_DOF_LIMIT, "{n} DOFs");
    rcsa_io::write_modal_json(&dir.join("column.modal.json"), &column.full_modal, &column.nodes).unwrap();
    let text = fine.replace(
        "    fe:\n      material: cast_iron\n      boxes:\n        - { origin: [-0.2, 0.4, 0.0], size: [0.4, 0.4, 1.2], divisions: [8, 8, 32] }\n    modes: { count: 80 }",
        "    modal: { json: column.modal.json }\n    modes: { count: 40, residual: true }",
    );
    let file = build_at(dir, "file.yaml", &text);
    let from_file = &file.subs[1];
    let at: Vec<_> = from_file.modal.dofs().iter().copied().collect();
    // The rails' 2 × 33 nodes and the bolted base's 9 × 9, two of them on both.
    assert_eq!(at.len(), (2 * 33 + 9 * 9 - 2) * 3);
    assert_eq!(from_file.modal.nmodes(), 40);
    let dropped: Vec<usize> = (40..80).collect();
    let want = column
        .full_modal
        .restricted(&at)
        .unwrap()
        .static_flexibility(&dropped)
        .unwrap();
    let got = from_file.modal.residual().unwrap();
    let (err, scale) = worst_entry_difference(got, want.as_ref());
    // The file holds the shapes exactly and the frequencies through Hz (a few ulps).
    assert!(err <= 1e-12 * scale, "residual differs by {err:e} of {scale:e}");

    // The bolted base's carriage region grown to the whole column: every one of its 8 019 DOFs
    // is then used, past the dense residual's limit, and the build says which substructure.
    let bolts = "carriage: { substructure: column, region: { min: [-0.2, 0.4, 0.0], max: [0.2, 0.8, 0.0] } }";
    assert!(text.contains(bolts));
    let whole = text.replace(
        bolts,
        "carriage: { substructure: column, region: { min: [-0.2, 0.4, 0.0], max: [0.2, 0.8, 1.2] } }",
    );
    let path = dir.join("whole.yaml");
    std::fs::write(&path, &whole).unwrap();
    let name = path.to_str().unwrap().to_string();
    let m = load_machine(&whole, &name).unwrap();
    let e = build_all(&m).unwrap_err().to_string();
    assert!(
        e.contains("substructures[1].modes.residual")
            && e.contains(&format!("use {n} of its DOFs"))
            && e.contains("at most 6000"),
        "{e}"
    );
}

const BED_FE: &str = "    fe:
      material: cast_iron
      boxes:
        - { origin: [-0.6, -0.6, -0.3], size: [1.2, 1.4, 0.3], divisions: [6, 7, 2] }
      fixed:
        - { min: [-0.6, -0.6, -0.3], max: [0.6, 0.8, -0.3] }
    modes: { up_to_hz: 6000 }";

/// Node ids are the files' own, however large: the bed and the column from modal files
/// numbered from 1, from 10⁶ and from 5·10⁷ (industrial FE exports number far above 10⁶) give
/// the same receptances. Both are tracks carried as nodal DOFs between stages (the z blocks and
/// the y guides couple after their track was merged), where node ids of two bodies meet in one
/// result.
#[test]
fn node_ids_of_any_size_give_the_same_receptances() {
    let tmp = scratch("large-ids");
    let dir = tmp.path();
    let base = example();
    assert!(base.contains(BED_FE), "the example's bed changed; update this test");
    let fe = build_at(dir, "fe.yaml", &base);
    for name in ["bed", "column"] {
        let s = fe.subs.iter().find(|s| s.name == name).unwrap();
        rcsa_io::write_modal_json(&dir.join(format!("{name}.json")), &s.full_modal, &s.nodes).unwrap();
    }
    let source = |name: &str, offset: u64| {
        format!("    modal: {{ json: {name}.json }}\n    file_frame: {{ node_offset: {offset} }}\n    modes: {{ up_to_hz: 6000 }}")
    };
    for (bed, column) in [
        (0, 0),
        (1_000_000, 0),
        (50_000_000, 0),
        (0, 50_000_000),
        (50_000_000, 49_999_000),
    ] {
        let text = base
            .replace(BED_FE, &source("bed", bed))
            .replace(COLUMN_FE, &source("column", column));
        let file = build_at(dir, "ids.yaml", &text);
        assert!(file.subs[0].nodes.iter().all(|n| n.0 > bed) && file.subs[1].nodes.iter().all(|n| n.0 > column));
        for t in [0.0, 0.5, 1.0] {
            let worst = worst_difference(&fe, &file, t);
            assert!(
                worst <= 1e-11,
                "bed from {bed}, column from {column}, t = {t}: {worst:e}"
            );
        }
    }
}
