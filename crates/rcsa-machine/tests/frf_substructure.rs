//! A substructure known by FRFs only: the example's spindle head replaced by its receptances
//! at the nodes its points and contacts use (written as UFF 58 plus a node CSV, as a modal
//! test would give them) couples to the same machine response as the FE-sourced head; grid
//! mismatches, missing FRFs and bad estimate settings are reported by name; patches use whichever
//! translations the file has, in its own axes.

mod common;

use common::worst_difference_at;
use std::fmt::Write as _;
use std::path::Path;

use rcsa_core::{Direction, Dof, FrequencyGrid};
use rcsa_machine::build::{build_all, in_region, Substructure};
use rcsa_machine::plan::plan;
use rcsa_machine::pose::pose_at;
use rcsa_machine::stages::StageCache;

use rcsa_machine::{load_machine, Machine, Model};

struct Built {
    m: Machine,
    subs: Vec<Substructure>,
}

fn build_at(dir: &Path, file: &str, text: &str) -> std::result::Result<Built, String> {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let name = path.to_str().unwrap().to_string();
    let m = load_machine(text, &name).map_err(|e| e.to_string())?;
    let subs = build_all(&m).map_err(|e| e.to_string())?;
    Ok(Built { m, subs })
}

fn grid() -> FrequencyGrid {
    FrequencyGrid::from_hz(vec![40.0, 250.0, 900.0]).unwrap()
}

fn couple(x: &Built, t: f64, grid: &FrequencyGrid) -> std::result::Result<(rcsa_core::FrfArray, Vec<Dof>), String> {
    let pose = pose_at(&x.m, t);
    let (g, named) = Model::new(x.m.clone(), x.subs.to_vec(), plan(&x.m).unwrap(), grid.clone())
        .and_then(|model| model.couple(&pose, &StageCache::default()))
        .map(|s| (s.receptance, s.named))
        .map_err(|e| e.to_string())?;
    Ok((g, named.iter().flat_map(|n| n.labels).collect()))
}

/// Worst difference of the named-point receptances at pose fraction `t`, relative to the
/// first machine's largest entry per line.
fn worst_difference(a: &Built, b: &Built, t: f64) -> f64 {
    let ((ga, labels), (gb, _)) = (couple(a, t, &grid()).unwrap(), couple(b, t, &grid()).unwrap());
    worst_difference_at(&gb, &ga, &labels)
}

fn example() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/three_axis_column.yaml");
    std::fs::read_to_string(path).unwrap()
}

/// The example with the spindle head's source replaced by `source` (YAML lines).
fn with_head(source: &str) -> String {
    let text = example();
    let start = text.find("  - name: spindle_head\n").expect("head in the example") + "  - name: spindle_head\n".len();
    let end = text[start..].find("  - name: saddle\n").expect("saddle after the head") + start;
    format!("{}{source}\n{}", &text[..start], &text[end..])
}

/// A scratch directory of one test, removed when the test ends (passed or failed).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("rcsa-frf-sub-{name}-"))
        .tempdir()
        .unwrap()
}

