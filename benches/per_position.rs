//! Per-position FBS pipeline at the paper's scale (issue 2 §6): 4 contact pairs, 1 tool-point
//! output (x, y, z), 2000 frequency lines, 150 modes per substructure, 3-DOF and 6-DOF points.
//!
//! One iteration is everything that changes with position: select the track nodes in each
//! window, build the 4 track virtual points, re-project the column's mode shapes, synthesise the
//! column receptances at the coupled DOFs on all lines, and couple every line. The carriage side
//! (spindle housing) is position-invariant and synthesised once, as a sweep would.
//!
//! Run: `cargo bench --bench per_position`.

#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use criterion::{criterion_group, criterion_main, Criterion};
use faer::{Mat, MatRef};
use rcsa::core::*;

const MODES: usize = 150;
const LINES: usize = 2000;
const RAIL_NODES: usize = 60;

/// Deterministic pseudo-random numbers (no extra dependency needed for synthetic data).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// Column: two rails of nodes along z at x = 0 and x = 0.3 on its front face y = 0.
fn column(seed: &mut u64) -> (ModalModel, Vec<(u64, [f64; 3])>) {
    let mut nodes = Vec::new();
    for rail in 0..2 {
        for k in 0..RAIL_NODES {
            // A strip three nodes wide so 6-DOF windows are not collinear.
            for w in 0..3 {
                let id = (10_000 * (rail + 1) + 10 * k + w) as u64;
                nodes.push((id, [0.3 * rail as f64 + 0.02 * w as f64, 0.0, 0.02 * k as f64]));
            }
        }
    }
    let dofs = DofSet::new(
        nodes
            .iter()
            .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
            .collect(),
        "column",
    )
    .unwrap();
    let shapes = Mat::from_fn(dofs.len(), MODES, |_, _| 0.05 * lcg(seed));
    let hz: Vec<f64> = (0..MODES).map(|r| 60.0 * (1.0 + r as f64).powf(1.3)).collect();
    (
        ModalModel::from_hz("column", dofs, shapes, &hz, vec![0.02; MODES], vec![1.0; MODES]).unwrap(),
        nodes,
    )
}

/// Housing at its 4 carriage points (ids 100..104) and the tool point (id 1), 6 rigid modes.
fn housing(seed: &mut u64, kind: PointKind) -> ModalModel {
    let mut labels = Dof::of_point(1, &Direction::TRANSLATIONS);
    for k in 0..4 {
        labels.extend(Dof::of_point(100 + k, kind.directions()));
    }
    let dofs = DofSet::new(labels, "housing").unwrap();
    let shapes = Mat::from_fn(dofs.len(), MODES, |_, _| 0.1 * lcg(seed));
    let hz: Vec<f64> = (0..MODES)
        .map(|r| if r < 6 { 0.0 } else { 150.0 * (r as f64 - 5.0).powf(1.2) })
        .collect();
    ModalModel::from_hz("housing", dofs, shapes, &hz, vec![0.02; MODES], vec![1.0; MODES]).unwrap()
}

struct Case {
    grid: FrequencyGrid,
    kind: PointKind,
    column: ModalModel,
    column_factors: ModalFactors,
    rail: Vec<(u64, [f64; 3])>,
    plan: CouplingPlan,
    housing_y: FrfArray,
}

fn joint(kind: PointKind) -> Joint {
    let k = JointDirection::with_damping_ratio(187e6, 0.1, 1.0);
    let r = JointDirection::with_damping_ratio(187e6 * 0.01, 0.1, 1.0);
    let dirs = match kind {
        PointKind::Translational => vec![k, k, JointDirection::Free],
        PointKind::Rigid => vec![k, k, JointDirection::Free, r, r, r],
    };
    Joint::axis_aligned("guide", dirs).unwrap()
}

fn case(kind: PointKind) -> Case {
    let mut seed = 7;
    let grid = FrequencyGrid::linear(1.0, 2000.0, LINES).unwrap();
    let (column, rail) = column(&mut seed);
    let housing = housing(&mut seed, kind);
    let column_factors = ModalFactors::new(&column, &grid).unwrap();
    let pairs: Vec<ContactPair> = (0..4)
        .map(|k| ContactPair {
            name: format!("guide {k}"),
            a: PointRef {
                component: 0,
                point: 100 + k,
            },
            b: PointRef {
                component: 1,
                point: 200 + k,
            },
            joint: joint(kind),
        })
        .collect();
    let column_dofs = DofSet::new(
        (0..4).flat_map(|k| Dof::of_point(200 + k, kind.directions())).collect(),
        "track",
    )
    .unwrap();
    let outputs: Vec<OutputRef> = Dof::of_point(1, &Direction::TRANSLATIONS)
        .into_iter()
        .map(|dof| OutputRef { component: 0, dof })
        .collect();
    let plan = CouplingPlan::new(&[housing.dofs(), &column_dofs], &pairs, &outputs).unwrap();
    let housing_y = housing.receptance(&grid, plan.required_dofs(0)).unwrap();
    Case {
        grid,
        kind,
        column,
        column_factors,
        rail,
        plan,
        housing_y,
    }
}

