//! Bounded mutation test of the text readers a machine description points at: Matrix Market
//! stiffness and mass, the DOF map and node CSVs, long-format FRF CSV and the JSON modal
//! format. Each original is valid and read first; then every mutant (see `mutants`) must give
//! a result or an error naming the file, never a panic, and finish promptly, so that a count of
//! 10¹² in a size line cannot make a reader reserve memory for it. Deterministic.

mod mutants;

use std::path::Path;
use std::time::{Duration, Instant};

use faer::Mat;
use rcsa_core::{Direction, DofSet, ModalModel};
use rcsa_io::{read_dof_map, read_frf_matrix, read_matrix_market, read_modal_json, read_nodes_csv, write_modal_json};

use mutants::mutants;

const MATRIX: &str = "%%MatrixMarket matrix coordinate real symmetric
% a four-DOF chain, lower triangle
4 4 7
1 1 2.0e6
2 1 -1.0e6
2 2 2.0e6
3 2 -1.0e6
3 3 2.0e6
4 3 -1.0e6
4 4 1.0e6
";

const DOF_MAP: &str = "row,node,direction\n1,1,ux\n2,1,uy\n3,2,ux\n4,2,rz\n";

const NODES: &str = "node,x,y,z\n1,0.0,0.0,0.0\n2,0.1,0.0,0.25\n3,-0.5,1e-3,2\n";

/// Two DOFs, all four pairs, on six lines.
fn frf_csv() -> String {
    let mut s = String::from("frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im\n");
    for f in 1..=6 {
        let hz = 50.0 * f as f64;
        for (rn, rd) in [(3, "ux"), (8, "uz")] {
            for (qn, qd) in [(3, "ux"), (8, "uz")] {
                s.push_str(&format!("{hz},{rn},{rd},{qn},{qd},{:e},{:e}\n", 1e-7 / hz, -2e-8 / hz));
            }
        }
    }
    s
}

fn modal_json(dir: &Path) -> Vec<u8> {
    let nodes = vec![(7, [0.0, 0.0, 0.0]), (3, [0.1, 0.0, 0.2])];
    let dofs = DofSet::of_points(&[7, 3], &Direction::TRANSLATIONS, "m").unwrap();
    let shapes = Mat::from_fn(6, 3, |i, r| ((i * 7 + r * 3) as f64 * 0.731).sin());
    let m = ModalModel::from_hz(
        "m",
        dofs,
        shapes,
        &[0.0, 120.0, 455.0],
        vec![0.0, 0.02, 0.03],
        vec![1.0, 2.5, 0.7],
    )
    .unwrap();
    let path = dir.join("original.json");
    write_modal_json(&path, &m, &nodes).unwrap();
    std::fs::read(&path).unwrap()
}

/// Reads `original` and then each of its mutants through `read`, from a file called `name`.
/// Returns (mutants, rejected).
fn survive(dir: &Path, name: &str, original: &[u8], read: impl Fn(&Path) -> Result<(), String>) -> (usize, usize) {
    let path = dir.join(name);
    std::fs::write(&path, original).unwrap();
    read(&path).unwrap_or_else(|e| panic!("{name}: the original is refused: {e}"));
    let shown = path.display().to_string();
    let mut seed = 0x7e47_2026u64 ^ name.len() as u64;
    let (mut total, mut rejected) = (0, 0);
    for (what, m) in mutants(original, &mut seed) {
        std::fs::write(&path, &m).unwrap();
        let started = Instant::now();
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&path))) {
            Err(_) => panic!("{name}, {what}: the reader panicked"),
            Ok(Err(e)) => {
                rejected += 1;
                assert!(e.contains(&shown), "{name}, {what}: error does not name the file: {e}");
            }
            Ok(Ok(())) => {}
        }
        let took = started.elapsed();
        assert!(took < Duration::from_secs(2), "{name}, {what}: took {took:?}");
        total += 1;
    }
    eprintln!("{name}: {total} mutants, {rejected} rejected with an error, none panicked");
    (total, rejected)
}

#[test]
fn mutated_text_inputs_never_panic_or_hang() {
    let tmp = tempfile::Builder::new().prefix("rcsa-io-mutation-").tempdir().unwrap();
    let dir = tmp.path();
    let err = |e: rcsa_io::IoError| e.to_string();
    let results = [
        survive(dir, "K.mtx", MATRIX.as_bytes(), |p| {
            read_matrix_market(p).map(|_| ()).map_err(err)
        }),
        // The map is read against the matrices' size, as a machine description's loader does,
        // and against a mutated size line of 10¹² rows, which no map of this file can fill.
        survive(dir, "dofs.csv", DOF_MAP.as_bytes(), |p| {
            assert!(read_dof_map(p, 1_000_000_000_000).is_err());
            read_dof_map(p, 4).map(|_| ()).map_err(err)
        }),
        survive(dir, "nodes.csv", NODES.as_bytes(), |p| {
            read_nodes_csv(p).map(|_| ()).map_err(err)
        }),
        survive(dir, "frf.csv", frf_csv().as_bytes(), |p| {
            read_frf_matrix(p).map(|_| ()).map_err(err)
        }),
        survive(dir, "modal.json", &modal_json(dir), |p| {
            read_modal_json(p, "m", 0.02).map(|_| ()).map_err(err)
        }),
    ];
    for (name, (total, rejected)) in ["K.mtx", "dofs.csv", "nodes.csv", "frf.csv", "modal.json"]
        .iter()
        .zip(results)
    {
        // Truncations alone break most of a file's mutants, so a reader that accepted nearly
        // everything would not be reading.
        assert!(
            total >= 150 && rejected >= 20,
            "{name}: {total} mutants, {rejected} rejected"
        );
    }
}