/// Writes the FE head's receptances at the nodes the machine uses (carriage patches and the
/// tool) to `head.uff` and `head_nodes.csv`: all of them, or (with `keep`) one of each
/// reciprocal pair that `keep` accepts. Returns the tool node.
fn export_head(dir: &Path, fe: &Built, keep: Option<&dyn Fn(Dof, Dof) -> bool>, on: &FrequencyGrid) -> u64 {
    let head = fe.subs.iter().find(|s| s.name == "spindle_head").unwrap();
    let mut nodes: Vec<(u64, [f64; 3])> = Vec::new();
    for c in
        fe.m.file()
            .contacts
            .iter()
            .filter(|c| c.carriage.substructure == "spindle_head")
    {
        nodes.extend(head.solid_nodes.iter().filter(|n| in_region(&c.carriage.region, n.1)));
    }
    let tool = [0.0, 0.275, -0.18];
    let d2 = |x: [f64; 3]| (0..3).map(|a| (x[a] - tool[a]).powi(2)).sum::<f64>();
    let tip = *head.nodes.iter().min_by(|a, b| d2(a.1).total_cmp(&d2(b.1))).unwrap();
    nodes.push(tip);
    let dofs: Vec<Dof> = nodes
        .iter()
        .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
        .collect();
    let y = head.modal.receptance(on, &dofs).unwrap();
    if let Some(keep) = keep {
        // The upper triangle (reciprocity fills the rest), as far as `keep` allows.
        let mut text = String::new();
        for (i, a) in dofs.iter().enumerate() {
            for b in &dofs[i..] {
                if !keep(*a, *b) {
                    continue;
                }
                let one = y.select(&[*a], &[*b]).unwrap();
                let p = dir.join("one.uff");
                rcsa_io::write_uff58(&p, &one, ("Displacement", "m")).unwrap();
                text.push_str(&std::fs::read_to_string(&p).unwrap());
            }
        }
        std::fs::write(dir.join("head.uff"), text).unwrap();
    } else {
        rcsa_io::write_uff58(&dir.join("head.uff"), &y, ("Displacement", "m")).unwrap();
    }
    write_nodes(&dir.join("head_nodes.csv"), nodes);
    tip.0
}

/// Writes a `node,x,y,z` CSV.
fn write_nodes(path: &Path, nodes: impl IntoIterator<Item = (u64, [f64; 3])>) {
    let mut csv = String::from("node,x,y,z\n");
    for (id, x) in nodes {
        let _ = writeln!(csv, "{id},{:e},{:e},{:e}", x[0], x[1], x[2]);
    }
    std::fs::write(path, csv).unwrap();
}

const HEAD_FRF: &str = "    frf: { file: head.uff, nodes: head_nodes.csv }";

#[test]
fn frf_only_head_reproduces_the_fe_head() {
    let tmp = scratch("same");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example()).unwrap();
    export_head(dir, &fe, None, &grid());
    let frf = build_at(dir, "frf.yaml", &with_head(HEAD_FRF)).unwrap();
    let head = frf.subs.iter().find(|s| s.name == "spindle_head").unwrap();
    assert!(head.frf.is_some() && head.modal.nmodes() == 0);
    for t in [0.0, 0.5, 1.0] {
        // UFF's E20.12 keeps 13 digits; the coupling loses about two of them.
        let d = worst_difference(&fe, &frf, t);
        assert!(d < 1e-9, "pose fraction {t}: FRF-only head differs by {d:e}");
    }
}

