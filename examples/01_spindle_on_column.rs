//! Example 01: the paper's two-substructure case (Law & Ihlenfeldt 2015, Fig. 2) on a toy model.
//!
//! A free–free spindle housing (hex8 box carrying a spindle/tool beam through two RBE3-like patch
//! links) slides in Z on a column (hex8 box clamped at its base) through four guide blocks on two
//! rails. Joints: 187 N/µm normal to the motion (X, Y), free along it (Z), ζ_j = 0.1 with the
//! paper's 1 kg reference mass; modal damping ζ = 0.02. At three Z positions the tool-point
//! receptance (X, Y, Z) up to 2 kHz is computed by FBS and compared with direct assembly of the
//! full-order model with the same idealisation and with distributed springs.
//!
//! Run: `cargo run --release --example 01_spindle_on_column` (writes out/01_spindle_on_column.csv).
//!
//! Prints last `figure: full basis vs direct 1.5e-10, 6 kHz + residual vs direct 3.6e-4`: the
//! worst relative difference over the three positions between FBS and direct assembly with the
//! same idealisation, with the full modal basis (round-off of the two solves: `tests/examples.rs`
//! requires below 1e-8) and with modes to 6 kHz plus residual flexibility (truncation: between
//! 1e-5 and 1e-3).

use std::io::Write;
use std::time::Instant;

use rcsa::core::joint;
use rcsa::core::*;
use rcsa::fe::*;

/// 187 N/µm, the paper's guide stiffness.
const GUIDE_STIFFNESS: f64 = 187e6;
const JOINT_ZETA: f64 = 0.1;
const MODAL_ZETA: f64 = 0.02;
const TOOL_TIP: u64 = 9_008;
/// Guide-block centres in the housing frame (x, z); the back face is y = 0.
const BLOCKS: [(f64, f64); 4] = [(0.1, 0.05), (0.3, 0.05), (0.1, 0.45), (0.3, 0.45)];
const RAIL_X: [f64; 2] = [0.1, 0.3];
const BLOCK_HALF: f64 = 0.05;

fn housing() -> Result<(FeModel, BoxMesh)> {
    let mut fe = FeModel::new("spindle housing");
    let mesh = BoxMesh::new([0.05, 0.0, 0.0], [0.3, 0.25, 0.5], [3, 2, 5], 1);
    fe.add_box(&mesh, Material::cast_iron())?;
    let axis = |z: f64| [0.2, 0.125, z];
    let steel = Material::steel();
    let mut beam = |from: [f64; 3], to: [f64; 3], n: usize, first: u64, d: f64| -> Result<()> {
        Ok(fe.add_beam_line(
            &BeamLine::new(from, to, n, first),
            steel,
            Section::circle(d),
            [1.0, 0.0, 0.0],
        )?)
    };
    // Spindle from the housing top (node 9000) to its bottom (9004), nose to 9006, tool to 9008.
    beam(axis(0.5), axis(0.0), 4, 9_000, 0.10)?;
    beam(axis(0.0), axis(-0.1), 2, 9_004, 0.10)?;
    beam(axis(-0.1), axis(-0.18), 2, 9_006, 0.025)?;
    for (node, face) in [(9_000, Face::ZMax), (9_004, Face::ZMin)] {
        let patch = VirtualPoint::new(
            "bearing",
            0,
            axis(if node == 9_000 { 0.5 } else { 0.0 }),
            PointKind::Rigid,
            &mesh.face(face),
            None,
        )?;
        fe.add_element(Element::PatchLink {
            node,
            patch,
            stiffness: [5e9, 5e9, 5e9, 5e8, 5e8, 5e8],
        })?;
    }
    fe.set_damping(Damping::Modal { zeta: MODAL_ZETA })?;
    Ok((fe, mesh))
}

fn column() -> Result<(FeModel, BoxMesh)> {
    let mut fe = FeModel::new("column");
    let mesh = BoxMesh::new([0.0, -0.4, 0.0], [0.4, 0.4, 1.2], [4, 2, 12], 10_001);
    fe.add_box(&mesh, Material::cast_iron())?;
    let base: Vec<u64> = mesh.face(Face::ZMin).iter().map(|n| n.0).collect();
    fe.fix(&base, &Direction::TRANSLATIONS)?;
    fe.set_damping(Damping::Modal { zeta: MODAL_ZETA })?;
    Ok((fe, mesh))
}

