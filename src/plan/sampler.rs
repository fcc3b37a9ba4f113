//! The truncated normal distributions of the stability-biased sampling (8.43).
//!
//! (8.43) is a product of two independent truncated normals on [0, 1], so each coordinate is
//! drawn on its own. A draw is exact rejection sampling: propose x uniformly on the part of
//! [lo, hi] within 10σ of the mean and accept with probability exp(−(x − e)² / 2σ²) over its
//! largest value on that part. Leaving out the mass beyond 10σ changes the distribution by less
//! than 10⁻²², and the acceptance rate stays above a few percent for any parameters.

use rand::RngExt;

use super::{PlanError, PlanRng};

/// A normal distribution N(mean, σ²) truncated to [lo, hi].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncatedNormal {
    pub mean: f64,
    pub sigma: f64,
    pub lo: f64,
    pub hi: f64,
    /// Proposal interval and the density's peak on it.
    a: f64,
    b: f64,
    peak: f64,
}

impl TruncatedNormal {
    /// N(mean, σ²) truncated to [lo, hi]; the interval must hold non-negligible mass.
    pub fn new(mean: f64, sigma: f64, lo: f64, hi: f64) -> Result<Self, PlanError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(PlanError::InvalidParameter {
                name: "sigma (must be positive)",
                value: sigma,
            });
        }
        if !(mean.is_finite() && lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlanError::InvalidParameter {
                name: "truncation interval / mean",
                value: mean,
            });
        }
        let a = lo.max(mean - 10.0 * sigma);
        let b = hi.min(mean + 10.0 * sigma);
        if a >= b {
            return Err(PlanError::InvalidParameter {
                name: "mean (more than 10 sigma outside the truncation interval)",
                value: mean,
            });
        }
        let mut t = Self {
            mean,
            sigma,
            lo,
            hi,
            a,
            b,
            peak: 0.0,
        };
        t.peak = t.unnormalised(mean.clamp(a, b));
        Ok(t)
    }

    fn unnormalised(&self, x: f64) -> f64 {
        let z = (x - self.mean) / self.sigma;
        (-0.5 * z * z).exp()
    }

    /// One draw.
    pub fn sample(&self, rng: &mut PlanRng) -> f64 {
        loop {
            let x = self.a + (self.b - self.a) * rng.random::<f64>();
            if rng.random::<f64>() * self.peak <= self.unnormalised(x) {
                return x;
            }
        }
    }

    /// The cumulative distribution function, by composite Simpson integration of the density
    /// (used by the statistical tests; 2000 panels give ~1e-12 accuracy for σ ≥ 0.01).
    pub fn cdf(&self, x: f64) -> f64 {
        let integral = |from: f64, to: f64| {
            if to <= from {
                return 0.0;
            }
            let n = 2000;
            let h = (to - from) / n as f64;
            let mut s = self.unnormalised(from) + self.unnormalised(to);
            for k in 1..n {
                s += self.unnormalised(from + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
            }
            s * h / 3.0
        };
        let total = integral(self.lo, self.hi);
        (integral(self.lo, x.clamp(self.lo, self.hi)) / total).clamp(0.0, 1.0)
    }
}

/// The bivariate distribution (8.43) of the cone-angle ratios D = (θ3, θ4)/θm: independent
/// truncated normals on [0, 1]².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeRatioDistribution {
    pub x: TruncatedNormal,
    pub y: TruncatedNormal,
}

impl ConeRatioDistribution {
    /// Means e1, e2 and standard deviations σ1, σ2 (the thesis uses e = 0, σ = 0.5).
    pub fn new(mean: [f64; 2], sigma: [f64; 2]) -> Result<Self, PlanError> {
        Ok(Self {
            x: TruncatedNormal::new(mean[0], sigma[0], 0.0, 1.0)?,
            y: TruncatedNormal::new(mean[1], sigma[1], 0.0, 1.0)?,
        })
    }

    /// One draw of (D1, D2).
    pub fn sample(&self, rng: &mut PlanRng) -> [f64; 2] {
        [self.x.sample(rng), self.y.sample(rng)]
    }
}