#[test]
fn frf_only_head_errors_name_grid_pairs_and_settings() {
    let tmp = scratch("errors");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example()).unwrap();
    export_head(dir, &fe, None, &grid());
    let frf = build_at(dir, "frf.yaml", &with_head(HEAD_FRF)).unwrap();
    // Another grid without `interpolate`.
    let other = FrequencyGrid::from_hz(vec![50.0, 300.0]).unwrap();
    let e = couple(&frf, 0.5, &other).unwrap_err();
    assert!(
        e.contains("substructures[2].frf")
            && e.contains("3 lines from 40 to 900 Hz")
            && e.contains("interpolate: true"),
        "{e}"
    );
    // With it, lines inside the data's range interpolate, and lines outside it are refused.
    let interp = build_at(
        dir,
        "interp.yaml",
        &with_head("    frf: { file: head.uff, nodes: head_nodes.csv, interpolate: true }"),
    )
    .unwrap();
    couple(&interp, 0.5, &other).unwrap();
    let e = couple(&interp, 0.5, &FrequencyGrid::from_hz(vec![20.0]).unwrap()).unwrap_err();
    assert!(
        e.contains("substructures[2].frf.interpolate") && e.contains("20 Hz lies outside"),
        "{e}"
    );
    // A missing cross FRF (neither way) is named, with the way out.
    let head = fe.subs.iter().find(|s| s.name == "spindle_head").unwrap();
    let first = head
        .solid_nodes
        .iter()
        .find(|n| in_region(&fe.m.file().contacts[0].carriage.region, n.1))
        .unwrap()
        .0;
    let gap = (Dof::new(first, Direction::Ux), Dof::new(first, Direction::Uz));
    let tmp2 = scratch("gap");
    let dir2 = tmp2.path();
    export_head(dir2, &fe, Some(&|a, b| (a, b) != gap && (b, a) != gap), &grid());
    let holed = build_at(dir2, "frf.yaml", &with_head(HEAD_FRF)).unwrap();
    let e = couple(&holed, 0.5, &grid()).unwrap_err();
    assert!(
        e.contains("has no FRF between") && e.contains(&format!("{first}:ux")) && e.contains("cross_estimate"),
        "{e}"
    );
    // UFF keeps 6 digits of each abscissa: data written on a grid of 1000/3 Hz steps read back
    // a little off it and still count as that grid, without `interpolate`.
    let tmp3 = scratch("digits");
    let dir3 = tmp3.path();
    let thirds = FrequencyGrid::linear(1000.0 / 3.0, 2000.0, 6).unwrap();
    export_head(dir3, &fe, None, &thirds);
    let digits = build_at(dir3, "frf.yaml", &with_head(HEAD_FRF)).unwrap();
    let stored = digits.subs[2].frf.as_ref().unwrap().receptance.grid().hz()[0];
    assert!(
        stored != thirds.hz()[0] && (stored - thirds.hz()[0]).abs() < 1e-3,
        "{stored}"
    );
    let (g, _) = couple(&digits, 0.5, &thirds).unwrap();
    let (reference, _) = couple(&fe, 0.5, &thirds).unwrap();
    let d = (0..thirds.len())
        .map(|f| (g.at(f) - reference.at(f)).norm_max() / reference.at(f).norm_max())
        .fold(0.0, f64::max);
    assert!(d < 1e-9, "{d:e}");
    // No coordinates anywhere.
    let e = build_at(dir, "nonodes.yaml", &with_head("    frf: { file: head.uff }"))
        .err()
        .unwrap();
    assert!(
        e.contains("substructures[2].frf.nodes") && e.contains("no node coordinates"),
        "{e}"
    );
    // Settings that cannot work are refused at validation, by path.
    let e = build_at(
        dir,
        "bad.yaml",
        &with_head(
            "    frf: { file: head.uff, nodes: head_nodes.csv, cross_estimate: { modes_hz: [], references: [{ node: 1, direction: uq }] } }\n    modes: { count: 3 }",
        ),
    )
    .err()
    .unwrap();
    for want in [
        "substructures[2].modes",
        "no modes to select",
        "substructures[2].frf.cross_estimate.modes_hz",
        "substructures[2].frf.cross_estimate.references[0].direction",
    ] {
        assert!(e.contains(want), "missing `{want}` in: {e}");
    }
    let e = build_at(
        dir,
        "two.yaml",
        &with_head(&format!("{HEAD_FRF}\n    modal: {{ json: x.json }}")),
    )
    .err()
    .unwrap();
    assert!(e.contains("substructures[2].frf") && e.contains("not both"), "{e}");
}

