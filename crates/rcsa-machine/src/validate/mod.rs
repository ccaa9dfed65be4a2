//! Semantic validation of a parsed description into a [`Machine`]: names, references (with a
//! "did you mean"), exactly-one-of choices, physical ranges, the kinematic tree, connectivity of
//! the contact graph to the base, positions inside the strokes and stage overrides. Every
//! problem is collected with its YAML path and line, pass by pass (`passes.rs`).

use std::collections::{BTreeMap, HashMap, HashSet};

use petgraph::graph::{NodeIndex, UnGraph};
use petgraph::visit::Bfs;

use crate::error::{MachineError, Problem, Result};
use crate::load::{locate, Step};
pub use crate::machine::Machine;
use crate::resolved::{ContactId, Resolved, SubId};
use crate::schema::*;
use rcsa_core::Direction;

mod checks;
mod floating;
mod limits;
mod passes;
mod report;

use checks::*;
use floating::floating_bodies;
pub use limits::*;
pub(crate) use report::distance;
use report::*;

/// The most frequency lines a run may have: every receptance array of a pose holds all of them
/// (10⁵ lines of a 6 × 6 matrix are 58 MB a pose and a thread).
pub const MAX_LINES: usize = 100_000;

/// The highest frequency a run may reach (Hz): far above any machine-tool structure's modes,
/// and low enough that ω² stays a meaningful number.
pub const MAX_FREQUENCY_HZ: f64 = 1e6;

/// A joint stiffness below this (N/m, or N·m/rad) holds nothing a machine-tool part weighs: it
/// is taken as a free direction when the floating check looks for what holds a body.
pub const MIN_HOLDING_STIFFNESS: f64 = 1.0;

/// Validates a parsed description. `text` and `file` locate problems in the source.
pub fn validate(file: MachineFile, text: &str, file_name: &str) -> Result<Machine> {
    let mut r = Report {
        text,
        file: file_name,
        problems: Vec::new(),
        warnings: Vec::new(),
    };
    let f = &file;
    let grid = passes::settings(&mut r, f);
    let subs = passes::substructures(&mut r, f);
    let axes = passes::axes(&mut r, f);
    let (parent, roots) = passes::kinematics(&mut r, f, &subs, &axes);
    let points = passes::points(&mut r, f, &subs);
    let (contacts, graph, nodes) = passes::contacts(&mut r, f, &subs);
    let root = roots.first().copied().unwrap_or(0);
    passes::connectivity(&mut r, f, &graph, &nodes, (&parent, root));
    passes::outputs(&mut r, f, &points);
    passes::positions(&mut r, f, &axes);
    passes::stages(&mut r, f, &contacts);

    if !r.problems.is_empty() {
        return Err(MachineError::Invalid(r.problems));
    }
    let (Some(resolved), Ok(grid)) = (Resolved::of(&file), grid) else {
        r.add(
            &Path::root("substructures"),
            "the description passed every check but a name or choice in it could not be resolved (please report this)",
        );
        return Err(MachineError::Invalid(r.problems));
    };
    Ok(Machine {
        file,
        source: file_name.to_string(),
        resolved,
        grid,
        graph,
        root: SubId::new(root),
        warnings: r.warnings,
    })
}
