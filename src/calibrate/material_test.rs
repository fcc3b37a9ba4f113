//! Young's modulus and Poisson's ratio from pressed cuboids (thesis Appendix B).
//!
//! A cuboid of sides h, a, b (the thesis records them in decreasing order) stands on the side
//! a × b and is pressed along h by a force F; the changes of its three sides are measured as
//! the magnitudes Δh (shortening), Δa, Δb (widening). Appendix B takes
//!
//! - E = F h / (a b Δh)  (stress over strain, on the undeformed section),
//! - p₁ = −log_{1+Δh/h}(1 − Δa/a) = −ln(1 − Δa/a) / ln(1 + Δh/h),
//! - p₂ = −ln(1 − Δb/b) / ln(1 + Δh/h),
//!
//! and, for an isotropic material, p₁ = p₂ = ν; we report ν = (p₁ + p₂)/2.
//!
//! **A note on the exponents.** With Δ's as magnitudes, the printed formula has both signs
//! turned over compared with the logarithmic (Hencky) strain ratio of a compressed block,
//! ν_H = −ln(1 + Δa/a) / ln(1 − Δh/h) = ln(a′/a) / −ln(h′/h): it is the ratio for a block
//! that *lengthens* by Δh and *narrows* by Δa. For small strains all of p₁, ν_H and the
//! engineering ratio ν_lin = (Δa/a)/(Δh/h) agree to first order, but
//! p₁ ≈ ν_lin (1 + (ε_a + ε_h)/2) while ν_H ≈ ν_lin (1 − (ε_a + ε_h)/2) (ε_h = Δh/h,
//! ε_a = Δa/a): at 5 % compression with ν = 0.3, p₁ is 0.3097 and ν_H 0.2902. We compute p₁,
//! p₂ as the thesis writes them (they give the `poisson` value) and report ν_lin and ν_H
//! beside them. In a linear-elastic model, such as our FEM, ν_lin is exact.
//!
//! [`press_cuboid`] runs the test on our own 3D FEM (Tet4) with frictionless or bonded
//! plates, to see what these formulas give for a known material and a sample's proportions.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::CalibrationError;
use crate::fem::{SolidMaterial, StiffnessAssembler};
use crate::io::{IoError, parse_table};
use crate::mesh::SolidShape;
use crate::solve::{ConstrainedSolver, Ordering};

/// One press-test measurement of Appendix B (SI units: N and m; Δ's are magnitudes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CuboidSample {
    /// Pressing force F (N), > 0.
    pub force: f64,
    /// Side along the press, h (m), > 0.
    pub h: f64,
    /// First lateral side a (m), > 0.
    pub a: f64,
    /// Second lateral side b (m), > 0.
    pub b: f64,
    /// Shortening Δh (m): 0 < Δh < h.
    pub dh: f64,
    /// Widening Δa (m): 0 ≤ Δa < a.
    pub da: f64,
    /// Widening Δb (m): 0 ≤ Δb < b.
    pub db: f64,
}

/// What one sample gives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleEstimate {
    /// E = F h / (a b Δh) (Pa).
    pub young: f64,
    /// p₁ = −ln(1 − Δa/a) / ln(1 + Δh/h).
    pub p1: f64,
    /// p₂ = −ln(1 − Δb/b) / ln(1 + Δh/h).
    pub p2: f64,
    /// ν = (p₁ + p₂)/2.
    pub poisson: f64,
    /// Engineering strain ratio ((Δa/a + Δb/b)/2) / (Δh/h).
    pub poisson_linear: f64,
    /// Logarithmic strain ratio (ln(1 + Δa/a) + ln(1 + Δb/b)) / (−2 ln(1 − Δh/h)).
    pub poisson_hencky: f64,
}

