//! Per-position FBS pipeline at the paper's scale (issue 2 §6): 4 contact pairs, 1 tool-point
//! output (x, y, z), 2000 frequency lines, 150 modes per substructure, 3-DOF and 6-DOF points.
//!
//! One iteration is everything that changes with position, through the entry point
//! rcsa-machine's stages call ([`CouplingPlan::couple_components`]): select the track nodes in
//! each window, build the 4 track virtual points, re-project the column's mode shapes, then
//! synthesise the column's receptances at the coupled DOFs chunk by chunk of lines and couple
//! each chunk while it is in cache. The carriage side (spindle housing) is position-invariant:
//! synthesised once and passed as tabulated symmetric receptances, as a sweep's cached stage
//! results are. The column's modal factors are compressed as the stages compress theirs
//! ([`ModalFactors::compressed`] to [`FACTOR_COMPRESSION`]). The pipeline is timed with
//! the default condition estimate (Hager–Higham) and again with
//! [`ConditionEstimate::FirstProbe`]; the setup prints how the two estimates compare.
//!
//! Before criterion's runs, each point kind prints the pipeline's time as a ratio to a floor
//! measured in the same run ([`floor_ratio`]: faer's GEMM doing the exact synthesis' flops),
//! the figure docs/performance.md reports, since absolute times differ by CPU.
//!
//! Run: `cargo bench --bench per_position`.

#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use criterion::{criterion_group, criterion_main, Criterion};
use faer::Mat;
use rcsa::core::*;
use rcsa::machine::stages::FACTOR_COMPRESSION;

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
    housing: FrfArray,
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
    let started = std::time::Instant::now();
    let column_factors = ModalFactors::compressed(&column, &grid, FACTOR_COMPRESSION).unwrap();
    let ranks: Vec<String> = column_factors
        .ranks()
        .map(|(lines, rank)| format!("{}..{}: {rank}", lines.start, lines.end))
        .collect();
    eprintln!(
        "{kind:?} points: column factors of {} modes compressed in {:.0} ms to [{}] terms",
        column_factors.nmodes(),
        started.elapsed().as_secs_f64() * 1e3,
        ranks.join(", ")
    );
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
    let housing = housing.receptance(&grid, plan.required_dofs(0)).unwrap();
    Case {
        grid,
        kind,
        column,
        column_factors,
        rail,
        plan,
        housing,
    }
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
    c.column.project(&refs, &[]).unwrap()
}

/// One position as rcsa-machine's stages couple it: the column's shapes projected onto the
/// track windows, then [`CouplingPlan::couple_components`] with the housing tabulated
/// (symmetric) and the column modal.
fn position(c: &Case, z: f64, options: &CouplingOptions) -> CoupledFrf {
    let projected = project(c, z);
    let components = [
        Component::Symmetric(&c.housing),
        Component::Modal {
            model: &projected,
            factors: &c.column_factors,
        },
    ];
    c.plan.couple_components(&c.grid, &components, options).unwrap()
}

