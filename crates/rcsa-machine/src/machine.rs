//! [`Machine`]: a validated description with its names resolved into ids, read through
//! methods.

use petgraph::graph::UnGraph;

use crate::error::{Problem, Result};
use crate::resolved::{self, Axis, AxisId, Contact, ContactId, NamedId, Output, Placement, Resolved, SubId};
use crate::schema::{ContactSpec, MachineFile, PositionsSpec, SubstructureSpec};
use crate::validate::validate;

/// A validated machine: the schema data, its names resolved into typed ids and its choices
/// into enums ([`crate::resolved`]), the contact graph (substructures as nodes, contacts as
/// edges) and the name its errors are located in. Only [`validate`] makes one, and its parts are
/// read through methods, so every `Machine` is a valid one and every id it hands out indexes it
/// (the crate's functions rely on that). To change a description, take it back with
/// [`Machine::into_file`], edit it and validate again.
#[derive(Debug, Clone)]
pub struct Machine {
    pub(crate) file: MachineFile,
    pub(crate) source: String,
    pub(crate) resolved: Resolved,
    pub(crate) grid: rcsa_core::FrequencyGrid,
    pub(crate) graph: UnGraph<SubId, ContactId>,
    pub(crate) root: SubId,
    pub(crate) warnings: Vec<Problem>,
}

impl Machine {
    /// What is valid but most likely not meant, each with its location: a substructure that no
    /// contact holds in some rigid motion (it floats, and the lowest lines' receptance is its
    /// mass line), a joint stiffness too small to hold anything.
    pub fn warnings(&self) -> &[Problem] {
        &self.warnings
    }

    /// The description as parsed.
    pub fn file(&self) -> &MachineFile {
        &self.file
    }

    /// The frequency grid of the description's `frequency` (linear or logarithmic).
    pub fn grid(&self) -> &rcsa_core::FrequencyGrid {
        &self.grid
    }

    /// The name errors are located in (the description's file name).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The description, to edit and [`validate`] again.
    pub fn into_file(self) -> MachineFile {
        self.file
    }

    /// Substructure nodes and contact edges.
    pub fn graph(&self) -> &UnGraph<SubId, ContactId> {
        &self.graph
    }

    /// The root (fixed base) substructure.
    pub fn root(&self) -> SubId {
        self.root
    }

    /// Every substructure, in the description's order.
    pub fn substructure_ids(&self) -> impl DoubleEndedIterator<Item = SubId> + ExactSizeIterator + Clone {
        SubId::all(self.file.substructures.len())
    }

    /// Every contact, in the description's order.
    pub fn contact_ids(&self) -> impl DoubleEndedIterator<Item = ContactId> + ExactSizeIterator + Clone {
        ContactId::all(self.file.contacts.len())
    }

    /// Every named point, in the description's order.
    pub fn named_ids(&self) -> impl DoubleEndedIterator<Item = NamedId> + ExactSizeIterator + Clone {
        NamedId::all(self.file.points.len())
    }

    /// Every axis, in the description's order.
    pub fn axis_ids(&self) -> impl DoubleEndedIterator<Item = AxisId> + ExactSizeIterator + Clone {
        AxisId::all(self.file.axes.len())
    }

    /// Substructure `s`'s description.
    pub fn substructure(&self, s: SubId) -> &SubstructureSpec {
        &self.file.substructures[s.index()]
    }

    /// Where substructure `s` sits in the kinematic tree.
    pub fn placement(&self, s: SubId) -> &Placement {
        &self.resolved.placements[s.index()]
    }

    /// Axis `a`.
    pub fn axis(&self, a: AxisId) -> &Axis {
        &self.resolved.axes[a.index()]
    }

    /// The axis of that name (a name from outside the description, such as a command line's).
    pub fn axis_named(&self, name: &str) -> Option<AxisId> {
        self.axis_ids().find(|&a| self.axis_name(a) == name)
    }

    /// Axis `a`'s name.
    pub fn axis_name(&self, a: AxisId) -> &str {
        &self.file.axes[a.index()].name
    }

    /// Contact `k`, resolved.
    pub fn contact(&self, k: ContactId) -> &Contact {
        &self.resolved.contacts[k.index()]
    }

    /// Contact `k`'s description (name, regions, window).
    pub fn contact_spec(&self, k: ContactId) -> &ContactSpec {
        &self.file.contacts[k.index()]
    }

    /// Named point `i`, resolved.
    pub fn named(&self, i: NamedId) -> &resolved::NamedPoint {
        &self.resolved.points[i.index()]
    }

    /// Named point `i`'s name.
    pub fn named_name(&self, i: NamedId) -> &str {
        &self.file.points[i.index()].name
    }

    /// The outputs, resolved, in the description's order (names in `file().outputs`).
    pub fn outputs(&self) -> &[Output] {
        &self.resolved.outputs
    }

    /// The description's stage override, if it has one.
    pub fn stage_override(&self) -> Option<&[Vec<ContactId>]> {
        self.resolved.stages.as_deref()
    }

    /// The same machine swept over other positions, checked as [`validate`] checks a file's
    /// (every axis given, values inside the strokes).
    pub fn with_positions(self, positions: PositionsSpec) -> Result<Machine> {
        let mut file = self.file;
        file.positions = positions;
        validate(file, "", &self.source)
    }
}
