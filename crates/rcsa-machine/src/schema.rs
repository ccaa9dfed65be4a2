//! The machine description as written in YAML: plain data types with serde and JSON Schema
//! derives. Every field documents its meaning and unit; nothing here is validated beyond shape
//! (that is `validate`'s job, which reports problems with their YAML path).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A machine: substructures, axes, the kinematic tree, points, contacts, outputs and positions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MachineFile {
    /// Machine name (free text).
    pub name: String,
    /// Frequency lines of every receptance.
    pub frequency: FrequencySpec,
    /// Default viscous modal damping ratio ζ of every substructure mode (–, in [0, 1)).
    #[serde(default = "default_modal_damping")]
    pub modal_damping: f64,
    /// The substructures (graph nodes).
    pub substructures: Vec<SubstructureSpec>,
    /// Machine axes (3 to 5 in a typical machine; any number is accepted).
    #[serde(default)]
    pub axes: Vec<AxisSpec>,
    /// Where each substructure sits: a tree rooted at the fixed base.
    pub kinematics: Vec<PlacementSpec>,
    /// Named points on substructures (outputs refer to them).
    #[serde(default)]
    pub points: Vec<PointSpec>,
    /// Contact pairs between substructures (graph edges).
    pub contacts: Vec<ContactSpec>,
    /// Receptances to compute.
    pub outputs: Vec<OutputSpec>,
    /// Axis positions to evaluate.
    pub positions: PositionsSpec,
    /// Optional coupling stages overriding the planner; every contact exactly once.
    #[serde(default)]
    pub stages: Option<Vec<StageSpec>>,
    /// Specific cutting force coefficient K_s (N/m²) for the limiting depth of cut
    /// b_lim = −1/(2 K_s min Re G) in reports; the command line can override it.
    #[serde(default)]
    pub cutting_coefficient: Option<f64>,
}

fn default_modal_damping() -> f64 {
    0.02
}

/// Frequency lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrequencySpec {
    /// First line (Hz). Must be above 0 Hz when a substructure is free–free.
    pub start_hz: f64,
    /// Last line (Hz).
    pub stop_hz: f64,
    /// Number of lines.
    pub lines: usize,
    /// Line spacing.
    #[serde(default)]
    pub spacing: Spacing,
}

/// Spacing of frequency lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Equal steps in Hz.
    #[default]
    Linear,
    /// Equal ratios.
    Logarithmic,
}

/// One substructure. Exactly one source must be given (`fe` for now).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SubstructureSpec {
    /// Unique name.
    pub name: String,
    /// A built-in FE model from rcsa-fe's generators.
    #[serde(default)]
    pub fe: Option<FeSpec>,
    /// Modal data from a file (`modes` selects, `file_frame` places them).
    #[serde(default)]
    pub modal: Option<ModalSourceSpec>,
    /// Stiffness and mass matrices from another FE code (Matrix Market), analysed by rcsa's
    /// modal analysis. Give exactly one of `fe`, `modal`, `matrices` or `frf`.
    #[serde(default)]
    pub matrices: Option<MatricesSpec>,
    /// Receptances at the substructure's nodes from a file (measured, or computed elsewhere):
    /// a substructure known by FRFs only. Give exactly one of `fe`, `modal`, `matrices` or
    /// `frf`.
    #[serde(default)]
    pub frf: Option<FrfSpec>,
    /// Placement of file-based data (`modal`, `matrices`, `frf`) in this substructure's
    /// frame, for files written in another frame or numbering.
    #[serde(default)]
    pub file_frame: Option<FileFrameSpec>,
    /// Which modes to keep (all if absent).
    #[serde(default)]
    pub modes: Option<ModeSelection>,
    /// Modal damping ratio of this substructure (–, in [0, 1)); overrides the machine default.
    #[serde(default)]
    pub modal_damping: Option<f64>,
}

/// Where a data file's frame and node numbering sit: x_substructure = R x_file + t, node id =
/// file id + offset. Mode shapes rotate with R (translations and rotations alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FileFrameSpec {
    /// Rotation matrix R, rows (–; orthonormal, determinant +1); identity if absent.
    #[serde(default)]
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Translation t (m) applied after the rotation; zero if absent.
    #[serde(default)]
    pub translation: Option<[f64; 3]>,
    /// Added to every node id of the file; 0 if absent.
    #[serde(default)]
    pub node_offset: Option<u64>,
}

/// A modal-data file, path relative to the machine file's directory; give `uff` or `json`.
/// Node positions and shapes are in this substructure's frame unless `file_frame` says
/// otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModalSourceSpec {
    /// UFF (`.uff`/`.unv`): nodes from datasets 15/2411, normal modes from 55 or 2414, units
    /// from 164, converted to SI.
    #[serde(default)]
    pub uff: Option<String>,
    /// The `rcsa-modal-1` JSON format (docs/modal-format.md), SI units.
    #[serde(default)]
    pub json: Option<String>,
}

