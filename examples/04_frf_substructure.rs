//! Example 04: a substructure known by FRFs only. A spindle head is often bought in and known
//! from a modal test, not from a mesh. This example plays that test on the FE head of
//! `examples/machines/three_axis_column.yaml`: it writes the head's receptances at the nodes
//! the machine uses (four guide-block patches and the tool) as UFF 58 with a node CSV, as a
//! test lab would deliver them, references them from a copy of the machine file with
//! `frf: { file, nodes }`, and couples both machines at three z positions. With every FRF given
//! the two agree to the 13 digits UFF carries. A second copy of the test is written in the
//! lab's own axes (turned a quarter about z, as an accelerometer set-up often is) and placed
//! back by `file_frame: { rotation }`; it agrees as closely.
//!
//! Run: `cargo run --release --example 04_frf_substructure` (writes into `out/04_frf_head/`).
//!
//! Prints last `figure: worst difference to the FE head 5.9e-12 (FRF head), 5.9e-12 (lab axes)`
//! over the three positions. UFF carries 13 significant digits (5e-14) and the interface's
//! reciprocal condition is about 1e-4 at worst, so `tests/examples.rs` requires below 1e-9.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use rcsa::core::{Direction, Dof, FrfArray};
use rcsa::machine::build::in_region;
use rcsa::machine::load_machine;
use rcsa::machine::pose::Pose;
use rcsa::machine::stages::StageCache;
use rcsa::machine::Model;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. The FE machine, and its head's receptances written as a lab's modal test.
    let source = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/machines/three_axis_column.yaml");
    let dir = Path::new("out/04_frf_head");
    std::fs::create_dir_all(dir)?;
    let text = std::fs::read_to_string(source).map_err(|e| format!("{source}: {e}"))?;
    // 200 lines keep the FRF file small (about 12 MB); the machine file says 1000.
    let text = text.replace(
        "frequency: { start_hz: 5, stop_hz: 2000, lines: 1000 }",
        "frequency: { start_hz: 5, stop_hz: 2000, lines: 200 }",
    );
    let fe_path = dir.join("fe.yaml");
    std::fs::write(&fe_path, &text)?;
    let fe_name = fe_path.display().to_string();
    let fe_model = Model::build(load_machine(&text, &fe_name)?)?;
    let (fe, grid) = (fe_model.machine(), fe_model.grid().clone());

    // The "modal test": receptances at the guide-block patch nodes and the tool node, upper
    // triangle only (the reader fills reciprocals), in the head's own frame.
    let head = fe_model
        .substructures()
        .iter()
        .find(|s| s.name == "spindle_head")
        .ok_or("no spindle_head")?;
    let mut nodes: Vec<(u64, [f64; 3])> = Vec::new();
    for c in fe
        .file()
        .contacts
        .iter()
        .filter(|c| c.carriage.substructure == "spindle_head")
    {
        nodes.extend(head.solid_nodes.iter().filter(|n| in_region(&c.carriage.region, n.1)));
    }
    let tool = [0.0, 0.275, -0.18];
    let d2 = |x: [f64; 3]| (0..3).map(|a| (x[a] - tool[a]).powi(2)).sum::<f64>();
    nodes.push(
        *head
            .nodes
            .iter()
            .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
            .ok_or("no nodes")?,
    );
    let dofs: Vec<Dof> = nodes
        .iter()
        .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
        .collect();
    let y = head.modal.receptance(&grid, &dofs)?;
    let bytes = write_test(dir, "head", &y, &nodes, &IDENTITY)?;
    println!(
        "wrote {} FRFs at {} nodes × {} lines to {} ({:.1} MB) and head_nodes.csv",
        dofs.len() * (dofs.len() + 1) / 2,
        nodes.len(),
        grid.len(),
        dir.join("head.uff").display(),
        bytes as f64 / 1e6
    );
    // The lab's axes: x_lab = machine y, y_lab = −machine x (x_lab = LAB · x_machine).
    const LAB: [[f64; 3]; 3] = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    write_test(dir, "lab", &y.rotated(&LAB)?, &nodes, &LAB)?;
    println!("wrote the same test in the lab's axes to lab.uff and lab_nodes.csv");

    // The same machine with the head known by those FRFs only.
    let start = text.find("  - name: spindle_head\n").ok_or("no head entry")? + "  - name: spindle_head\n".len();
    let end = start + text[start..].find("  - name: saddle\n").ok_or("no saddle entry")?;
    let with_head = |file: &str, source: &str| -> Result<_, Box<dyn std::error::Error>> {
        let text = format!("{}{source}\n{}", &text[..start], &text[end..]);
        let path = dir.join(file);
        std::fs::write(&path, &text)?;
        let name = path.display().to_string();
        Ok((Model::build(load_machine(&text, &name)?)?, name))
    };
    let (frf, _) = with_head("frf.yaml", "    frf: { file: head.uff, nodes: head_nodes.csv }")?;
    // file_frame maps file coordinates to the head's frame: the transpose of LAB.
    let (lab, _) = with_head(
        "lab.yaml",
        "    frf: { file: lab.uff, nodes: lab_nodes.csv }\n    \
         file_frame: { rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]] }",
    )?;

    println!(
        "\n{:>6} {:>18} {:>18} {:>14} {:>14}",
        "z (m)", "FRF head", "lab axes", "FE head (ms)", "FRF head (ms)"
    );
    // 2. The three machines coupled at three positions, and compared.
    let (mut worst_frf, mut worst_lab) = (0.0f64, 0.0f64);
    for z in [0.1, 0.35, 0.6] {
        let pose = Pose::from([("x".into(), 0.0), ("y".into(), 0.0), ("z".into(), z)]);
        let run = |model: &Model| -> Result<_, Box<dyn std::error::Error>> {
            let t = Instant::now();
            let staged = model.couple(&pose, &StageCache::default())?;
            Ok((staged.receptance, staged.named, 1e3 * t.elapsed().as_secs_f64()))
        };
        let (a, named, ta) = run(&fe_model)?;
        let (b, _, tb) = run(&frf)?;
        let (c, _, _) = run(&lab)?;
        let labels: Vec<Dof> = named.iter().flat_map(|n| n.labels).collect();
        let worst = |b: &FrfArray| -> Result<f64, Box<dyn std::error::Error>> {
            let mut worst = 0.0f64;
            for f in 0..grid.len() {
                let scale = a.at(f).norm_max();
                for p in &labels {
                    for q in &labels {
                        worst = worst.max((a.get_by_label(f, p, q)? - b.get_by_label(f, p, q)?).norm() / scale);
                    }
                }
            }
            Ok(worst)
        };
        let (wb, wc) = (worst(&b)?, worst(&c)?);
        (worst_frf, worst_lab) = (worst_frf.max(wb), worst_lab.max(wc));
        println!("{z:>6.2} {wb:>18.2e} {wc:>18.2e} {ta:>14.1} {tb:>14.1}");
    }
    println!("\n(worst difference to the FE head, relative to each line's largest tool/workpiece receptance)");
    // 3. The figure the header states.
    println!("figure: worst difference to the FE head {worst_frf:.1e} (FRF head), {worst_lab:.1e} (lab axes)");
    Ok(())
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Writes a "modal test" as a lab delivers it: `{name}.uff` with the upper triangle of `y` (the
/// reader fills reciprocals) and `{name}_nodes.csv` with the nodes at `axes · x`. Returns the
/// UFF file's size in bytes.
fn write_test(
    dir: &Path,
    name: &str,
    y: &FrfArray,
    nodes: &[(u64, [f64; 3])],
    axes: &[[f64; 3]; 3],
) -> Result<usize, Box<dyn std::error::Error>> {
    let dofs = y.outputs().as_slice();
    let mut uff = String::new();
    let one = dir.join("one.uff");
    for (i, a) in dofs.iter().enumerate() {
        for b in &dofs[i..] {
            rcsa::io::write_uff58(&one, &y.select(&[*a], &[*b])?, ("Displacement", "m"))?;
            uff.push_str(&std::fs::read_to_string(&one)?);
        }
    }
    std::fs::remove_file(&one)?;
    std::fs::write(dir.join(format!("{name}.uff")), &uff)?;
    let mut csv = String::from("node,x,y,z\n");
    for (id, x) in nodes {
        let t: Vec<f64> = axes.iter().map(|r| (0..3).map(|k| r[k] * x[k]).sum()).collect();
        let _ = writeln!(csv, "{id},{:e},{:e},{:e}", t[0], t[1], t[2]);
    }
    std::fs::write(dir.join(format!("{name}_nodes.csv")), csv)?;
    Ok(uff.len())
}