/// The four carriage patches (fixed in the housing) and the track windows at housing offset `z`.
struct Contacts {
    carriage: Vec<VirtualPoint>,
    track: Vec<VirtualPoint>,
    node_pairs: Vec<Vec<(u64, u64)>>,
}

fn contacts(housing: &BoxMesh, column: &BoxMesh, z: f64) -> Result<Contacts> {
    let mut c = Contacts {
        carriage: Vec::new(),
        track: Vec::new(),
        node_pairs: Vec::new(),
    };
    for (k, &(bx, bz)) in BLOCKS.iter().enumerate() {
        let patch = housing.nodes_in(
            [bx - BLOCK_HALF, 0.0, bz - BLOCK_HALF],
            [bx + BLOCK_HALF, 0.0, bz + BLOCK_HALF],
        );
        let rail = RAIL_X[k % 2];
        let window = column.nodes_in([rail, 0.0, z + bz - BLOCK_HALF], [rail, 0.0, z + bz + BLOCK_HALF]);
        c.carriage.push(VirtualPoint::new(
            &format!("block {k}"),
            100 + k as u64,
            [bx, 0.0, bz],
            PointKind::Translational,
            &patch,
            None,
        )?);
        c.track.push(VirtualPoint::new(
            &format!("rail window {k}"),
            200 + k as u64,
            [rail, 0.0, z + bz],
            PointKind::Translational,
            &window,
            None,
        )?);
        // Distributed springs: each block node to the nearest window node (in the machine frame).
        let pairs = patch
            .iter()
            .map(|&(id, x)| {
                let d2 = |p: [f64; 3]| (p[0] - x[0]).powi(2) + (p[2] - (x[2] + z)).powi(2);
                let near = window
                    .iter()
                    .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
                    .expect("window has nodes");
                (id, near.0)
            })
            .collect();
        c.node_pairs.push(pairs);
    }
    Ok(c)
}

fn guide_joint(name: &str, share: f64) -> Result<Joint> {
    let dir = JointDirection::with_damping_ratio(GUIDE_STIFFNESS, JOINT_ZETA, joint::DEFAULT_REFERENCE_MASS);
    let JointDirection::Flexible { stiffness, damping } = dir else {
        unreachable!()
    };
    let part = JointDirection::flexible(stiffness * share, damping * share);
    Ok(Joint::axis_aligned(name, vec![part, part, JointDirection::Free])?)
}

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn tool_dofs() -> Vec<Dof> {
    Dof::of_point(TOOL_TIP, &Direction::TRANSLATIONS)
}

/// FBS at one position. The housing side is position-invariant and passed in synthesized.
fn fbs_position(
    housing_y: &FrfArray,
    column_modal: &ModalModel,
    c: &Contacts,
    grid: &FrequencyGrid,
) -> Result<CoupledFrf> {
    let refs: Vec<&VirtualPoint> = c.track.iter().collect();
    let column_vp = column_modal.project(&refs, &[])?;
    let column_y = column_vp.receptance(grid, column_vp.dofs().as_slice())?;
    let pairs: Vec<ContactPair> = (0..4)
        .map(|k| {
            Ok(ContactPair {
                name: format!("guide {k}"),
                a: PointRef {
                    component: 0,
                    point: 100 + k as u64,
                },
                b: PointRef {
                    component: 1,
                    point: 200 + k as u64,
                },
                joint: guide_joint(&format!("guide {k}"), 1.0)?,
            })
        })
        .collect::<Result<_>>()?;
    let outputs: Vec<OutputRef> = tool_dofs()
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let plan = CouplingPlan::new(&[housing_y.outputs(), column_y.outputs()], &pairs, &outputs)?;
    Ok(plan.couple(&[housing_y, &column_y], &CouplingOptions::default())?)
}

