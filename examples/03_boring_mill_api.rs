//! Example 03: a new machine architecture through the library API alone, no YAML — a
//! horizontal boring mill with a W-axis quill.
//!
//! The column travels in X on the bed, the headstock in Y (vertical) on the column, and a quill
//! (a steel box ram) extends along the horizontal spindle direction Z out of the headstock (the
//! W axis). The workpiece sits on a table bolted to the bed. The description is built as plain
//! `rcsa::machine::schema` values, validated like a file, planned, and swept over W, which is
//! the axis that changes the tool-point dynamics most on such machines.
//!
//! Run: `cargo run --release --example 03_boring_mill_api`.
//!
//! Prints last `figure: tool x peak 215.0 Hz at w = 0.00 m, 145.0 Hz at w = 0.30 m`: extending
//! the quill lowers the tool point's dominant x mode; `tests/examples.rs` checks both to within
//! one line of the 5 Hz grid.

use std::collections::BTreeMap;

use rcsa::core::FrequencyGrid;
use rcsa::machine::build::build_all;
use rcsa::machine::plan::plan;
use rcsa::machine::schema::*;
use rcsa::machine::sweep::{sweep, PoseOutputs, SweepOptions};
use rcsa::machine::validate;
use rcsa::machine::Model;

fn solid(
    name: &str,
    origin: [f64; 3],
    size: [f64; 3],
    divisions: [usize; 3],
    fixed: Option<RegionSpec>,
) -> SubstructureSpec {
    SubstructureSpec {
        name: name.into(),
        fe: Some(FeSpec {
            material: MaterialSpec::Named(if name == "quill" { "steel" } else { "cast_iron" }.into()),
            boxes: vec![BoxSpec {
                origin,
                size,
                divisions,
                material: None,
            }],
            beams: vec![],
            links: vec![],
            fixed: fixed.into_iter().collect(),
        }),
        modal: None,
        frf: None,
        matrices: None,
        file_frame: None,
        modes: Some(ModeSelection {
            count: None,
            up_to_hz: Some(5000.0),
            residual: false,
        }),
        modal_damping: None,
    }
}

fn region(min: [f64; 3], max: [f64; 3]) -> RegionSpec {
    RegionSpec { min, max }
}

fn flexible(k: f64) -> DirectionLaw {
    DirectionLaw::Flexible {
        stiffness: k,
        damping: None,
        damping_ratio: Some(0.1),
        reference_mass: None,
    }
}

/// A 6-DOF guide: stiff normal to the motion; along the motion (`drive_axis`: 0, 1, 2 = x, y, z)
/// only the feed drive's axial stiffness (ball screw and bearings, 100 N/µm) holds the body.
/// Leaving that direction `free`, as the paper does for its guides, would make every tool-point
/// direction end in a rigid-body mass line here, since each axis frees one direction.
fn guide(
    name: &str,
    carriage: (&str, RegionSpec),
    track: (&str, RegionSpec),
    window: RegionSpec,
    drive_axis: usize,
) -> ContactSpec {
    let mut directions: Vec<DirectionLaw> = (0..3).map(|_| flexible(4e8)).collect();
    directions[drive_axis] = flexible(1e8);
    directions.extend((0..3).map(|_| flexible(5e8)));
    ContactSpec {
        name: name.into(),
        carriage: SideSpec {
            substructure: carriage.0.into(),
            region: carriage.1,
        },
        track: SideSpec {
            substructure: track.0.into(),
            region: track.1,
        },
        window,
        dofs: 6,
        joint: JointSpec {
            frame: None,
            directions,
        },
    }
}

fn linear(name: &str, direction: [f64; 3], stroke: [f64; 2]) -> AxisSpec {
    AxisSpec {
        name: name.into(),
        linear: Some(LinearAxisSpec { direction, stroke }),
        rotary: None,
    }
}