/// An FRF-only substructure's data, paths relative to the machine file's directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrfSpec {
    /// UFF (`.uff`/`.unv`: datasets 58/58b with function type 4, nodes from 15/2411, units from
    /// 164) or CSV (`frequency_hz,response_node,response_dir,reference_node,reference_dir,re,im`,
    /// receptance in m/N). Displacement, velocity or acceleration over force. A contact or patch
    /// point uses whichever of ux, uy, uz the file has at each of its nodes (at least one per
    /// node, together seeing every motion of the point); a node point needs all three. Each used
    /// DOF needs its FRF with every other (one of each reciprocal pair), unless `cross_estimate`
    /// fills the cross terms.
    pub file: String,
    /// CSV `node,x,y,z` of node coordinates (m) in this substructure's frame; needed when the
    /// FRF file holds no nodes (CSV, or UFF without 15/2411).
    #[serde(default)]
    pub nodes: Option<String>,
    /// Interpolate the data linearly onto the run's frequency grid (it must lie within the
    /// data's range). Without it the grids must be equal, line for line (to 1e-5 relative, the
    /// 6 digits UFF 58 gives abscissae).
    #[serde(default)]
    pub interpolate: bool,
    /// Estimate the cross receptances that were not measured from the direct ones (the source
    /// paper's eqs. 7–11; an approximation, see docs/theory.md).
    #[serde(default)]
    pub cross_estimate: Option<CrossEstimateSpec>,
}

/// Parameters of the eqs. 7–11 cross-receptance estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CrossEstimateSpec {
    /// Natural frequencies (Hz) of the substructure's modes in the band, e.g. from a modal
    /// test; only these modes enter the estimate.
    pub modes_hz: Vec<f64>,
    /// Damping ratio per mode (–); the substructure's `modal_damping` for all if absent.
    #[serde(default)]
    pub damping: Option<Vec<f64>>,
    /// Reference DOFs whose cross FRFs with every other DOF were measured; each mode takes its
    /// shape signs from the reference that moves most in it.
    pub references: Vec<DofSpec>,
}

/// One nodal DOF of a data file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DofSpec {
    /// Node id (as in the file, before `file_frame.node_offset`).
    pub node: u64,
    /// `ux`, `uy`, `uz`, `rx`, `ry` or `rz`.
    pub direction: String,
}

/// FE matrices in files, paths relative to the machine file's directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MatricesSpec {
    /// Stiffness matrix, Matrix Market coordinate format (N/m, N·m/rad; symmetric or general).
    pub stiffness: String,
    /// Mass matrix, Matrix Market coordinate format (kg, kg·m²).
    pub mass: String,
    /// CSV `row,node,direction` mapping every matrix row (1-based) to a node DOF (`ux`…`rz`).
    pub dofs: String,
    /// CSV `node,x,y,z` of node coordinates in this substructure's frame (m).
    pub nodes: String,
}

/// Mode selection: a count, or every mode up to a frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModeSelection {
    /// Keep the lowest `count` modes.
    #[serde(default)]
    pub count: Option<usize>,
    /// Keep the modes with natural frequency up to this value (Hz).
    #[serde(default)]
    pub up_to_hz: Option<f64>,
    /// Add the static flexibility of the modes the selection leaves out (residual flexibility)
    /// to every receptance: it restores the low-frequency compliance truncation loses. Formed
    /// at the nodes the contacts and points use: summed over the modes left out for a built-in
    /// or matrix model solved densely (fewer than 1000 free DOFs) or a modal file's modes
    /// beyond the selection, by static solves for a mesh the sparse eigensolver solves.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub residual: bool,
}

/// A built-in FE model: hex8 boxes and beams, tied together by patch links, with fixed regions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FeSpec {
    /// Default material of the model's elements.
    #[serde(default)]
    pub material: MaterialSpec,
    /// Meshed boxes of hex8 solids.
    #[serde(default)]
    pub boxes: Vec<BoxSpec>,
    /// Straight lines of 3-D beam elements (round sections).
    #[serde(default)]
    pub beams: Vec<BeamSpec>,
    /// Stiff RBE3-like links from a beam end to the rigid motion of a node region.
    #[serde(default)]
    pub links: Vec<LinkSpec>,
    /// Regions whose nodes are fixed (clamped).
    #[serde(default)]
    pub fixed: Vec<RegionSpec>,
}

/// A material: a named one (`steel`, `cast_iron`) or explicit constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum MaterialSpec {
    /// `steel` (210 GPa, 0.3, 7850 kg/m³) or `cast_iron` (110 GPa, 0.26, 7200 kg/m³).
    Named(String),
    /// Explicit constants.
    Custom {
        /// Young's modulus (Pa).
        youngs_modulus: f64,
        /// Poisson's ratio (–).
        poisson_ratio: f64,
        /// Density (kg/m³).
        density: f64,
    },
}