/// `cross_estimate` in the YAML: a head exported with only its direct FRFs and the tool's row
/// (a fixed-reference test) is completed by the eqs. 7–11 estimate exactly as the core function
/// completes the file's matrix, with the substructure's damping and the listed reference.
#[test]
fn cross_estimate_in_the_yaml_completes_the_matrix_like_the_core_estimate() {
    let tmp = scratch("estimate");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example()).unwrap();
    let tool = export_head(dir, &fe, None, &grid());
    let reference = Dof::new(tool, Direction::Uy);
    export_head(
        dir,
        &fe,
        Some(&|a, b| a == b || a == reference || b == reference),
        &grid(),
    );
    let source = format!(
        "    modal_damping: 0.03\n    frf:\n      file: head.uff\n      nodes: head_nodes.csv\n      cross_estimate: {{ modes_hz: [120, 480], references: [{{ node: {tool}, direction: uy }}] }}"
    );
    let est = build_at(dir, "est.yaml", &with_head(&source)).unwrap();
    let head = est.subs.iter().find(|s| s.name == "spindle_head").unwrap();
    let data = head.frf.as_ref().unwrap();
    assert!(data.estimated && data.measured.iter().all(|&m| m));
    let file = rcsa_io::read_frf_matrix(&dir.join("head.uff")).unwrap();
    assert!(file.measured.iter().any(|&m| !m), "the export left cross terms out");
    let w: Vec<f64> = [120.0, 480.0].iter().map(|f| 2.0 * std::f64::consts::PI * f).collect();
    let direct =
        rcsa_core::estimate_cross_receptances(&file.frf, &file.measured, &[reference], &w, &[0.03, 0.03]).unwrap();
    assert_eq!(data.receptance, direct.receptance);
    // The completed head couples (the staged path needs every pair).
    couple(&est, 0.5, &grid()).unwrap();
    // Without the estimate the same file is refused, naming a missing pair.
    let plain = build_at(dir, "plain.yaml", &with_head(HEAD_FRF)).unwrap();
    let e = couple(&plain, 0.5, &grid()).unwrap_err();
    assert!(e.contains("has no FRF between") && e.contains("cross_estimate"), "{e}");
}

/// `file_frame` on FRF data: the head's FRFs and nodes written in a frame turned 90° about z
/// and shifted, placed back by rotation and translation with a node offset of 5000 (points and
/// contacts find nodes by geometry, so the ids only have to agree between FRFs and nodes: an
/// offset applied to one and not the other fails), give the FE-sourced machine response.
#[test]
fn file_frame_places_frf_data_written_in_another_frame() {
    let tmp = scratch("frame");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example()).unwrap();
    export_head(dir, &fe, None, &grid());
    let data = rcsa_io::read_frf_matrix(&dir.join("head.uff")).unwrap();
    // x_machine = R x_file + t, so the file holds x_file = Rᵀ (x − t) and Rᵀ Y R.
    let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let rt = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let t = [0.3, -0.2, 0.05];
    rcsa_io::write_uff58(
        &dir.join("head.uff"),
        &data.frf.rotated(&rt).unwrap(),
        ("Displacement", "m"),
    )
    .unwrap();
    let nodes = rcsa_io::read_nodes_csv(&dir.join("head_nodes.csv")).unwrap();
    write_nodes(
        &dir.join("head_nodes.csv"),
        nodes.into_iter().map(|(id, x)| {
            let d = [x[0] - t[0], x[1] - t[1], x[2] - t[2]];
            (id, std::array::from_fn(|i| (0..3).map(|k| rt[i][k] * d[k]).sum()))
        }),
    );
    let frame = |extra: &str| format!("{HEAD_FRF}\n    file_frame: {{ rotation: {r:?}, translation: {t:?}{extra} }}");
    let placed = build_at(dir, "frf.yaml", &with_head(&frame(", node_offset: 5000"))).unwrap();
    assert!(placed.subs[2].solid_nodes.iter().all(|n| n.0 > 5000));
    for tp in [0.0, 1.0] {
        let d = worst_difference(&fe, &placed, tp);
        assert!(d < 1e-9, "pose fraction {tp}: placed FRF head differs by {d:e}");
    }
    // Without the rotation the data sit turned: the tool point is no longer where the machine
    // file says.
    let unturned = build_at(
        dir,
        "plain.yaml",
        &with_head(&format!("{HEAD_FRF}\n    file_frame: {{ translation: {t:?} }}")),
    );
    let e = unturned
        .and_then(|u| couple(&u, 0.5, &grid()).map(|_| worst_difference(&fe, &u, 0.5)))
        .unwrap_err();
    assert!(
        e.contains("points[0].near") && e.contains("beyond the tolerance"),
        "{e}"
    );
    let e = build_at(
        dir,
        "huge.yaml",
        &with_head(&frame(", node_offset: 18446744073709551615")),
    )
    .err()
    .unwrap();
    assert!(
        e.contains("substructures[2].file_frame.node_offset") && e.contains("overflows"),
        "{e}"
    );
}