impl CuboidSample {
    /// Checks the ranges (sample index `index` for the message).
    pub fn validate(&self, index: usize) -> Result<(), CalibrationError> {
        let bad = |name, value, why| {
            Err(CalibrationError::Measurement {
                sample: index,
                name,
                value,
                why,
            })
        };
        for (name, v) in [("force", self.force), ("h", self.h), ("a", self.a), ("b", self.b)] {
            if !v.is_finite() {
                return bad(name, v, "is not a finite number");
            }
            if v <= 0.0 {
                return bad(name, v, "must be positive");
            }
        }
        if !self.dh.is_finite() {
            return bad("dh", self.dh, "is not a finite number");
        }
        if self.dh == 0.0 {
            return bad(
                "dh",
                self.dh,
                "must be positive: without a shortening E and the exponents p1, p2 are undefined",
            );
        }
        if self.dh < 0.0 {
            return bad("dh", self.dh, "is a magnitude and must be positive");
        }
        if self.dh >= self.h {
            return bad("dh", self.dh, "must be smaller than h");
        }
        for (name, d, side) in [("da", self.da, self.a), ("db", self.db, self.b)] {
            if !d.is_finite() {
                return bad(name, d, "is not a finite number");
            }
            if d < 0.0 {
                return bad(name, d, "is a magnitude (the widening) and must not be negative");
            }
            if d >= side {
                return bad(
                    name,
                    d,
                    "must be smaller than its side (1 − Δ/side must be positive)",
                );
            }
        }
        Ok(())
    }

    /// The Appendix B values of this sample.
    pub fn estimate(&self, index: usize) -> Result<SampleEstimate, CalibrationError> {
        self.validate(index)?;
        let (eh, ea, eb) = (self.dh / self.h, self.da / self.a, self.db / self.b);
        let base = eh.ln_1p();
        let p1 = -(-ea).ln_1p() / base;
        let p2 = -(-eb).ln_1p() / base;
        Ok(SampleEstimate {
            young: self.force * self.h / (self.a * self.b * self.dh),
            p1,
            p2,
            poisson: 0.5 * (p1 + p2),
            poisson_linear: 0.5 * (ea + eb) / eh,
            poisson_hencky: (ea.ln_1p() + eb.ln_1p()) / (-2.0 * (-eh).ln_1p()),
        })
    }
}

/// Sample standard deviations (n − 1 in the denominator) over the samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub young: f64,
    pub p1: f64,
    pub p2: f64,
    pub poisson: f64,
}

/// The isotropy check p₁ ≈ p₂ of Appendix B.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Isotropy {
    /// Mean of p₁ − p₂ over the samples.
    pub difference: f64,
    /// The largest |p₁ − p₂| still called isotropic: max([`ISOTROPY_TOLERANCE`], twice the
    /// standard error of the mean difference when there are several samples).
    pub tolerance: f64,
    /// |difference| ≤ tolerance.
    pub isotropic: bool,
}

/// The smallest tolerance of the isotropy check on p₁ − p₂ (measuring Δa, Δb to a few per
/// cent of themselves makes p₁, p₂ uncertain by about this much).
pub const ISOTROPY_TOLERANCE: f64 = 0.02;

/// E and ν from several press-test samples: means, spreads, the isotropy check and every
/// sample's own values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaterialEstimate {
    /// Mean E (Pa).
    pub young: f64,
    /// Mean p₁.
    pub p1: f64,
    /// Mean p₂.
    pub p2: f64,
    /// ν = (p̄₁ + p̄₂)/2.
    pub poisson: f64,
    /// Mean engineering strain ratio (see the module docs).
    pub poisson_linear: f64,
    /// Mean logarithmic strain ratio (see the module docs).
    pub poisson_hencky: f64,
    /// Sample standard deviations; `None` for a single sample.
    pub spread: Option<Spread>,
    /// p₁ ≈ p₂?
    pub isotropy: Isotropy,
    /// Each sample's values, in input order.
    pub samples: Vec<SampleEstimate>,
}

fn mean(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    x.sum::<f64>() / n
}