fn direct_position(
    parts: [&FeModel; 2],
    modal: [&ModalModel; 2],
    c: &Contacts,
    grid: &FrequencyGrid,
    distributed: bool,
) -> Result<FrfArray> {
    let mut joints = Vec::new();
    let mut springs = Vec::new();
    for k in 0..4 {
        let name = format!("guide {k}");
        if distributed {
            let share = 1.0 / c.node_pairs[k].len() as f64;
            springs.push(DistributedJoint {
                name: name.clone(),
                a_part: 0,
                b_part: 1,
                node_pairs: c.node_pairs[k].clone(),
                joint: guide_joint(&name, share)?,
            });
        } else {
            joints.push(FeJoint {
                name: name.clone(),
                a: (0, Attachment::Patch(c.carriage[k].clone())),
                b: (1, Attachment::Patch(c.track[k].clone())),
                joint: guide_joint(&name, 1.0)?,
            });
        }
    }
    let parts: Vec<Part<'_>> = parts
        .iter()
        .zip(modal)
        .map(|(p, m)| Part::new(p).with_modal(m))
        .collect();
    let sys = CoupledFeSystem::new(
        "spindle on column",
        &parts,
        &joints,
        &springs,
        &DirectOptions::default(),
    )?;
    let io: Vec<(usize, Dof)> = tool_dofs().into_iter().map(|d| (0, d)).collect();
    Ok(sys.frf(grid, &io, &io)?)
}

/// Max over lines of max |a − b| / max |b| per line, over the (x, y, z) driving points.
fn rel_error(a: &FrfArray, b: &FrfArray, lines: &[usize]) -> f64 {
    lines
        .iter()
        .enumerate()
        .map(|(k, &f)| {
            let scale = (0..3).map(|i| b.get(k, i, i).norm()).fold(0.0, f64::max);
            (0..3)
                .map(|i| (a.get(f, i, i) - b.get(k, i, i)).norm())
                .fold(0.0, f64::max)
                / scale
        })
        .fold(0.0, f64::max)
}

