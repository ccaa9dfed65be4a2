//! DOF labels: a point (node or virtual point) id plus a direction, and ordered sets of them.

use std::collections::HashMap;
use std::fmt;

use crate::error::{CoreError, Result};

/// One of the six motion directions of a point, in the FBS community's vocabulary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Direction {
    /// Translation along x.
    Ux,
    /// Translation along y.
    Uy,
    /// Translation along z.
    Uz,
    /// Rotation about x (right-hand rule).
    Rx,
    /// Rotation about y.
    Ry,
    /// Rotation about z.
    Rz,
}

impl Direction {
    /// All six directions in canonical order.
    pub const ALL: [Direction; 6] = [
        Direction::Ux,
        Direction::Uy,
        Direction::Uz,
        Direction::Rx,
        Direction::Ry,
        Direction::Rz,
    ];
    /// The three translations.
    pub const TRANSLATIONS: [Direction; 3] = [Direction::Ux, Direction::Uy, Direction::Uz];

    /// Index 0..6 in canonical order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The direction with canonical index `i` (0..6).
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }

    /// Motion label: `ux` … `rz`.
    pub fn label(self) -> &'static str {
        ["ux", "uy", "uz", "rx", "ry", "rz"][self.index()]
    }

    /// Load label paired with this motion: `fx` … `mz`.
    pub fn load_label(self) -> &'static str {
        ["fx", "fy", "fz", "mx", "my", "mz"][self.index()]
    }

    /// Parses `ux`/`fx`/`x` style labels (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        let l = s.to_ascii_lowercase();
        let i = match l.as_str() {
            "ux" | "fx" | "x" => 0,
            "uy" | "fy" | "y" => 1,
            "uz" | "fz" | "z" => 2,
            "rx" | "mx" => 3,
            "ry" | "my" => 4,
            "rz" | "mz" => 5,
            _ => return None,
        };
        Self::from_index(i)
    }

    /// Whether this is a rotation.
    pub fn is_rotation(self) -> bool {
        self.index() >= 3
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// A DOF label: point id and direction, displayed as `12:ux`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dof {
    /// Node or virtual-point id.
    pub point: u64,
    /// Direction.
    pub dir: Direction,
}

impl Dof {
    /// A label from point id and direction.
    pub fn new(point: u64, dir: Direction) -> Self {
        Self { point, dir }
    }

    /// The DOFs `dirs` of one point.
    pub fn of_point(point: u64, dirs: &[Direction]) -> Vec<Dof> {
        dirs.iter().map(|&d| Dof::new(point, d)).collect()
    }
}

impl fmt::Display for Dof {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.point, self.dir)
    }
}

/// An ordered set of unique DOF labels with O(1) lookup.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DofSet {
    dofs: Vec<Dof>,
    index: HashMap<Dof, usize>,
}

impl DofSet {
    /// Builds a set; `context` names it in the duplicate error.
    pub fn new(dofs: Vec<Dof>, context: &str) -> Result<Self> {
        let mut index = HashMap::with_capacity(dofs.len());
        for (i, &d) in dofs.iter().enumerate() {
            if index.insert(d, i).is_some() {
                return Err(CoreError::DuplicateDof {
                    dof: d,
                    context: context.to_string(),
                });
            }
        }
        Ok(Self { dofs, index })
    }

    /// The DOFs `dirs` of every point in `points`, point-major.
    pub fn of_points(points: &[u64], dirs: &[Direction], context: &str) -> Result<Self> {
        Self::new(points.iter().flat_map(|&p| Dof::of_point(p, dirs)).collect(), context)
    }

    /// Number of DOFs.
    pub fn len(&self) -> usize {
        self.dofs.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.dofs.is_empty()
    }

    /// Position of a label, if present.
    pub fn position(&self, dof: &Dof) -> Option<usize> {
        self.index.get(dof).copied()
    }

    /// Position of a label, or an error naming it and `context`.
    pub fn require(&self, dof: &Dof, context: &str) -> Result<usize> {
        self.position(dof).ok_or_else(|| CoreError::UnknownDof {
            dof: *dof,
            context: context.to_string(),
        })
    }

    /// Positions of several labels.
    pub fn require_all(&self, dofs: &[Dof], context: &str) -> Result<Vec<usize>> {
        dofs.iter().map(|d| self.require(d, context)).collect()
    }

    /// The labels in order.
    pub fn as_slice(&self) -> &[Dof] {
        &self.dofs
    }

    /// Iterates over the labels.
    pub fn iter(&self) -> std::slice::Iter<'_, Dof> {
        self.dofs.iter()
    }

    /// Label at position `i`.
    pub fn get(&self, i: usize) -> Dof {
        self.dofs[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_lookup() {
        let s = DofSet::of_points(&[3, 7], &Direction::TRANSLATIONS, "test").unwrap();
        assert_eq!(s.len(), 6);
        assert_eq!(s.position(&Dof::new(7, Direction::Uy)), Some(4));
        assert_eq!(Dof::new(7, Direction::Rz).to_string(), "7:rz");
        assert_eq!(Direction::parse("FY"), Some(Direction::Uy));
        assert_eq!(Direction::parse("mz"), Some(Direction::Rz));
        assert!(Direction::parse("q").is_none());
        let err = DofSet::new(vec![Dof::new(1, Direction::Ux); 2], "patch").unwrap_err();
        assert!(err.to_string().contains("1:ux"));
        assert!(s
            .require(&Dof::new(9, Direction::Ux), "model m")
            .unwrap_err()
            .to_string()
            .contains("9:ux"));
    }
}
