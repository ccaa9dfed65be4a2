//! A description's names and choices, resolved once by [`crate::validate()`]: typed ids into the
//! machine's lists ([`SubId`], [`ContactId`], [`AxisId`], [`NamedId`]) and the typed form of
//! every choice the YAML spells as text or as several optional keys (an axis's motion, a named
//! point's source, a point's DOFs, a joint's laws, an output's directions).
//!
//! Invariant: an id handed out by a [`crate::Machine`] indexes that machine's lists, so the
//! crate looks nothing up by name after validation and no lookup can fail. An id means nothing
//! to another machine: the accessors index by it as a slice does (another machine's id past
//! this one's lists panics), and the functions that take ids from a caller
//! ([`crate::verify::direct_at_points`]) check them first.

use rcsa_core::{Direction, JointDirection, PointKind};
use serde::Serialize;

use crate::schema::{DirectionLaw, MachineFile, RegionSpec};

macro_rules! id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
        #[serde(transparent)]
        pub struct $name(usize);

        impl $name {
            /// The position in the description's list.
            pub fn index(self) -> usize {
                self.0
            }

            /// Ids `0..n` (the machine's list of that kind has `n` entries).
            pub(crate) fn all(n: usize) -> impl DoubleEndedIterator<Item = Self> + ExactSizeIterator + Clone {
                (0..n).map(Self)
            }

            /// Id `i` of a list with more than `i` entries.
            #[allow(dead_code)]
            pub(crate) const fn new(i: usize) -> Self {
                Self(i)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

id!(
    /// A substructure: its place in `substructures`.
    SubId
);
id!(
    /// A contact: its place in `contacts`.
    ContactId
);
id!(
    /// An axis: its place in `axes`.
    AxisId
);
id!(
    /// A named point: its place in `points`.
    NamedId
);

/// The DOFs of a virtual point: the YAML's `dofs: 3` or `dofs: 6`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PointDofs {
    /// Three translations.
    Translations,
    /// Three translations and three rotations (a rigid patch).
    Rigid,
}

impl PointDofs {
    /// The YAML's count, if it is 3 or 6.
    pub fn from_count(count: u8) -> Option<Self> {
        match count {
            3 => Some(Self::Translations),
            6 => Some(Self::Rigid),
            _ => None,
        }
    }

    /// 3 or 6.
    pub fn count(self) -> usize {
        match self {
            Self::Translations => 3,
            Self::Rigid => 6,
        }
    }

    /// The virtual point's kind in rcsa-core.
    pub fn kind(self) -> PointKind {
        match self {
            Self::Translations => PointKind::Translational,
            Self::Rigid => PointKind::Rigid,
        }
    }
}

/// How an axis moves its substructure relative to the parent (directions are unit vectors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Translation along `direction`; values in m.
    Linear {
        /// Unit direction in the parent frame.
        direction: [f64; 3],
    },
    /// Rotation about the line through `point` along `direction` (right-hand rule); values in
    /// degrees.
    Rotary {
        /// A point of the axis line (m).
        point: [f64; 3],
        /// Unit direction of the axis line.
        direction: [f64; 3],
    },
}

/// An axis: its motion and its range (stroke in m, or angles in degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// The motion.
    pub motion: Motion,
    /// `[min, max]`.
    pub range: [f64; 2],
}

impl Axis {
    /// The unit of its values: `m` or `°`.
    pub fn unit(&self) -> &'static str {
        match self.motion {
            Motion::Linear { .. } => "m",
            Motion::Rotary { .. } => "°",
        }
    }

    /// A rotary axis turns the receptances of what it carries.
    pub fn is_rotary(&self) -> bool {
        matches!(self.motion, Motion::Rotary { .. })
    }
}

/// Where a substructure sits in the kinematic tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The parent (`None` for the root, the fixed base).
    pub parent: Option<SubId>,
    /// The axis moving it relative to the parent.
    pub axis: Option<AxisId>,
    /// Its frame's offset in the parent frame at axis value 0 (m).
    pub offset: [f64; 3],
}

/// A contact's two sides, point DOFs and joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The carriage's substructure.
    pub carriage: SubId,
    /// The track's substructure.
    pub track: SubId,
    /// The virtual points' DOFs on both sides.
    pub dofs: PointDofs,
    /// The joint axes as rows, in the carriage frame.
    pub joint_frame: [[f64; 3]; 3],
    /// One law per DOF (translations, then rotations).
    pub laws: Vec<JointDirection>,
}

/// Where a named point's DOFs come from: the YAML's one of `node`, `near`, `patch`.
#[derive(Debug, Clone, PartialEq)]
pub enum PointSource {
    /// A node of the model.
    Node(u64),
    /// The node nearest to `at`, within `tolerance` (m).
    Near {
        /// Coordinate in the substructure frame (m).
        at: [f64; 3],
        /// Largest accepted distance (m).
        tolerance: f64,
    },
    /// A virtual point of the nodes in `region`.
    Patch {
        /// Region of the patch nodes.
        region: RegionSpec,
        /// Reference point; the patch centroid if `None`.
        centre: Option<[f64; 3]>,
        /// The virtual point's DOFs.
        dofs: PointDofs,
    },
}

/// A named point: its substructure and source.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPoint {
    /// The substructure it belongs to.
    pub sub: SubId,
    /// Its source.
    pub source: PointSource,
}

