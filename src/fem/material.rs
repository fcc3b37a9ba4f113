//! Linear-elastic isotropic materials: a planar object in plane stress ([`Material`], with
//! its thickness) and a 3D solid ([`SolidMaterial`], (6.2)–(6.7)). Both validate E, ν and the
//! density the same way ([`ElasticMaterial`]).

use nalgebra::{Matrix3, Matrix6};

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
        check_elastic(self.young, self.poisson, self.density)?;
        if !(self.thickness.is_finite() && self.thickness > 0.0) {
            return Err(MaterialError::Thickness(self.thickness));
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

/// Checks Young's modulus, Poisson's ratio and the density (in that order).
fn check_elastic(young: f64, poisson: f64, density: f64) -> Result<(), MaterialError> {
    if !(young.is_finite() && young > 0.0) {
        return Err(MaterialError::Young(young));
    }
    if !(poisson.is_finite() && poisson > -1.0 && poisson < 0.5) {
        return Err(MaterialError::Poisson(poisson));
    }
    if !(density.is_finite() && density >= 0.0) {
        return Err(MaterialError::Density(density));
    }
    Ok(())
}

/// What every element's material offers the generic FEM code.
pub trait ElasticMaterial: Copy + std::fmt::Debug + Send + Sync {
    /// Checks the ranges; every assembly calls this before using the material.
    fn validate(&self) -> Result<(), MaterialError>;
    /// Mass density ρ (kg/m³).
    fn density(&self) -> f64;
}

impl ElasticMaterial for Material {
    fn validate(&self) -> Result<(), MaterialError> {
        Material::validate(self)
    }
    fn density(&self) -> f64 {
        self.density
    }
}

/// Isotropic linear-elastic material of a 3D solid (thesis (6.2)–(6.7)).
///
/// SI units: `young` in Pa, `density` in kg/m³.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolidMaterial {
    /// Young's modulus E (Pa), > 0.
    pub young: f64,
    /// Poisson's ratio ν, in (−1, 0.5): (6.2)–(6.4) divide by 1 − 2ν.
    pub poisson: f64,
    /// Mass density ρ (kg/m³), ≥ 0 (only gravity loads use it).
    pub density: f64,
}

impl SolidMaterial {
    /// A validated material.
    pub fn new(young: f64, poisson: f64, density: f64) -> Result<Self, MaterialError> {
        check_elastic(young, poisson, density)?;
        Ok(Self {
            young,
            poisson,
            density,
        })
    }

    /// The Chapter 7 jelly: E = 3×10³ Pa, ν = 0.4, ρ = 960 kg/m³ (§7.2).
    pub fn jelly() -> Self {
        Self {
            young: 3.0e3,
            poisson: 0.4,
            density: 960.0,
        }
    }

    /// The Chapter 7 sphere: E = 2.5×10⁵ Pa, ν = 0.3, ρ = 700 kg/m³ (§7.1).
    pub fn sphere() -> Self {
        Self {
            young: 2.5e5,
            poisson: 0.3,
            density: 700.0,
        }
    }

    /// The rubber foam of §5.5 as a solid: E = 5×10⁴ Pa, ν = 0.3, ρ = 30 kg/m³.
    pub fn foam() -> Self {
        Self {
            young: 5.0e4,
            poisson: 0.3,
            density: 30.0,
        }
    }

    /// Lamé parameters (λ, μ): λ = Eν/((1+ν)(1−2ν)), μ = E/(2(1+ν)).
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu)))
    }

    /// Constitutive matrix D, σ = D ε with ε = (εx, εy, εz, γxy, γyz, γzx): (6.2)–(6.7).
    pub fn isotropic_matrix(&self) -> Matrix6<f64> {
        let (lambda, mu) = self.lame();
        let mut d = Matrix6::zeros();
        for i in 0..3 {
            for j in 0..3 {
                d[(i, j)] = lambda;
            }
            d[(i, i)] = lambda + 2.0 * mu;
            d[(3 + i, 3 + i)] = mu;
        }
        d
    }
}

impl ElasticMaterial for SolidMaterial {
    fn validate(&self) -> Result<(), MaterialError> {
        check_elastic(self.young, self.poisson, self.density)
    }
    fn density(&self) -> f64 {
        self.density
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

    #[test]
    fn solid_ranges_and_the_isotropic_matrix() {
        assert_eq!(
            SolidMaterial::new(-1.0, 0.3, 0.0),
            Err(MaterialError::Young(-1.0))
        );
        assert_eq!(
            SolidMaterial::new(1.0, 0.5, 0.0),
            Err(MaterialError::Poisson(0.5))
        );
        assert_eq!(
            SolidMaterial::new(1.0, 0.3, -2.0),
            Err(MaterialError::Density(-2.0))
        );
        assert!(matches!(
            SolidMaterial::new(f64::NAN, 0.3, 0.0),
            Err(MaterialError::Young(_))
        ));
        // (6.2): σx = E/((1+ν)(1−2ν)) [(1−ν) εx + ν εy + ν εz]; (6.5): τxy = E/(2(1+ν)) γxy.
        let m = SolidMaterial::new(3.0, 0.25, 0.0).unwrap();
        let d = m.isotropic_matrix();
        let c = 3.0 / (1.25 * 0.5);
        assert!((d[(0, 0)] - c * 0.75).abs() < 1e-14);
        assert!((d[(0, 1)] - c * 0.25).abs() < 1e-14);
        assert!((d[(3, 3)] - 3.0 / 2.5).abs() < 1e-14);
        assert_eq!(d[(0, 3)], 0.0);
    }
}