fn std_dev(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let m = mean(x.clone());
    (x.map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Appendix B over several samples (see the module docs). Refuses an empty list and any
/// sample out of range (Δh = 0, NaN, negative sizes, Δa ≥ a, …), naming it.
pub fn estimate_material(samples: &[CuboidSample]) -> Result<MaterialEstimate, CalibrationError> {
    if samples.is_empty() {
        return Err(CalibrationError::NoSamples);
    }
    let est: Vec<SampleEstimate> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| s.estimate(i))
        .collect::<Result<_, _>>()?;
    let n = est.len();
    let p1 = mean(est.iter().map(|e| e.p1));
    let p2 = mean(est.iter().map(|e| e.p2));
    let spread = (n > 1).then(|| Spread {
        young: std_dev(est.iter().map(|e| e.young)),
        p1: std_dev(est.iter().map(|e| e.p1)),
        p2: std_dev(est.iter().map(|e| e.p2)),
        poisson: std_dev(est.iter().map(|e| e.poisson)),
    });
    let difference = mean(est.iter().map(|e| e.p1 - e.p2));
    let tolerance = if n > 1 {
        ISOTROPY_TOLERANCE.max(2.0 * std_dev(est.iter().map(|e| e.p1 - e.p2)) / (n as f64).sqrt())
    } else {
        ISOTROPY_TOLERANCE
    };
    Ok(MaterialEstimate {
        young: mean(est.iter().map(|e| e.young)),
        p1,
        p2,
        poisson: 0.5 * (p1 + p2),
        poisson_linear: mean(est.iter().map(|e| e.poisson_linear)),
        poisson_hencky: mean(est.iter().map(|e| e.poisson_hencky)),
        spread,
        isotropy: Isotropy {
            difference,
            tolerance,
            isotropic: difference.abs() <= tolerance,
        },
        samples: est,
    })
}

/// The columns of a samples CSV, in their default order.
pub const SAMPLE_COLUMNS: [&str; 7] = ["force", "h", "a", "b", "dh", "da", "db"];

const SAMPLES: &str = "samples CSV";

/// Press-test samples from CSV text: one sample per line with the seven values
/// force, h, a, b, dh, da, db (N and m). A header line naming these columns (any order, any
/// case) sets the order; without one the order is the default. Comments start with `#`.
/// Ranges are checked later, by [`estimate_material`].
pub fn parse_samples(text: &str) -> Result<Vec<CuboidSample>, IoError> {
    let table = parse_table(text, SAMPLES)?;
    let order: Vec<usize> = match &table.header {
        None => (0..7).collect(),
        Some(names) => {
            let mut order = Vec::with_capacity(7);
            for want in SAMPLE_COLUMNS {
                let found = names.iter().position(|n| n.eq_ignore_ascii_case(want));
                match found {
                    Some(i) => order.push(i),
                    None => {
                        return Err(IoError::Parse {
                            format: SAMPLES,
                            line: 1 + text
                                .lines()
                                .position(|l| !l.split('#').next().unwrap_or("").trim().is_empty())
                                .unwrap_or(0),
                            message: format!(
                                "the header {names:?} has no column {want:?} (expected {})",
                                SAMPLE_COLUMNS.join(",")
                            ),
                        });
                    }
                }
            }
            order
        }
    };
    let width = table.header.as_ref().map_or(7, Vec::len);
    let mut out = Vec::with_capacity(table.rows.len());
    for (line, row) in &table.rows {
        if row.len() != width {
            return Err(IoError::Parse {
                format: SAMPLES,
                line: *line,
                message: format!(
                    "expected {width} values ({}), got {}",
                    SAMPLE_COLUMNS.join(","),
                    row.len()
                ),
            });
        }
        let v = |k: usize| row[order[k]];
        out.push(CuboidSample {
            force: v(0),
            h: v(1),
            a: v(2),
            b: v(3),
            dh: v(4),
            da: v(5),
            db: v(6),
        });
    }
    if out.is_empty() {
        return Err(IoError::Nothing {
            format: SAMPLES,
            what: "no samples",
        });
    }
    Ok(out)
}

/// Reads a samples CSV file (see [`parse_samples`]).
pub fn read_samples(path: &std::path::Path) -> Result<Vec<CuboidSample>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_samples(&text)
}

/// How the press plates hold the cuboid's end faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Plates {
    /// The end faces slide freely on the plates (only their normal displacement is
    /// prescribed): uniaxial stress, which linear elements reproduce exactly.
    Frictionless,
    /// The end faces stick to the plates: the sides barrel.
    Bonded,
}

/// A virtual Appendix B press test on our 3D FEM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressTest {
    /// Side h along z (the press direction) (m).
    pub h: f64,
    /// Side a along x (m).
    pub a: f64,
    /// Side b along y (m).
    pub b: f64,
    /// The material the "measurement" should reveal.
    pub material: SolidMaterial,
    /// Prescribed shortening Δh (m), 0 < Δh < h.
    pub dh: f64,
    /// The plates' hold on the end faces.
    pub plates: Plates,
    /// Element size of the box mesh (m).
    pub size: f64,
}