/// The floor the pipeline is measured against, on the same CPU in the same run: faer's own
/// matrix product doing the exact synthesis' flop count, Σ over the column's coupled DOF pairs
/// (i ≤ j), its modes and lines of φ_ir φ_jr · h_r(ω) in real and imaginary parts: a real
/// (pairs × modes) · (modes × 2 lines) product, 4 · pairs · modes · lines flops, one thread.
/// Returns the median ratio of pipeline to floor over alternated runs, and both medians in ms.
fn floor_ratio(c: &Case, options: &CouplingOptions) -> (f64, f64, f64) {
    use faer::linalg::matmul::matmul;
    let n = c.plan.required_dofs(1).len();
    let pairs = n * (n + 1) / 2;
    let products = Mat::from_fn(pairs, MODES, |i, r| ((i * 7 + r * 13) % 17) as f64 * 0.01);
    let factors = Mat::from_fn(MODES, 2 * LINES, |r, f| ((r * 5 + f * 3) % 19) as f64 * 0.01);
    let mut y = Mat::<f64>::zeros(pairs, 2 * LINES);
    let (mut pipeline, mut floor) = (Vec::new(), Vec::new());
    for k in 0..15 {
        let t = std::time::Instant::now();
        std::hint::black_box(position(c, 0.1 + 0.03 * k as f64, options));
        pipeline.push(t.elapsed().as_secs_f64());
        let t = std::time::Instant::now();
        matmul(
            y.as_mut(),
            faer::Accum::Replace,
            products.as_ref(),
            factors.as_ref(),
            1.0,
            faer::Par::Seq,
        );
        floor.push(t.elapsed().as_secs_f64());
        std::hint::black_box(&y);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (p, f) = (median(&mut pipeline), median(&mut floor));
    (p / f, 1e3 * p, 1e3 * f)
}

fn bench(cr: &mut Criterion) {
    for (label, kind) in [
        ("3-DOF points", PointKind::Translational),
        ("6-DOF points", PointKind::Rigid),
    ] {
        let c = case(kind);
        let options = CouplingOptions::default();
        // A benchmark of wrong work measures nothing: the result must be finite (the entry
        // point has refused singular lines) and equal the general path on synthesised arrays
        // (tests/reference_oracle.rs bounds it against the dense reference).
        let fast = position(&c, 0.3, &options);
        assert!(
            fast.receptance
                .data()
                .iter()
                .all(|v| v.re.is_finite() && v.im.is_finite()),
            "{label}: non-finite result"
        );
        let projected = project(&c, 0.3);
        let column = projected.receptance(&c.grid, c.plan.required_dofs(1)).unwrap();
        let general = c.plan.couple(&[&c.housing, &column], &options).unwrap();
        let scale = general.receptance.data().iter().fold(0.0f64, |m, v| m.max(v.norm()));
        let diff = fast
            .receptance
            .data()
            .iter()
            .zip(general.receptance.data())
            .fold(0.0f64, |m, (a, b)| m.max((a - b).norm()));
        let rcond = general.rcond.iter().copied().fold(1.0, f64::min);
        eprintln!(
            "{label}: entry point vs general path {:.1e} of max |G| (worst rcond {rcond:.1e})",
            diff / scale
        );
        // Measured about 1e-13; allowed: the compression's 1e-14 of each term, with five
        // digits for the interface solve to amplify it.
        assert!(diff <= 1e-9 * scale, "{label}: {diff:.2e} of {scale:.2e}");
        // The first-probe estimate on the same lines, against Hager–Higham's.
        let first_probe = CouplingOptions {
            condition_estimate: ConditionEstimate::FirstProbe,
            ..CouplingOptions::default()
        };
        let first = position(&c, 0.3, &first_probe);
        assert!(
            first.receptance == fast.receptance,
            "{label}: the estimate changed the outputs"
        );
        let equal = first.rcond.iter().zip(&fast.rcond).filter(|(f, h)| f == h).count();
        let above = first
            .rcond
            .iter()
            .zip(&fast.rcond)
            .map(|(f, h)| f / h)
            .fold(1.0, f64::max);
        eprintln!(
            "{label}: first-probe rcond equal to Hager–Higham's on {equal} of {LINES} lines, \
             at most {above:.2}× it"
        );
        let (ratio, pipeline_ms, floor_ms) = floor_ratio(&c, &options);
        eprintln!(
            "{label}: per-position pipeline / faer GEMM floor = {ratio:.2} (medians of 15 alternated \
             runs: pipeline {pipeline_ms:.2} ms, floor {floor_ms:.2} ms for the exact synthesis' \
             {:.2} GFLOP)",
            4.0 * (c.plan.required_dofs(1).len() * (c.plan.required_dofs(1).len() + 1) / 2) as f64
                * MODES as f64
                * LINES as f64
                / 1e9
        );
        let mut z = 0.1;
        for (variant, options) in [
            ("4 pairs, 150+150 modes, 2000 lines", &options),
            ("first-probe condition estimate", &first_probe),
        ] {
            cr.bench_function(&format!("per-position pipeline, {label}, {variant}"), |bch| {
                bch.iter(|| {
                    z = if z > 0.6 { 0.1 } else { z + 0.02 };
                    position(&c, z, options)
                })
            });
        }
        cr.bench_function(&format!("stage 1 re-project track, {label}"), |bch| {
            bch.iter(|| project(&c, 0.3))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