impl Default for MaterialSpec {
    fn default() -> Self {
        MaterialSpec::Named("steel".into())
    }
}

/// A box `[origin, origin + size]` meshed with `divisions` hex8 elements per axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower corner in the substructure frame (m).
    pub origin: [f64; 3],
    /// Edge lengths (m).
    pub size: [f64; 3],
    /// Elements along x, y, z.
    pub divisions: [usize; 3],
    /// Material (the model's default if absent).
    #[serde(default)]
    pub material: Option<MaterialSpec>,
}

/// A straight beam line of round section. Beams whose end points coincide share that node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeamSpec {
    /// Name, so links can refer to its ends.
    pub name: String,
    /// Start point in the substructure frame (m).
    pub from: [f64; 3],
    /// End point (m).
    pub to: [f64; 3],
    /// Number of elements.
    pub elements: usize,
    /// Diameter of the solid round section (m).
    pub diameter: f64,
    /// Material (the model's default if absent).
    #[serde(default)]
    pub material: Option<MaterialSpec>,
}

/// A link between a beam end and the least-squares rigid motion of the nodes in a region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Beam name.
    pub beam: String,
    /// Which end of the beam.
    pub end: BeamEnd,
    /// Region whose nodes form the patch.
    pub region: RegionSpec,
    /// Translational stiffness (N/m).
    pub stiffness: f64,
    /// Rotational stiffness (N·m/rad).
    pub rotational_stiffness: f64,
}

/// An end of a beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BeamEnd {
    /// The `from` end.
    Start,
    /// The `to` end.
    End,
}

/// An axis-aligned box region `[min, max]` (inclusive, with a 1e-9 relative tolerance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// A machine axis: give exactly one of `linear` or `rotary`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Unique name (e.g. `x`, `z`, `c`).
    pub name: String,
    /// A linear axis.
    #[serde(default)]
    pub linear: Option<LinearAxisSpec>,
    /// A rotary axis.
    #[serde(default)]
    pub rotary: Option<RotaryAxisSpec>,
}

impl AxisSpec {
    /// The stroke (m) of a linear axis or the range (degrees) of a rotary one.
    pub fn range(&self) -> Option<[f64; 2]> {
        self.linear
            .as_ref()
            .map(|l| l.stroke)
            .or(self.rotary.as_ref().map(|r| r.range_deg))
    }
}

/// A linear axis: motion along a direction of the parent frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinearAxisSpec {
    /// Direction in the parent frame (normalised on load).
    pub direction: [f64; 3],
    /// Stroke `[min, max]` (m).
    pub stroke: [f64; 2],
}

/// A rotary axis: rotation about a line of the parent frame (right-hand rule).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RotaryAxisSpec {
    /// A point on the axis line (m).
    pub point: [f64; 3],
    /// Direction of the axis line (normalised on load).
    pub direction: [f64; 3],
    /// Angle range `[min, max]` (degrees).
    pub range_deg: [f64; 2],
}

/// Placement of one substructure in its parent's frame (the root has no parent).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    /// The substructure placed.
    pub substructure: String,
    /// Parent substructure; absent for the fixed base (the root).
    #[serde(default)]
    pub parent: Option<String>,
    /// Axis moving this substructure relative to its parent.
    #[serde(default)]
    pub axis: Option<String>,
    /// Offset of this substructure's frame in the parent frame at axis value 0 (m).
    #[serde(default)]
    pub offset: [f64; 3],
}

/// A named point: give exactly one of `node`, `near` or `patch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Unique name.
    pub name: String,
    /// Substructure the point belongs to.
    pub substructure: String,
    /// A node id of the substructure's model.
    #[serde(default)]
    pub node: Option<u64>,
    /// The node nearest to a coordinate.
    #[serde(default)]
    pub near: Option<NearSpec>,
    /// A virtual point of the nodes in a region.
    #[serde(default)]
    pub patch: Option<PatchSpec>,
}

/// The node nearest to `at`, which must lie within `tolerance`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NearSpec {
    /// Coordinate in the substructure frame (m).
    pub at: [f64; 3],
    /// Largest accepted distance (m).
    pub tolerance: f64,
}

/// A virtual point of the nodes in a region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PatchSpec {
    /// Region of the patch nodes (m).
    pub region: RegionSpec,
    /// Reference point (m); the patch centroid if absent.
    #[serde(default)]
    pub centre: Option<[f64; 3]>,
    /// 3 (translations) or 6 (rigid) DOFs.
    #[serde(default = "default_point_dofs")]
    pub dofs: u8,
}