fn main() -> Result<()> {
    // 1. The band, and the reference's lines.
    let grid = FrequencyGrid::linear(20.0, 2000.0, 2000)?;
    // The full-order references factor the whole coupled mesh per line (modal damping adds a
    // dense block per substructure), so they run on every 80th line; FBS runs on all 2000.
    let step = 80;
    let ref_grid = grid.decimate(step);
    let ref_lines: Vec<usize> = (0..grid.len()).step_by(step).collect();

    // 2. Both substructures meshed and analysed once, free of each other.
    let t = Instant::now();
    let (housing_fe, housing_mesh) = housing()?;
    let (column_fe, column_mesh) = column()?;
    let housing_modal = modal_analysis(&housing_fe, &ModalOptions::default())?;
    let column_modal = modal_analysis(&column_fe, &ModalOptions::default())?;
    println!(
        "models: housing {} DOFs ({} modes, {} rigid), column {} DOFs; modal analysis {:.2} s",
        housing_modal.dofs().len(),
        housing_modal.nmodes(),
        housing_modal.rigid_mode_count(),
        column_modal.dofs().len(),
        t.elapsed().as_secs_f64()
    );
    // Practical truncation: modes up to 3× the band. The full basis shows the round-off limit.
    let truncations = [
        ("≤ 6 kHz", 6000.0, false),
        ("≤ 6 kHz + res", 6000.0, true),
        ("full basis", f64::INFINITY, false),
    ];
    let positions = [("top", 0.7), ("mid", 0.4), ("bottom", 0.1)];
    let (mut worst_full, mut worst_residual) = (0.0f64, 0.0f64);

    std::fs::create_dir_all("out")?;
    let path = std::path::Path::new("out/01_spindle_on_column.csv");
    let tmp = path.with_extension("csv.tmp");
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
    writeln!(
        csv,
        "position,z_m,frequency_hz,gxx_re,gxx_im,gyy_re,gyy_im,gzz_re,gzz_im"
    )?;

    println!(
        "\n{:<7} {:<22} {:>11} {:>13} {:>11} {:>14} {:>12}",
        "pos", "FBS basis", "FBS s/pos", "vs same-ideal", "direct s", "vs distributed", "first peak"
    );
    // 3. Per position: the contacts in the windows, the full-order references, and FBS with
    //    each modal basis.
    for &(name, z) in &positions {
        let c = contacts(&housing_mesh, &column_mesh, z)?;
        let t = Instant::now();
        let direct = direct_position(
            [&housing_fe, &column_fe],
            [&housing_modal, &column_modal],
            &c,
            &ref_grid,
            false,
        )?;
        let t_direct = t.elapsed().as_secs_f64();
        let springs = direct_position(
            [&housing_fe, &column_fe],
            [&housing_modal, &column_modal],
            &c,
            &ref_grid,
            true,
        )?;
        for &(label, fmax, residual) in &truncations {
            let keep = tool_dofs();
            let carriage: Vec<&VirtualPoint> = c.carriage.iter().collect();
            let track: Vec<&VirtualPoint> = c.track.iter().collect();
            let h = housing_modal.modes_up_to_hz(fmax);
            let mut col = column_modal.modes_up_to_hz(fmax);
            let mut h_vp = h.project(&carriage, &keep)?;
            if residual {
                // Residual flexibility of the dropped modes at the retained DOFs (exact here, from
                // the full basis the toy models have).
                let full = housing_modal.project(&carriage, &keep)?;
                h_vp = h_vp.with_residual(residual_flexibility(&full, h.nmodes(), full.dofs().as_slice())?)?;
                // The column is re-projected per position, so its residual goes with the model
                // at the track nodes of this position's windows.
                let window_nodes: Vec<Dof> = track.iter().flat_map(|vp| vp.nodal_dofs()).collect();
                let r = residual_flexibility(&column_modal, col.nmodes(), &window_nodes)?;
                col = col.restricted(&window_nodes)?.with_residual(r)?;
            }
            // Position-invariant side: synthesized once per sweep, outside the per-position timing.
            let housing_y = h_vp.receptance(&grid, h_vp.dofs().as_slice())?;
            let t = Instant::now();
            let coupled = fbs_position(&housing_y, &col, &c, &grid)?;
            let t_fbs = t.elapsed().as_secs_f64();
            let y = &coupled.receptance;
            let peak = (0..grid.len())
                .max_by(|&a, &b| y.get(a, 1, 1).norm().total_cmp(&y.get(b, 1, 1).norm()))
                .unwrap_or(0);
            let vs_direct = rel_error(y, &direct, &ref_lines);
            match (fmax.is_infinite(), residual) {
                (true, _) => worst_full = worst_full.max(vs_direct),
                (false, true) => worst_residual = worst_residual.max(vs_direct),
                (false, false) => {}
            }
            println!(
                "{:<7} {:<22} {:>11.4} {:>13.2e} {:>11.2} {:>14.2e} {:>9.0} Hz",
                name,
                format!("{label} ({}+{})", h.nmodes(), col.nmodes()),
                t_fbs,
                vs_direct,
                t_direct * grid.len() as f64 / ref_grid.len() as f64,
                rel_error(y, &springs, &ref_lines),
                grid.hz()[peak],
            );
            if fmax.is_infinite() {
                for f in 0..grid.len() {
                    let (x, yy, zz) = (y.get(f, 0, 0), y.get(f, 1, 1), y.get(f, 2, 2));
                    writeln!(
                        csv,
                        "{name},{z},{},{:e},{:e},{:e},{:e},{:e},{:e}",
                        grid.hz()[f],
                        x.re,
                        x.im,
                        yy.re,
                        yy.im,
                        zz.re,
                        zz.im
                    )?;
                }
            }
        }
    }
    csv.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    std::fs::rename(&tmp, path)?;
    println!(
        "\n'direct s' is the full-order dense solve extrapolated to all {} lines from {} measured lines.\n\
         'vs same-ideal' is FBS against direct assembly with joints between virtual-point motions;\n\
         'vs distributed' against springs between the patch nodes (a different idealisation).\n\
         wrote {}",
        grid.len(),
        ref_grid.len(),
        path.display()
    );
    // 4. The figure the header states.
    println!("figure: full basis vs direct {worst_full:.1e}, 6 kHz + residual vs direct {worst_residual:.1e}");
    Ok(())
}