/// Buffers allocated once per sweep.
struct Buffers {
    column_y: Vec<c64>,
    synth: SynthesisWorkspace,
    coupling: coupling::CouplingWorkspace,
    omegas: Vec<f64>,
    out: Vec<c64>,
}

/// Stage 1: track nodes in each window, track virtual points, re-projected column shapes.
fn project(c: &Case, z: f64) -> ModalModel {
    let windows: Vec<VirtualPoint> = (0..4u64)
        .map(|k| {
            let (x0, zc) = (0.3 * (k % 2) as f64, z + 0.4 * (k / 2) as f64);
            let nodes: Vec<(u64, [f64; 3])> = c
                .rail
                .iter()
                .copied()
                .filter(|(_, p)| (p[0] - x0).abs() < 0.05 && (p[2] - zc).abs() <= 0.05)
                .collect();
            VirtualPoint::new("window", 200 + k, [x0 + 0.02, 0.0, zc], c.kind, &nodes, None).unwrap()
        })
        .collect();
    let refs: Vec<&VirtualPoint> = windows.iter().collect();
    c.column
        .project(&refs, &[])
        .unwrap()
        .restricted(c.plan.required_dofs(1))
        .unwrap()
}

/// Stage 2: column receptances at the coupled DOFs on every line.
fn synthesize(c: &Case, projected: &ModalModel, b: &mut Buffers) {
    c.column_factors
        .synthesize_symmetric(projected.shapes(), None, &mut b.synth, &mut b.column_y);
}

/// Stage 3: coupling on every line, [`LANES`](batch_lu::LANES) lines per batch.
fn couple(c: &Case, b: &mut Buffers) {
    let n1 = c.plan.required_dofs(1).len();
    let lanes = batch_lu::LANES;
    let mut blocks = Vec::with_capacity(2 * lanes);
    let mut rcond = [0.0; batch_lu::LANES];
    for f0 in (0..c.grid.len()).step_by(lanes) {
        let nl = lanes.min(c.grid.len() - f0);
        blocks.clear();
        for f in f0..f0 + nl {
            blocks.push(c.housing_y.at(f));
            blocks.push(MatRef::from_row_major_slice(
                &b.column_y[f * n1 * n1..(f + 1) * n1 * n1],
                n1,
                n1,
            ));
        }
        c.plan.solve_lines(
            &b.omegas[f0..f0 + nl],
            &blocks,
            &mut b.coupling,
            &mut b.out[f0 * 9..(f0 + nl) * 9],
            &mut rcond[..nl],
        );
    }
}

fn position(c: &Case, z: f64, b: &mut Buffers) {
    let projected = project(c, z);
    synthesize(c, &projected, b);
    couple(c, b);
}

fn bench(cr: &mut Criterion) {
    for (label, kind) in [
        ("3-DOF points", PointKind::Translational),
        ("6-DOF points", PointKind::Rigid),
    ] {
        let c = case(kind);
        let n1 = c.plan.required_dofs(1).len();
        let mut b = Buffers {
            column_y: vec![c64::new(0.0, 0.0); LINES * n1 * n1],
            synth: SynthesisWorkspace::default(),
            coupling: c.plan.workspace(),
            omegas: (0..LINES).map(|f| c.grid.omega(f)).collect(),
            out: vec![c64::new(0.0, 0.0); LINES * 9],
        };
        let mut z = 0.1;
        cr.bench_function(
            &format!("per-position pipeline, {label}, 4 pairs, 150+150 modes, 2000 lines"),
            |bch| {
                bch.iter(|| {
                    z = if z > 0.6 { 0.1 } else { z + 0.02 };
                    position(&c, z, &mut b);
                })
            },
        );
        cr.bench_function(&format!("stage 1 re-project track, {label}"), |bch| {
            bch.iter(|| project(&c, 0.3))
        });
        let projected = project(&c, 0.3);
        cr.bench_function(&format!("stage 2 synthesis, {label}"), |bch| {
            bch.iter(|| synthesize(&c, &projected, &mut b))
        });
        cr.bench_function(&format!("stage 3 coupling, {label}"), |bch| {
            bch.iter(|| couple(&c, &mut b))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