fn default_point_dofs() -> u8 {
    3
}

/// A contact pair: a carriage patch fixed in the moving body, sliding over a track on the other
/// body; the track nodes inside the carriage's window are in contact at each pose. A bolted
/// joint is the same with bodies that do not move relative to each other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Unique name.
    pub name: String,
    /// The carriage side (patch fixed in its substructure).
    pub carriage: SideSpec,
    /// The track side (candidate node set on its substructure).
    pub track: SideSpec,
    /// Contact window, a box in the carriage frame (m): track nodes inside it are in contact.
    pub window: RegionSpec,
    /// Virtual-point DOFs used on both sides: 3 or 6.
    #[serde(default = "default_point_dofs")]
    pub dofs: u8,
    /// The joint law, in a frame that moves with the carriage.
    pub joint: JointSpec,
}

/// One side of a contact: a substructure and a region of its nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SideSpec {
    /// Substructure name.
    pub substructure: String,
    /// Region of candidate nodes in that substructure's frame (m).
    pub region: RegionSpec,
}

/// A joint: axes (rows, in the carriage frame; identity if absent) and a law per direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Joint axes as rows of an orthonormal, right-handed matrix.
    #[serde(default)]
    pub frame: Option<[[f64; 3]; 3]>,
    /// One law per direction: 3 (translations) or 6 (then rotations).
    pub directions: Vec<DirectionLaw>,
}

/// A joint direction: `free`, `rigid`, or a spring–damper.
// Read by hand rather than as serde's untagged enum, whose one message for every mistake ("did
// not match any variant") names neither the field nor the value: a word is the keyword, a
// mapping the spring–damper with its fields checked by name.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum DirectionLaw {
    /// `free` or `rigid`.
    Keyword(String),
    /// A spring–damper.
    Flexible {
        /// Stiffness (N/m, or N·m/rad for rotations).
        stiffness: f64,
        /// Viscous damping (N·s/m); give this or `damping_ratio`.
        #[serde(default)]
        damping: Option<f64>,
        /// Joint damping ratio ζ_j (–): c = 2 ζ_j √(k m).
        #[serde(default)]
        damping_ratio: Option<f64>,
        /// Reference mass m of the damping ratio (kg); 1 kg as in Law & Ihlenfeldt 2015.
        #[serde(default)]
        reference_mass: Option<f64>,
    },
}

/// The spring–damper's fields, as `DirectionLaw::Flexible` holds them.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FlexibleLaw {
    stiffness: f64,
    #[serde(default)]
    damping: Option<f64>,
    #[serde(default)]
    damping_ratio: Option<f64>,
    #[serde(default)]
    reference_mass: Option<f64>,
}

impl<'de> Deserialize<'de> for DirectionLaw {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Law;
        impl<'de> serde::de::Visitor<'de> for Law {
            type Value = DirectionLaw;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "a joint direction: `free`, `rigid` or { stiffness: N/m, damping_ratio: ζ } (or damping: N·s/m)",
                )
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<DirectionLaw, E> {
                Ok(DirectionLaw::Keyword(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<DirectionLaw, A::Error> {
                let law = FlexibleLaw::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(DirectionLaw::Flexible {
                    stiffness: law.stiffness,
                    damping: law.damping,
                    damping_ratio: law.damping_ratio,
                    reference_mass: law.reference_mass,
                })
            }
        }
        deserializer.deserialize_any(Law)
    }
}

/// A receptance to compute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Unique name (file names derive from it).
    pub name: String,
    /// Response point.
    pub point: String,
    /// Response directions at the named points (`x`, `y`, `z`; named points carry translations only).
    pub directions: Vec<String>,
    /// Excitation point for a cross receptance (the response point if absent: direct).
    #[serde(default)]
    pub excitation: Option<String>,
    /// Workpiece point for the relative tool–workpiece receptance: response and excitation are
    /// tool minus workpiece, with an equal and opposite force pair.
    #[serde(default)]
    pub relative_to: Option<String>,
}

/// Positions: give exactly one of `grid`, `list` or `csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PositionsSpec {
    /// A full grid: per axis name, evenly spaced values.
    #[serde(default)]
    pub grid: Option<BTreeMap<String, AxisRange>>,
    /// An explicit list of poses, each a map from axis name to value (m or degrees).
    #[serde(default)]
    pub list: Option<Vec<BTreeMap<String, f64>>>,
    /// A CSV toolpath with a header row naming the axes, one pose per row.
    #[serde(default)]
    pub csv: Option<String>,
}

/// `count` evenly spaced values from `from` to `to` inclusive (m or degrees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AxisRange {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (≥ 1).
    pub count: usize,
}

/// One coupling stage of an override: the contacts it couples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Contact names.
    pub contacts: Vec<String>,
}
