//! Writes the receptance arrays of a paper-scale coupling case (2 components, 4 pairs,
//! 150 modes each, 2000 lines) as NumPy `.npy` files, couples them with rcsa, and records rcsa's
//! time, so that `benches/peer/compare.py` can run pyFBS's LM-FBS recipe on the same arrays.
//!
//! Run through `benches/peer/run.sh`; not part of CI.

use std::io::Write;
use std::time::Instant;

use faer::Mat;
use rcsa::core::*;

const MODES: usize = 150;
const LINES: usize = 2000;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn model(name: &str, labels: Vec<Dof>, seed: &mut u64, rigid: usize) -> ModalModel {
    let dofs = DofSet::new(labels, name).unwrap();
    let shapes = Mat::from_fn(dofs.len(), MODES, |_, _| 0.1 * lcg(seed));
    let hz: Vec<f64> = (0..MODES)
        .map(|r| {
            if r < rigid {
                0.0
            } else {
                80.0 * (1.0 + r as f64).powf(1.25)
            }
        })
        .collect();
    ModalModel::from_hz(name, dofs, shapes, &hz, vec![0.02; MODES], vec![1.0; MODES]).unwrap()
}

/// Writes a complex `[a][b][c]` array as `.npy` (format 1.0, little-endian complex128).
fn write_npy(path: &str, shape: &[usize], data: &[c64]) -> std::io::Result<()> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let mut header = format!(
        "{{'descr': '<c16', 'fortran_order': False, 'shape': ({},), }}",
        dims.join(", ")
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&(header.len() as u16).to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    for z in data {
        f.write_all(&z.re.to_le_bytes())?;
        f.write_all(&z.im.to_le_bytes())?;
    }
    f.flush()
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "target/peer".into());
    std::fs::create_dir_all(&dir)?;
    let mut seed = 11;
    let grid = FrequencyGrid::linear(1.0, 2000.0, LINES)?;
    let mut labels = Dof::of_point(1, &Direction::TRANSLATIONS);
    for k in 0..4 {
        labels.extend(Dof::of_point(100 + k, &Direction::TRANSLATIONS));
    }
    let a = model("carriage", labels, &mut seed, 6);
    let b = model(
        "track",
        (0..4)
            .flat_map(|k| Dof::of_point(200 + k, &Direction::TRANSLATIONS))
            .collect(),
        &mut seed,
        0,
    );
    let ya = a.receptance(&grid, a.dofs().as_slice())?;
    let yb = b.receptance(&grid, b.dofs().as_slice())?;
    let (k, c) = (187e6, 2.0 * 0.1 * 187e6f64.sqrt());
    let pairs: Vec<ContactPair> = (0..4u64)
        .map(|p| ContactPair {
            name: format!("guide {p}"),
            a: PointRef {
                component: 0,
                point: 100 + p,
            },
            b: PointRef {
                component: 1,
                point: 200 + p,
            },
            joint: Joint::isotropic("guide", JointDirection::flexible(k, c)).unwrap(),
        })
        .collect();
    // Outputs: every DOF of both components, so the result is the full coupled matrix that
    // LM-FBS produces.
    let mut outputs: Vec<OutputRef> = a.dofs().iter().map(|&dof| OutputRef { component: 0, dof }).collect();
    outputs.extend(b.dofs().iter().map(|&dof| OutputRef { component: 1, dof }));
    let plan = CouplingPlan::new(&[ya.outputs(), yb.outputs()], &pairs, &outputs)?;
    let t = Instant::now();
    let coupled = plan.couple(&[&ya, &yb], &CouplingOptions::default())?;
    let seconds = t.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tool: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let tool_plan = CouplingPlan::new(&[ya.outputs(), yb.outputs()], &pairs, &tool)?;
    tool_plan.couple(&[&ya, &yb], &CouplingOptions::default())?;
    let seconds_tool = t1.elapsed().as_secs_f64();

    let (na, nb) = (ya.outputs().len(), yb.outputs().len());
    write_npy(&format!("{dir}/y_a.npy"), &[LINES, na, na], ya.data())?;
    write_npy(&format!("{dir}/y_b.npy"), &[LINES, nb, nb], yb.data())?;
    write_npy(
        &format!("{dir}/y_rcsa.npy"),
        &[LINES, na + nb, na + nb],
        coupled.receptance.data(),
    )?;
    let compliance: Vec<c64> = (0..LINES).map(|f| c64::new(k, grid.omega(f) * c).inv()).collect();
    write_npy(&format!("{dir}/joint_compliance.npy"), &[LINES], &compliance)?;
    // Signed Boolean B over [DOFs of a, DOFs of b]: gap = u_b − u_a per pair and direction.
    let mut bmat = vec![c64::new(0.0, 0.0); 12 * (na + nb)];
    for p in 0..4 {
        for d in 0..3 {
            let row = 3 * p + d;
            let ia = a
                .dofs()
                .position(&Dof::new(100 + p as u64, Direction::TRANSLATIONS[d]))
                .unwrap();
            let ib = b
                .dofs()
                .position(&Dof::new(200 + p as u64, Direction::TRANSLATIONS[d]))
                .unwrap();
            bmat[row * (na + nb) + ia] = c64::new(-1.0, 0.0);
            bmat[row * (na + nb) + na + ib] = c64::new(1.0, 0.0);
        }
    }
    write_npy(&format!("{dir}/b.npy"), &[1, 12, na + nb], &bmat)?;
    std::fs::write(
        format!("{dir}/rcsa_time.txt"),
        format!("{seconds:.6} full coupled matrix\n{seconds_tool:.6} tool point only\n"),
    )?;
    println!("wrote {dir}: {LINES} lines, components {na} + {nb} DOFs; rcsa {seconds:.4} s (full), {seconds_tool:.4} s (tool point)");
    Ok(())
}