fn place(sub: &str, parent: Option<&str>, axis: Option<&str>) -> PlacementSpec {
    PlacementSpec {
        substructure: sub.into(),
        parent: parent.map(Into::into),
        axis: axis.map(Into::into),
        offset: [0.0; 3],
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. The description as plain values: bodies, axes, contacts, outputs.
    let file = MachineFile {
        name: "horizontal boring mill".into(),
        frequency: FrequencySpec {
            start_hz: 5.0,
            stop_hz: 1500.0,
            lines: 300,
            spacing: Spacing::Linear,
        },
        modal_damping: 0.02,
        substructures: vec![
            solid(
                "bed",
                [-1.0, -0.4, -0.3],
                [2.0, 0.8, 0.3],
                [10, 4, 2],
                Some(region([-1.0, -0.4, -0.3], [1.0, 0.4, -0.3])),
            ),
            solid("column", [-0.3, -0.3, 0.0], [0.6, 0.6, 1.6], [3, 3, 8], None),
            solid("headstock", [-0.25, 0.3, 0.2], [0.5, 0.4, 0.4], [5, 2, 4], None),
            // The quill runs from inside the headstock (y = 0.3) to its tip at y = 1.3.
            solid("quill", [-0.05, 0.3, 0.35], [0.1, 1.0, 0.1], [1, 10, 1], None),
        ],
        axes: vec![
            linear("x", [1.0, 0.0, 0.0], [-0.4, 0.4]),
            linear("y", [0.0, 0.0, 1.0], [0.0, 0.8]),
            linear("w", [0.0, 1.0, 0.0], [0.0, 0.3]),
        ],
        kinematics: vec![
            place("bed", None, None),
            place("column", Some("bed"), Some("x")),
            place("headstock", Some("column"), Some("y")),
            place("quill", Some("headstock"), Some("w")),
        ],
        points: vec![PointSpec {
            name: "tool".into(),
            substructure: "quill".into(),
            node: None,
            near: Some(NearSpec {
                at: [0.05, 1.3, 0.45],
                tolerance: 1e-3,
            }),
            patch: None,
        }],
        contacts: vec![
            // Column on the bed (moves in x): the column foot slides over the bed top.
            guide(
                "x_guides",
                ("column", region([-0.3, -0.3, 0.0], [0.3, 0.3, 0.0])),
                ("bed", region([-1.0, -0.4, 0.0], [1.0, 0.4, 0.0])),
                region([-0.3, -0.3, 0.0], [0.3, 0.3, 0.0]),
                0,
            ),
            // Headstock on the column face y = 0.3 (moves vertically: the "y" axis runs along z).
            guide(
                "y_guides",
                ("headstock", region([-0.25, 0.3, 0.2], [0.25, 0.3, 0.6])),
                ("column", region([-0.3, 0.3, 0.0], [0.3, 0.3, 1.6])),
                region([-0.25, 0.3, 0.2], [0.25, 0.3, 0.6]),
                2,
            ),
            // Quill in the headstock's front bearing (moves along the spindle direction y): the
            // headstock nodes around the bore hold the quill nodes passing through y = 0.5–0.7.
            guide(
                "w_bearing",
                ("headstock", region([-0.15, 0.5, 0.3], [0.15, 0.7, 0.5])),
                ("quill", region([-0.05, 0.3, 0.35], [0.05, 1.3, 0.45])),
                region([-0.05, 0.5, 0.35], [0.05, 0.7, 0.45]),
                1,
            ),
        ],
        outputs: vec![OutputSpec {
            name: "tool_point".into(),
            point: "tool".into(),
            directions: vec!["x".into(), "y".into(), "z".into()],
            excitation: None,
            relative_to: None,
        }],
        positions: PositionsSpec {
            grid: None,
            list: None,
            csv: None,
        },
        stages: None,
        cutting_coefficient: None,
    };
    // Positions: W over its stroke at a fixed column and headstock position.
    let mut file = file;
    file.positions.list = Some(
        (0..4)
            .map(|i| BTreeMap::from([("x".into(), 0.0), ("y".into(), 0.4), ("w".into(), 0.1 * i as f64)]))
            .collect(),
    );
    // 2. Validated like a file, its substructures built, its windows checked over the strokes.
    let m = validate(file, "", "boring mill (API)")?;
    let subs = build_all(&m)?;
    rcsa::machine::pose::check_windows(&m, &subs)?;
    // 3. The plan, and the sweep over W.
    let p = plan(&m)?;
    print!("{}", p.to_text());
    let grid = FrequencyGrid::linear(
        m.file().frequency.start_hz,
        m.file().frequency.stop_hz,
        m.file().frequency.lines,
    )?;
    let poses = m.file().positions.list.clone().unwrap_or_default();
    println!("\n{:>6} {:>16} {:>20}", "w (m)", "tool peak (Hz)", "1/max|G_xx| (N/µm)");
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    let model = Model::new(m, subs, p, grid.clone())?;
    let options = SweepOptions {
        chunk: 4,
        ..SweepOptions::default()
    };
    sweep(&model, &poses, &options, |r: PoseOutputs| {
        let g = &r.outputs[0].1;
        let peak = (0..grid.len())
            .max_by(|&a, &b| g.get(a, 0, 0).norm().total_cmp(&g.get(b, 0, 0).norm()))
            .unwrap_or(0);
        peaks.push((r.pose["w"], grid.hz()[peak]));
        println!(
            "{:>6.2} {:>16.1} {:>20.3}",
            r.pose["w"],
            grid.hz()[peak],
            1e-6 / g.get(peak, 0, 0).norm()
        );
        Ok(())
    })?;
    // 4. The figure the header states.
    if let (Some((w0, f0)), Some((w1, f1))) = (peaks.first(), peaks.last()) {
        println!("figure: tool x peak {f0:.1} Hz at w = {w0:.2} m, {f1:.1} Hz at w = {w1:.2} m");
    }
    Ok(())
}
