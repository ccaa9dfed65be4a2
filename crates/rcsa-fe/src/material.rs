//! Isotropic materials and beam cross-sections.

use crate::error::{FeError, Result};

/// Linear elastic isotropic material (SI: Pa, –, kg/m³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus E.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Density ρ.
    pub density: f64,
}

impl Material {
    /// A validated material.
    pub fn new(youngs_modulus: f64, poisson_ratio: f64, density: f64) -> Result<Self> {
        let bad = |reason: String| FeError::InvalidProperty {
            what: "material".into(),
            reason,
        };
        if !(youngs_modulus.is_finite() && youngs_modulus > 0.0) {
            return Err(bad(format!("Young's modulus {youngs_modulus} must be positive")));
        }
        if !(poisson_ratio.is_finite() && poisson_ratio > -1.0 && poisson_ratio < 0.5) {
            return Err(bad(format!("Poisson's ratio {poisson_ratio} must lie in (-1, 0.5)")));
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(bad(format!("density {density} must be positive")));
        }
        Ok(Self {
            youngs_modulus,
            poisson_ratio,
            density,
        })
    }

    /// Structural steel: 210 GPa, 0.3, 7850 kg/m³.
    pub fn steel() -> Self {
        Self {
            youngs_modulus: 210e9,
            poisson_ratio: 0.3,
            density: 7850.0,
        }
    }

    /// Grey cast iron (machine frames): 110 GPa, 0.26, 7200 kg/m³.
    pub fn cast_iron() -> Self {
        Self {
            youngs_modulus: 110e9,
            poisson_ratio: 0.26,
            density: 7200.0,
        }
    }

    /// Shear modulus G = E / (2(1+ν)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Beam cross-section properties about the local axes (y, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Area A (m²).
    pub area: f64,
    /// Second moment about local y, I_y (m⁴), bending in the x–z plane.
    pub iy: f64,
    /// Second moment about local z, I_z (m⁴), bending in the x–y plane.
    pub iz: f64,
    /// Torsion constant J (m⁴).
    pub torsion: f64,
    /// Shear correction factor κ; `None` gives Euler–Bernoulli (no shear deformation).
    pub shear_factor: Option<f64>,
}

impl Section {
    /// Solid circle of diameter `d`, Timoshenko with κ = 6(1+ν)/(7+6ν) ≈ 0.886 (ν = 0.3).
    pub fn circle(d: f64) -> Self {
        let r = d / 2.0;
        let i = std::f64::consts::PI * r.powi(4) / 4.0;
        Self {
            area: std::f64::consts::PI * r * r,
            iy: i,
            iz: i,
            torsion: 2.0 * i,
            shear_factor: Some(0.886),
        }
    }

    /// Solid rectangle `b` (local y) × `h` (local z), Timoshenko with κ = 5/6.
    pub fn rectangle(b: f64, h: f64) -> Self {
        let (a, c) = (b.max(h), b.min(h));
        let torsion = a * c.powi(3) * (1.0 / 3.0 - 0.21 * c / a * (1.0 - c.powi(4) / (12.0 * a.powi(4))));
        Self {
            area: b * h,
            iy: b * h.powi(3) / 12.0,
            iz: h * b.powi(3) / 12.0,
            torsion,
            shear_factor: Some(5.0 / 6.0),
        }
    }

    /// The same section without shear deformation (Euler–Bernoulli).
    pub fn euler_bernoulli(mut self) -> Self {
        self.shear_factor = None;
        self
    }

    /// Validates positivity.
    pub fn validate(&self) -> Result<()> {
        let vals = [
            ("area", self.area),
            ("iy", self.iy),
            ("iz", self.iz),
            ("torsion", self.torsion),
        ];
        for (n, v) in vals {
            if !(v.is_finite() && v > 0.0) {
                return Err(FeError::InvalidProperty {
                    what: "section".into(),
                    reason: format!("{n} = {v} must be positive"),
                });
            }
        }
        if let Some(k) = self.shear_factor {
            if !(k.is_finite() && k > 0.0) {
                return Err(FeError::InvalidProperty {
                    what: "section".into(),
                    reason: format!("shear factor {k} must be positive"),
                });
            }
        }
        Ok(())
    }
}