/// Writes `full` (machine axes) turned into file axes by `rt` (x_file = rt · x), keeping only
/// the file DOFs `keep` accepts, as `head.uff`.
fn write_channels(dir: &Path, full: &rcsa_core::FrfArray, rt: &[[f64; 3]; 3], keep: &dyn Fn(Dof) -> bool) {
    let turned = full.rotated(rt).unwrap();
    let dofs: Vec<Dof> = turned.outputs().iter().copied().filter(|d| keep(*d)).collect();
    let subset = turned.select(&dofs, &dofs).unwrap();
    rcsa_io::write_uff58(&dir.join("head.uff"), &subset, ("Displacement", "m")).unwrap();
}

#[test]
fn patches_use_whichever_translations_the_file_has() {
    let tmp = scratch("channels");
    let dir = tmp.path();
    let fe = build_at(dir, "fe.yaml", &example()).unwrap();
    let tool = export_head(dir, &fe, None, &grid());
    let full = rcsa_io::read_frf_matrix(&dir.join("head.uff")).unwrap().frf;
    // Uniaxial and biaxial sensors on the guide-block patches: uy missing at every other node,
    // ux at every third; the tool node keeps all three.
    let mut patch_nodes: Vec<u64> = full.outputs().iter().map(|d| d.point).filter(|&n| n != tool).collect();
    patch_nodes.dedup();
    let rank = |n: u64| patch_nodes.iter().position(|&p| p == n);
    let missing = |n: u64, machine_dir: Direction| match rank(n) {
        Some(i) => (machine_dir == Direction::Uy && i % 2 == 0) || (machine_dir == Direction::Ux && i % 3 == 0),
        None => false,
    };
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    write_channels(dir, &full, &identity, &|d| !missing(d.point, d.dir));
    let partial = build_at(dir, "frf.yaml", &with_head(HEAD_FRF)).unwrap();
    let head = &partial.subs[2].frf.as_ref().unwrap().receptance;
    assert!(head.outputs().len() < full.outputs().len());
    // The same sensors, recorded in axes turned a quarter about z (file x = machine y, file
    // y = −machine x) and placed back by `file_frame`: the fit must see the same directions.
    let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let rt = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let tmp2 = scratch("channels-turned");
    let dir2 = tmp2.path();
    let machine_dir = |d: Direction| match d {
        Direction::Ux => Direction::Uy,
        Direction::Uy => Direction::Ux,
        other => other,
    };
    write_channels(dir2, &full, &rt, &|d| !missing(d.point, machine_dir(d.dir)));
    let nodes = rcsa_io::read_nodes_csv(&dir.join("head_nodes.csv")).unwrap();
    write_nodes(
        &dir2.join("head_nodes.csv"),
        nodes.into_iter().map(|(id, x)| (id, [x[1], -x[0], x[2]])),
    );
    let turned = build_at(
        dir2,
        "frf.yaml",
        &with_head(&format!("{HEAD_FRF}\n    file_frame: {{ rotation: {r:?} }}")),
    )
    .unwrap();
    for t in [0.0, 1.0] {
        // UFF keeps 13 digits; the coupling loses about two of them.
        let d = worst_difference(&partial, &turned, t);
        assert!(d < 1e-9, "pose fraction {t}: turned file axes differ by {d:e}");
    }
    // Fewer channels fit a flexible patch differently (0.29 of the largest entry at pose 0), so
    // the FE head is no reference; the fit itself is checked exactly in rcsa-core (channel
    // tests in vpt.rs, property 4's channel form).
    assert!(
        worst_difference(&fe, &partial, 0.5) > 1e-6,
        "the dropped channels were not dropped"
    );
    // A patch node with no translation at all, and a patch whose channels all point one way,
    // are reported by substructure, node, contact and motion.
    let first = patch_nodes[0];
    write_channels(dir, &full, &identity, &|d| d.point != first);
    let e = build_at(dir, "none.yaml", &with_head(HEAD_FRF))
        .and_then(|x| couple(&x, 0.5, &grid()))
        .unwrap_err();
    assert!(
        e.contains("substructures[2].frf")
            && e.contains(&format!("node {first} (none of ux, uy, uz)"))
            && e.contains("(carriage)"),
        "{e}"
    );
    write_channels(dir, &full, &identity, &|d| d.point == tool || d.dir == Direction::Uz);
    let e = build_at(dir, "normal.yaml", &with_head(HEAD_FRF))
        .and_then(|x| couple(&x, 0.5, &grid()))
        .unwrap_err();
    assert!(
        e.contains("substructures[2].frf") && e.contains("cannot observe") && e.contains("ux"),
        "{e}"
    );
}