/// An output: the named points and directions of a receptance.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// The response point.
    pub point: NamedId,
    /// The excitation point (the response point for a direct receptance).
    pub excitation: NamedId,
    /// The workpiece point of a relative receptance.
    pub relative_to: Option<NamedId>,
    /// Translations, in the YAML's order.
    pub directions: Vec<Direction>,
}

/// Everything [`crate::validate()`] resolves.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Resolved {
    pub(crate) placements: Vec<Placement>,
    pub(crate) axes: Vec<Axis>,
    pub(crate) contacts: Vec<Contact>,
    pub(crate) points: Vec<NamedPoint>,
    pub(crate) outputs: Vec<Output>,
    pub(crate) stages: Option<Vec<Vec<ContactId>>>,
}

/// A name's id: its place in a list of names.
fn find(names: &[&str], name: &str) -> Option<usize> {
    names.iter().position(|n| *n == name)
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.map(|x| x / n)
}

/// The joint law of one YAML direction.
pub(crate) fn law(d: &DirectionLaw) -> Option<JointDirection> {
    match d {
        DirectionLaw::Keyword(k) if k == "rigid" => Some(JointDirection::Rigid),
        DirectionLaw::Keyword(k) if k == "free" => Some(JointDirection::Free),
        DirectionLaw::Keyword(_) => None,
        DirectionLaw::Flexible {
            stiffness,
            damping,
            damping_ratio,
            reference_mass,
        } => Some(match (damping, damping_ratio) {
            (Some(c), _) => JointDirection::flexible(*stiffness, *c),
            (None, Some(z)) => JointDirection::with_damping_ratio(
                *stiffness,
                *z,
                reference_mass.unwrap_or(rcsa_core::joint::DEFAULT_REFERENCE_MASS),
            ),
            (None, None) => JointDirection::flexible(*stiffness, 0.0),
        }),
    }
}

impl Resolved {
    /// Resolves a description that validation found no problem in; `None` where it still finds
    /// something unresolvable (validation reports every such case first).
    pub(crate) fn of(f: &MachineFile) -> Option<Self> {
        let subs: Vec<&str> = f.substructures.iter().map(|s| s.name.as_str()).collect();
        let axis_names: Vec<&str> = f.axes.iter().map(|a| a.name.as_str()).collect();
        let point_names: Vec<&str> = f.points.iter().map(|p| p.name.as_str()).collect();
        let contact_names: Vec<&str> = f.contacts.iter().map(|c| c.name.as_str()).collect();
        let sub = |name: &str| find(&subs, name).map(SubId);
        let named = |name: &str| find(&point_names, name).map(NamedId);

        let placements = f
            .substructures
            .iter()
            .map(|s| {
                let p = f.kinematics.iter().find(|p| p.substructure == s.name)?;
                Some(Placement {
                    parent: match &p.parent {
                        Some(name) => Some(sub(name)?),
                        None => None,
                    },
                    axis: match &p.axis {
                        Some(name) => Some(AxisId(find(&axis_names, name)?)),
                        None => None,
                    },
                    offset: p.offset,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        let axes = f
            .axes
            .iter()
            .map(|a| match (&a.linear, &a.rotary) {
                (Some(l), None) => Some(Axis {
                    motion: Motion::Linear {
                        direction: unit(l.direction),
                    },
                    range: l.stroke,
                }),
                (None, Some(r)) => Some(Axis {
                    motion: Motion::Rotary {
                        point: r.point,
                        direction: unit(r.direction),
                    },
                    range: r.range_deg,
                }),
                _ => None,
            })
            .collect::<Option<Vec<_>>>()?;
        let contacts = f
            .contacts
            .iter()
            .map(|c| {
                Some(Contact {
                    carriage: sub(&c.carriage.substructure)?,
                    track: sub(&c.track.substructure)?,
                    dofs: PointDofs::from_count(c.dofs)?,
                    joint_frame: c
                        .joint
                        .frame
                        .unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                    laws: c.joint.directions.iter().map(law).collect::<Option<Vec<_>>>()?,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        let points = f
            .points
            .iter()
            .map(|p| {
                let source = match (p.node, &p.near, &p.patch) {
                    (Some(n), None, None) => PointSource::Node(n),
                    (None, Some(near), None) => PointSource::Near {
                        at: near.at,
                        tolerance: near.tolerance,
                    },
                    (None, None, Some(patch)) => PointSource::Patch {
                        region: patch.region.clone(),
                        centre: patch.centre,
                        dofs: PointDofs::from_count(patch.dofs)?,
                    },
                    _ => return None,
                };
                Some(NamedPoint {
                    sub: sub(&p.substructure)?,
                    source,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        let outputs = f
            .outputs
            .iter()
            .map(|o| {
                let point = named(&o.point)?;
                Some(Output {
                    point,
                    excitation: match &o.excitation {
                        Some(e) => named(e)?,
                        None => point,
                    },
                    relative_to: match &o.relative_to {
                        Some(w) => Some(named(w)?),
                        None => None,
                    },
                    directions: o
                        .directions
                        .iter()
                        .map(|d| Direction::parse(d))
                        .collect::<Option<Vec<_>>>()?,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        let stages = match &f.stages {
            Some(stages) => Some(
                stages
                    .iter()
                    .map(|st| {
                        st.contacts
                            .iter()
                            .map(|c| find(&contact_names, c).map(ContactId))
                            .collect::<Option<Vec<_>>>()
                    })
                    .collect::<Option<Vec<_>>>()?,
            ),
            None => None,
        };
        Some(Self {
            placements,
            axes,
            contacts,
            points,
            outputs,
            stages,
        })
    }
}