/// What the virtual press test measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressOutcome {
    /// F from the plate reactions, Δa and Δb as the change of the mean position of the
    /// opposite side faces (what a flat gauge pressed on the faces would read).
    pub mean: CuboidSample,
    /// The same with Δa, Δb the change of the largest width (what calipers read on a barrelled
    /// sample); equal to `mean` with frictionless plates.
    pub caliper: CuboidSample,
    /// Mesh size: vertices and tetrahedra.
    pub vertices: usize,
    pub tets: usize,
}

/// Presses a cuboid of sides a × b × h (centred on the z axis, base at z = 0) between two
/// plates by Δh, with the base fixed in z and the top moved by −Δh (plus, with frictionless
/// plates, the three in-plane rigid motions fixed at two base nodes; with bonded plates both
/// end faces fixed in x and y), and measures F, Δa, Δb as a experimenter would.
pub fn press_cuboid(test: &PressTest) -> Result<PressOutcome, CalibrationError> {
    let nominal = CuboidSample {
        force: 1.0,
        h: test.h,
        a: test.a,
        b: test.b,
        dh: test.dh,
        da: 0.0,
        db: 0.0,
    };
    nominal.validate(0)?;
    let mesh = SolidShape::Box {
        extent: [test.a, test.b, test.h],
    }
    .mesh(test.size)?;
    let v = mesh.vertices();
    let tol = 1e-9 * test.h.max(test.a).max(test.b);
    let on = |p: &Point3<f64>, axis: usize, value: f64| (p[axis] - value).abs() <= tol;
    let bottom: Vec<usize> = (0..v.len()).filter(|&i| on(&v[i], 2, 0.0)).collect();
    let top: Vec<usize> = (0..v.len()).filter(|&i| on(&v[i], 2, test.h)).collect();
    let mut fixed: Vec<(usize, f64)> = Vec::new();
    for &i in &bottom {
        fixed.push((3 * i + 2, 0.0));
    }
    for &i in &top {
        fixed.push((3 * i + 2, -test.dh));
    }
    match test.plates {
        Plates::Frictionless => {
            // In-plane rigid motions: a base node near the centre fixed in x and y, a second
            // base node on the same y fixed in y (the uniaxial field needs no reaction there).
            let nearest = |target: Point3<f64>, among: &[usize]| {
                *among
                    .iter()
                    .min_by(|&&i, &&j| (v[i] - target).norm().total_cmp(&(v[j] - target).norm()))
                    .expect("a face has nodes")
            };
            let c = nearest(Point3::origin(), &bottom);
            let same_y: Vec<usize> = bottom
                .iter()
                .copied()
                .filter(|&i| (v[i].y - v[c].y).abs() <= tol && i != c)
                .collect();
            let e = nearest(Point3::new(test.a / 2.0, v[c].y, 0.0), &same_y);
            fixed.extend([(3 * c, 0.0), (3 * c + 1, 0.0), (3 * e + 1, 0.0)]);
        }
        Plates::Bonded => {
            for &i in bottom.iter().chain(&top) {
                fixed.extend([(3 * i, 0.0), (3 * i + 1, 0.0)]);
            }
        }
    }
    fixed.sort_unstable_by_key(|f| f.0);
    let dofs: Vec<usize> = fixed.iter().map(|f| f.0).collect();
    let values: Vec<f64> = fixed.iter().map(|f| f.1).collect();
    let assembler = StiffnessAssembler::new(&mesh)?;
    let k = assembler.assemble(&mesh, &test.material)?;
    let ordering = Ordering::for_mesh(v, assembler.pattern().as_ref());
    let solver = ConstrainedSolver::with_ordering(k, &dofs, &ordering)?;
    let sol = solver.solve(&vec![0.0; 3 * v.len()], &values)?;
    let u = &sol.displacement;
    // F: the top plate's push, minus the sum of the z reactions on the top face.
    let force: f64 = -solver
        .fixed_dofs()
        .iter()
        .zip(&sol.reactions)
        .filter(|(d, _)| *d % 3 == 2 && on(&v[*d / 3], 2, test.h))
        .map(|(_, r)| r)
        .sum::<f64>();
    let face = |axis: usize, value: f64| -> Vec<usize> {
        (0..v.len()).filter(|&i| on(&v[i], axis, value)).collect()
    };
    let widen = |axis: usize, side: f64| -> (f64, f64) {
        let (plus, minus) = (face(axis, side / 2.0), face(axis, -side / 2.0));
        let avg = |nodes: &[usize]| nodes.iter().map(|&i| u[3 * i + axis]).sum::<f64>() / nodes.len() as f64;
        let max_plus = plus
            .iter()
            .map(|&i| u[3 * i + axis])
            .fold(f64::NEG_INFINITY, f64::max);
        let min_minus = minus
            .iter()
            .map(|&i| u[3 * i + axis])
            .fold(f64::INFINITY, f64::min);
        (avg(&plus) - avg(&minus), max_plus - min_minus)
    };
    let (da_mean, da_max) = widen(0, test.a);
    let (db_mean, db_max) = widen(1, test.b);
    let sample = |da, db| CuboidSample {
        force,
        da,
        db,
        ..nominal
    };
    Ok(PressOutcome {
        mean: sample(da_mean, db_mean),
        caliper: sample(da_max, db_max),
        vertices: v.len(),
        tets: mesh.num_tets(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> CuboidSample {
        CuboidSample {
            force: 2.0,
            h: 0.08,
            a: 0.06,
            b: 0.04,
            dh: 0.004,
            da: 0.0009,
            db: 0.0006,
        }
    }

    #[test]
    fn formulas_by_hand() {
        let e = sample().estimate(0).unwrap();
        assert!((e.young - 2.0 * 0.08 / (0.06 * 0.04 * 0.004)).abs() < 1e-9);
        let p1 = -(1.0f64 - 0.015).ln() / (1.05f64).ln();
        assert!((e.p1 - p1).abs() < 1e-14 && (e.p2 - p1).abs() < 1e-14);
        assert!((e.poisson_linear - 0.3).abs() < 1e-14);
        // The printed exponent lies above the engineering ratio, the Hencky ratio below it.
        assert!(e.p1 > 0.3 && e.poisson_hencky < 0.3);
    }

    #[test]
    fn bad_measurements_are_named() {
        let mut s = sample();
        s.dh = 0.0;
        let err = estimate_material(&[sample(), s]).unwrap_err();
        assert!(matches!(
            err,
            CalibrationError::Measurement {
                sample: 1,
                name: "dh",
                ..
            }
        ));
        assert!(err.to_string().contains("sample 1: dh = 0"));
        let mut s = sample();
        s.a = -0.06;
        assert!(matches!(
            s.estimate(3),
            Err(CalibrationError::Measurement {
                sample: 3,
                name: "a",
                ..
            })
        ));
        let mut s = sample();
        s.db = f64::NAN;
        assert!(matches!(
            s.estimate(0),
            Err(CalibrationError::Measurement { name: "db", .. })
        ));
        let mut s = sample();
        s.da = 0.07;
        assert!(matches!(
            s.estimate(0),
            Err(CalibrationError::Measurement { name: "da", .. })
        ));
        assert_eq!(estimate_material(&[]), Err(CalibrationError::NoSamples));
    }

    #[test]
    fn samples_csv_with_and_without_header() {
        let plain = parse_samples("# F h a b dh da db\n2,0.08,0.06,0.04,0.004,0.0009,0.0006\n").unwrap();
        assert_eq!(plain, vec![sample()]);
        let named = parse_samples("DA,db,force,h,a,b,dh\n0.0009,0.0006,2,0.08,0.06,0.04,0.004\n").unwrap();
        assert_eq!(named, vec![sample()]);
        let e = parse_samples("force,h,a,b,dh,da\n1,2,3,4,5,6\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column \"db\""), "{e}");
        let e = parse_samples("1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("expected 7 values"), "{e}");
    }

    #[test]
    fn spread_and_isotropy() {
        let one = estimate_material(&[sample()]).unwrap();
        assert!(one.spread.is_none() && one.isotropy.isotropic);
        let mut s = sample();
        s.db = 0.0002; // p₂ ≈ 0.1: anisotropic
        let two = estimate_material(&[s, s]).unwrap();
        assert!(!two.isotropy.isotropic && two.isotropy.difference > 0.15);
        assert!(two.spread.unwrap().young.abs() < 1e-9);
    }
}