/// A rotary table known by FRFs on the five-axis machine: its receptances are in its body axes,
/// which the A and C axes turn, so each channel's direction and the workpiece node's kept DOFs
/// are turned per pose; the coupled response equals the FE table's.
#[test]
fn frf_only_table_on_rotary_axes_reproduces_the_fe_table() {
    let tmp = scratch("table");
    let dir = tmp.path();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/machines/five_axis_trunnion.yaml");
    let text = std::fs::read_to_string(path).unwrap();
    let fe = build_at(dir, "fe.yaml", &text).unwrap();
    let table = fe.subs.iter().find(|s| s.name == "rotary_table").unwrap();
    let bearing = fe.m.file().contacts.iter().find(|c| c.name == "c_bearing").unwrap();
    let mut nodes: Vec<(u64, [f64; 3])> = table
        .solid_nodes
        .iter()
        .copied()
        .filter(|n| in_region(&bearing.carriage.region, n.1))
        .collect();
    let work = [0.0, 0.0, 0.43];
    let d2 = |x: [f64; 3]| (0..3).map(|a| (x[a] - work[a]).powi(2)).sum::<f64>();
    nodes.push(*table.nodes.iter().min_by(|a, b| d2(a.1).total_cmp(&d2(b.1))).unwrap());
    let dofs: Vec<Dof> = nodes
        .iter()
        .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
        .collect();
    let y = table.modal.receptance(&grid(), &dofs).unwrap();
    rcsa_io::write_uff58(&dir.join("table.uff"), &y, ("Displacement", "m")).unwrap();
    write_nodes(&dir.join("table_nodes.csv"), nodes.iter().copied());
    let start = text.find("  - name: rotary_table\n").unwrap() + "  - name: rotary_table\n".len();
    let end = text[start..].find("\naxes:").unwrap() + start;
    let with_frf = format!(
        "{}    frf: {{ file: table.uff, nodes: table_nodes.csv }}\n{}",
        &text[..start],
        &text[end..]
    );
    let frf = build_at(dir, "frf.yaml", &with_frf).unwrap();
    assert!(frf.subs.iter().any(|s| s.name == "rotary_table" && s.frf.is_some()));
    // A at −15° and C at −90°, then A at +18° and C at +108°: general turns of the table.
    for t in [0.25, 0.8] {
        let d = worst_difference(&fe, &frf, t);
        assert!(d < 1e-9, "pose fraction {t}: FRF-only table differs by {d:e}");
    }
    // The turned workpiece node combines its three translations, so each is needed.
    let work_node = nodes.last().unwrap().0;
    let gap = Dof::new(work_node, Direction::Ux);
    let rest: Vec<Dof> = dofs.iter().copied().filter(|&d| d != gap).collect();
    rcsa_io::write_uff58(
        &dir.join("table.uff"),
        &y.select(&rest, &rest).unwrap(),
        ("Displacement", "m"),
    )
    .unwrap();
    let e = build_at(dir, "gap.yaml", &with_frf)
        .and_then(|x| couple(&x, 0.25, &grid()))
        .unwrap_err();
    assert!(
        e.contains("has no FRF at") && e.contains(&gap.to_string()) && e.contains("needs its ux, uy and uz"),
        "{e}"
    );
}
