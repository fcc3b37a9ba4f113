//! Linear-elastic isotropic material of a planar object in plane stress.

use nalgebra::Matrix3;

/// Why a material was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// Young's modulus must be a positive, finite stress.
    #[error("Young's modulus E = {0} Pa must be positive and finite")]
    Young(f64),
    /// Poisson's ratio must lie in (−1, 0.5); 0.5 (incompressible) makes plane stress singular.
    #[error("Poisson's ratio ν = {0} must satisfy -1 < ν < 0.5")]
    Poisson(f64),
    /// The plate thickness must be a positive, finite length.
    #[error("thickness h = {0} m must be positive and finite")]
    Thickness(f64),
    /// The density must be non-negative and finite.
    #[error("density ρ = {0} kg/m³ must be non-negative and finite")]
    Density(f64),
}

/// Material and thickness of a thin planar object (plane stress, thesis §3.1).
///
/// SI units: `young` in Pa, `thickness` in m, `density` in kg/m³.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Young's modulus E (Pa), > 0.
    pub young: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson: f64,
    /// Plate thickness h (m), > 0.
    pub thickness: f64,
    /// Mass density ρ (kg/m³), ≥ 0 (only gravity loads use it).
    pub density: f64,
}

impl Material {
    /// A validated material.
    pub fn new(young: f64, poisson: f64, thickness: f64, density: f64) -> Result<Self, MaterialError> {
        let m = Self {
            young,
            poisson,
            thickness,
            density,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks the ranges; every solver calls this before using the material.
    pub fn validate(&self) -> Result<(), MaterialError> {
        if !(self.young.is_finite() && self.young > 0.0) {
            return Err(MaterialError::Young(self.young));
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(MaterialError::Poisson(self.poisson));
        }
        if !(self.thickness.is_finite() && self.thickness > 0.0) {
            return Err(MaterialError::Thickness(self.thickness));
        }
        if !(self.density.is_finite() && self.density >= 0.0) {
            return Err(MaterialError::Density(self.density));
        }
        Ok(())
    }

    /// The thesis's rubber-foam square (§5.5, Appendix B): E = 5×10⁴ Pa, ν = 0.3,
    /// h = 0.0254 m, ρ = 30 kg/m³ (a typical foam density; the thesis does not give one).
    pub fn foam() -> Self {
        Self {
            young: 5.0e4,
            poisson: 0.3,
            thickness: 0.0254,
            density: 30.0,
        }
    }

    /// Plane-stress constitutive matrix D, σ = D ε with ε = (εx, εy, γxy) — the
    /// quadratic form of (3.2).
    pub fn plane_stress_matrix(&self) -> Matrix3<f64> {
        let e = self.young / (1.0 - self.poisson * self.poisson);
        let nu = self.poisson;
        Matrix3::new(e, e * nu, 0.0, e * nu, e, 0.0, 0.0, 0.0, e * (1.0 - nu) / 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_enforced() {
        assert_eq!(Material::new(0.0, 0.3, 1.0, 0.0), Err(MaterialError::Young(0.0)));
        assert_eq!(
            Material::new(1.0, 0.5, 1.0, 0.0),
            Err(MaterialError::Poisson(0.5))
        );
        assert_eq!(
            Material::new(1.0, -1.0, 1.0, 0.0),
            Err(MaterialError::Poisson(-1.0))
        );
        assert!(matches!(
            Material::new(1.0, f64::NAN, 1.0, 0.0),
            Err(MaterialError::Poisson(_))
        ));
        assert_eq!(
            Material::new(1.0, 0.3, 0.0, 0.0),
            Err(MaterialError::Thickness(0.0))
        );
        assert_eq!(
            Material::new(1.0, 0.3, 1.0, -1.0),
            Err(MaterialError::Density(-1.0))
        );
        assert!(Material::new(1.0, 0.49, 1.0, 0.0).is_ok());
    }
}
