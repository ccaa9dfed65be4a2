//! Joints between the two points of a contact pair (THEORY §5): per direction of a joint frame,
//! free, flexible with complex stiffness k + iωc, or rigid.

use crate::c64;
use crate::error::{CoreError, Result};

/// Behaviour of one joint direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointDirection {
    /// Transmits nothing (e.g. a guide's direction of motion): dropped from the constraints.
    Free,
    /// Spring k (N/m or N·m/rad) with viscous damper c (N·s/m or N·m·s/rad).
    Flexible {
        /// Stiffness, > 0.
        stiffness: f64,
        /// Viscous damping coefficient, ≥ 0.
        damping: f64,
    },
    /// Enforces equal motion (K⁻¹ = 0).
    Rigid,
}

impl JointDirection {
    /// A spring–damper.
    pub fn flexible(stiffness: f64, damping: f64) -> Self {
        JointDirection::Flexible { stiffness, damping }
    }

    /// A spring whose damping comes from a joint damping ratio: c = 2 ζ_j √(k m), with the
    /// reference mass m (the paper takes 1 kg, see [`DEFAULT_REFERENCE_MASS`]).
    pub fn with_damping_ratio(stiffness: f64, zeta: f64, reference_mass: f64) -> Self {
        let c = 2.0 * zeta * (stiffness * reference_mass).sqrt();
        JointDirection::Flexible { stiffness, damping: c }
    }

    /// Compliance 1 / (k + iωc): `None` for a free direction, 0 for a rigid one.
    pub fn compliance(&self, omega: f64) -> Option<c64> {
        match *self {
            JointDirection::Free => None,
            JointDirection::Rigid => Some(c64::new(0.0, 0.0)),
            JointDirection::Flexible { stiffness, damping } => Some(c64::new(stiffness, omega * damping).inv()),
        }
    }

    /// Complex stiffness k + iωc (0 for free; rigid has none).
    pub fn stiffness(&self, omega: f64) -> Option<c64> {
        match *self {
            JointDirection::Free => Some(c64::new(0.0, 0.0)),
            JointDirection::Rigid => None,
            JointDirection::Flexible { stiffness, damping } => Some(c64::new(stiffness, omega * damping)),
        }
    }
}

/// The paper's reference mass for joint damping ratios, 1 kg.
pub const DEFAULT_REFERENCE_MASS: f64 = 1.0;

/// A joint: a frame (rows are the joint axes in the common frame of the two points) and the
/// behaviour along each axis: 3 translations, or 3 translations then 3 rotations.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    frame: [[f64; 3]; 3],
    directions: Vec<JointDirection>,
}

impl Joint {
    /// A joint with axes `frame` (orthonormal rows, right-handed). `name` labels errors.
    pub fn new(name: &str, frame: [[f64; 3]; 3], directions: Vec<JointDirection>) -> Result<Self> {
        let bad = |direction: usize, reason: String| CoreError::InvalidJoint {
            joint: name.to_string(),
            direction,
            reason,
        };
        if directions.len() != 3 && directions.len() != 6 {
            return Err(bad(
                directions.len(),
                format!("{} directions given; a joint has 3 or 6", directions.len()),
            ));
        }
        for (d, dir) in directions.iter().enumerate() {
            if let JointDirection::Flexible { stiffness, damping } = *dir {
                if !(stiffness.is_finite() && stiffness > 0.0) {
                    return Err(bad(
                        d,
                        format!("stiffness {stiffness} must be positive and finite (use `free` for none)"),
                    ));
                }
                if !(damping.is_finite() && damping >= 0.0) {
                    return Err(bad(d, format!("damping {damping} must be non-negative and finite")));
                }
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| frame[i][k] * frame[j][k]).sum();
                let expect = if i == j { 1.0 } else { 0.0 };
                if !dot.is_finite() || (dot - expect).abs() > 1e-9 {
                    return Err(bad(
                        6,
                        format!("frame axes {i} and {j} are not orthonormal (dot = {dot})"),
                    ));
                }
            }
        }
        let f = frame;
        let det = f[0][0] * (f[1][1] * f[2][2] - f[1][2] * f[2][1]) - f[0][1] * (f[1][0] * f[2][2] - f[1][2] * f[2][0])
            + f[0][2] * (f[1][0] * f[2][1] - f[1][1] * f[2][0]);
        if det < 0.0 {
            return Err(bad(6, "frame is left-handed".into()));
        }
        Ok(Self { frame, directions })
    }

    /// A joint whose axes are the common frame's x, y, z.
    pub fn axis_aligned(name: &str, directions: Vec<JointDirection>) -> Result<Self> {
        Self::new(name, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], directions)
    }

    /// Same behaviour in the three translations (3-DOF joint).
    pub fn isotropic(name: &str, direction: JointDirection) -> Result<Self> {
        Self::axis_aligned(name, vec![direction; 3])
    }

    /// Joint axes (rows).
    pub fn frame(&self) -> &[[f64; 3]; 3] {
        &self.frame
    }

    /// Per-direction behaviour.
    pub fn directions(&self) -> &[JointDirection] {
        &self.directions
    }

    /// 3 or 6.
    pub fn ndofs(&self) -> usize {
        self.directions.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_ratio_and_compliance() {
        let d = JointDirection::with_damping_ratio(187e6, 0.1, 1.0);
        let JointDirection::Flexible { damping, .. } = d else {
            panic!()
        };
        assert!((damping - 2.0 * 0.1 * 187e6f64.sqrt()).abs() < 1e-9);
        let c = d.compliance(100.0).unwrap();
        let k = d.stiffness(100.0).unwrap();
        assert!((c * k - c64::new(1.0, 0.0)).norm() < 1e-14);
        assert_eq!(JointDirection::Rigid.compliance(1.0), Some(c64::new(0.0, 0.0)));
        assert_eq!(JointDirection::Free.compliance(1.0), None);
    }

    #[test]
    fn rejects_bad_joints() {
        assert!(Joint::isotropic("j", JointDirection::flexible(-1.0, 0.0)).is_err());
        assert!(Joint::isotropic("j", JointDirection::flexible(1.0, f64::NAN)).is_err());
        assert!(Joint::axis_aligned("j", vec![JointDirection::Rigid; 4]).is_err());
        let e = Joint::new(
            "left",
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
            vec![JointDirection::Rigid; 3],
        );
        assert!(e.unwrap_err().to_string().contains("left"));
        assert!(Joint::new(
            "skew",
            [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            vec![JointDirection::Rigid; 3]
        )
        .is_err());
    }
}
