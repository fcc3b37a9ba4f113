//! `softgrasp match` (Appendix A), `softgrasp calibrate` (Appendix B) and
//! `softgrasp fit-material` (ν and E from a measured deformation).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use nalgebra::Point2;
use serde::Serialize;
use serde_json::json;

use softgrasp::calibrate::{
    AlignOptions, Correspondence, CuboidSample, FitOptions, Scaling, SqueezeFit, estimate_material,
    match_planar, match_spatial, read_samples,
};
use softgrasp::io::{PointSet, read_points};

use super::grasp_cmd::{load, parse_point};

#[derive(Debug, Args)]
pub struct MatchArgs {
    /// Points P (CSV: x,y or x,y,z per line; a header line and # comments are allowed).
    pub p: PathBuf,
    /// Points Q, row i matching row i of P; the transform maps Q onto P: p ≈ s R q + t (A.1).
    pub q: PathBuf,
    /// Fit a rigid motion only (s = 1).
    #[arg(long)]
    pub no_scale: bool,
    /// Print JSON: scale, rotation (θ in radians in 2D, a 3 × 3 row-major matrix in 3D),
    /// translation, rms, residuals (p − (s R q + t) per row).
    #[arg(long)]
    pub json: bool,
}

fn points(path: &Path) -> anyhow::Result<PointSet> {
    read_points(path).with_context(|| format!("cannot read points from {}", path.display()))
}

fn scaling(no_scale: bool) -> Scaling {
    if no_scale { Scaling::Fixed } else { Scaling::Free }
}

pub fn match_points(a: &MatchArgs) -> anyhow::Result<()> {
    let (p, q) = (points(&a.p)?, points(&a.q)?);
    let scaling = scaling(a.no_scale);
    let (report, text) = match (&p, &q) {
        (PointSet::Planar(p), PointSet::Planar(q)) => {
            let m = match_planar(p, q, scaling)?;
            let t = &m.transform;
            let theta = t.angle();
            let report = json!({
                "dimension": 2,
                "points": p.len(),
                "scale": t.scale,
                "rotation": theta,
                "translation": [t.translation.x, t.translation.y],
                "rms": m.rms,
                "residuals": m.residuals.iter().map(|r| [r.x, r.y]).collect::<Vec<_>>(),
            });
            let text = format!(
                "{} planar points, p ≈ s R(θ) q + t (Appendix A)\nscale s      {:.12}\nrotation θ   {:.12} rad ({:.6}°)\ntranslation  ({:.9e}, {:.9e})\nrms          {:.6e}",
                p.len(),
                t.scale,
                theta,
                theta.to_degrees(),
                t.translation.x,
                t.translation.y,
                m.rms
            );
            (report, text)
        }
        (PointSet::Spatial(p), PointSet::Spatial(q)) => {
            let m = match_spatial(p, q, scaling)?;
            let t = &m.transform;
            let rows = t.rotation_rows();
            let report = json!({
                "dimension": 3,
                "points": p.len(),
                "scale": t.scale,
                "rotation": rows,
                "translation": [t.translation.x, t.translation.y, t.translation.z],
                "rms": m.rms,
                "residuals": m.residuals.iter().map(|r| [r.x, r.y, r.z]).collect::<Vec<_>>(),
            });
            let mut text = format!(
                "{} points in space, p ≈ s R q + t (Umeyama)\nscale s      {:.12}\nrotation R",
                p.len(),
                t.scale
            );
            for r in &rows {
                text += &format!("\n  [{:>15.12}, {:>15.12}, {:>15.12}]", r[0], r[1], r[2]);
            }
            text += &format!(
                "\ntranslation  ({:.9e}, {:.9e}, {:.9e})\nrms          {:.6e}",
                t.translation.x, t.translation.y, t.translation.z, m.rms
            );
            (report, text)
        }
        _ => anyhow::bail!(
            "{} has {}D points and {} has {}D points; match sets of one dimension",
            a.p.display(),
            p.dimension(),
            a.q.display(),
            q.dimension()
        ),
    };
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        outln!("{text}");
    }
    Ok(())
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct CalibrateArgs {
    /// Pressing force F (N); repeat each of --force … --db once per sample.
    #[arg(long, allow_negative_numbers = true)]
    pub force: Vec<f64>,
    /// Side h along the press (m).
    #[arg(long, allow_negative_numbers = true)]
    pub h: Vec<f64>,
    /// Lateral side a (m).
    #[arg(long, allow_negative_numbers = true)]
    pub a: Vec<f64>,
    /// Lateral side b (m).
    #[arg(long, allow_negative_numbers = true)]
    pub b: Vec<f64>,
    /// Shortening Δh (m, a magnitude).
    #[arg(long, allow_negative_numbers = true)]
    pub dh: Vec<f64>,
    /// Widening Δa (m, a magnitude).
    #[arg(long, allow_negative_numbers = true)]
    pub da: Vec<f64>,
    /// Widening Δb (m, a magnitude).
    #[arg(long, allow_negative_numbers = true)]
    pub db: Vec<f64>,
    /// Samples from a CSV file instead: force,h,a,b,dh,da,db per line (a header naming the
    /// columns may reorder them).
    #[arg(long, conflicts_with_all = ["force", "h", "a", "b", "dh", "da", "db"])]
    pub samples: Option<PathBuf>,
    /// Print JSON: young, p1, p2, poisson (means), samples (each sample's values), spread
    /// (standard deviations, null for one sample), isotropy, poisson_linear, poisson_hencky.
    #[arg(long)]
    pub json: bool,
}

impl CalibrateArgs {
    fn samples(&self) -> anyhow::Result<Vec<CuboidSample>> {
        if let Some(path) = &self.samples {
            return read_samples(path)
                .with_context(|| format!("cannot read samples from {}", path.display()));
        }
        let cols = [
            ("--force", &self.force),
            ("--h", &self.h),
            ("--a", &self.a),
            ("--b", &self.b),
            ("--dh", &self.dh),
            ("--da", &self.da),
            ("--db", &self.db),
        ];
        let n = self.force.len();
        if n == 0 {
            anyhow::bail!(
                "give a sample with --force F --h H --a A --b B --dh DH --da DA --db DB, or --samples FILE.csv"
            );
        }
        for (name, v) in cols {
            if v.len() != n {
                anyhow::bail!(
                    "{name} is given {} time(s) but --force {n} time(s); give every value once per sample",
                    v.len()
                );
            }
        }
        Ok((0..n)
            .map(|i| CuboidSample {
                force: self.force[i],
                h: self.h[i],
                a: self.a[i],
                b: self.b[i],
                dh: self.dh[i],
                da: self.da[i],
                db: self.db[i],
            })
            .collect())
    }
}

pub fn calibrate(a: &CalibrateArgs) -> anyhow::Result<()> {
    let samples = a.samples()?;
    let est = estimate_material(&samples)?;
    if a.json {
        #[derive(Serialize)]
        struct Report<'a> {
            count: usize,
            #[serde(flatten)]
            est: &'a softgrasp::calibrate::MaterialEstimate,
        }
        outln!(
            "{}",
            serde_json::to_string(&Report {
                count: samples.len(),
                est: &est
            })?
        );
        return Ok(());
    }
    let sd = |f: fn(&softgrasp::calibrate::Spread) -> f64| match &est.spread {
        Some(s) => format!(" (spread {:.3e})", f(s)),
        None => String::new(),
    };
    outln!("{} sample(s), Appendix B", samples.len());
    outln!(
        "E  = F h / (a b Δh)              {:.6e} Pa{}",
        est.young,
        sd(|s| s.young)
    );
    outln!("p1 = −ln(1 − Δa/a)/ln(1 + Δh/h)  {:.6}{}", est.p1, sd(|s| s.p1));
    outln!("p2 = −ln(1 − Δb/b)/ln(1 + Δh/h)  {:.6}{}", est.p2, sd(|s| s.p2));
    outln!(
        "ν  = (p1 + p2)/2                 {:.6}{}",
        est.poisson,
        sd(|s| s.poisson)
    );
    outln!(
        "isotropy: p1 − p2 = {:.4} (tolerance {:.4}): {}",
        est.isotropy.difference,
        est.isotropy.tolerance,
        if est.isotropy.isotropic {
            "isotropic"
        } else {
            "NOT isotropic"
        }
    );
    outln!(
        "for comparison: engineering ratio {:.6}, logarithmic (Hencky) ratio {:.6}",
        est.poisson_linear,
        est.poisson_hencky
    );
    Ok(())
}

#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct FitMaterialArgs {
    /// Mesh (or outline) file of the undeformed object.
    pub mesh: PathBuf,
    /// Finger placements X,Y (m): the first is the still finger, the second moves toward it
    /// (both snap to the nearest boundary node, as in `squeeze`).
    #[arg(long = "at", value_parser = parse_point, allow_hyphen_values = true, num_args = 1, required = true)]
    pub at: Vec<[f64; 2]>,
    /// Relative squeeze depth ρ in (0, 1) of the measured squeeze.
    #[arg(long)]
    pub rho: f64,
    /// Measured deformed outline: CSV of x,y per line, in any frame and units (aligned by a
    /// similarity, Appendix A).
    #[arg(long)]
    pub measured: PathBuf,
    /// Measured finger force F (N): gives E = F / f₁(ν), f₁ the model's force per unit E.
    #[arg(long, allow_negative_numbers = true)]
    pub force: Option<f64>,
    /// Plate thickness h (m): scales the model force, so E.
    #[arg(long, default_value_t = 0.0254)]
    pub thickness: f64,
    /// Align by a rigid motion only (the measurement is in metres, in the model's scale).
    #[arg(long)]
    pub no_scale: bool,
    /// Row k of the measurement is boundary node k (all loops in order), instead of closest
    /// points.
    #[arg(long)]
    pub matched: bool,
    /// Compare with the outer boundary loop only.
    #[arg(long)]
    pub outer_only: bool,
    /// Fit the amplitude λ of the deformation too (only its shape then decides ν; E comes
    /// from F / (λ f₁)): for real fingertips, which are not the model's point contacts.
    #[arg(long)]
    pub free_depth: bool,
    /// Leave out measured points within R (m, model units) of either finger.
    #[arg(long, value_name = "R", default_value_t = 0.0)]
    pub exclude: f64,
    /// Confidence level of the interval.
    #[arg(long, default_value_t = 0.95)]
    pub confidence: f64,
    /// Print JSON: poisson, young (with --force, unless a free depth fits to zero), rms,
    /// aligned (scale, rotation θ, translation of the measured → model transform), interval,
    /// and more.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct Aligned {
    scale: f64,
    rotation: f64,
    translation: [f64; 2],
}

#[derive(Debug, Serialize)]
struct FitReport {
    poisson: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    young: Option<f64>,
    rms: f64,
    aligned: Aligned,
    interval: [f64; 2],
    confidence: f64,
    standard_error: f64,
    sigma: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    young_interval: Option<[f64; 2]>,
    force_per_young: f64,
    depth_factor: f64,
    excluded: usize,
    at_bound: bool,
    points: usize,
    still_node: usize,
    moving_node: usize,
    evaluations: usize,
    curve: Vec<softgrasp::calibrate::CurvePoint>,
}

pub fn fit_material(a: &FitMaterialArgs) -> anyhow::Result<()> {
    if a.at.len() != 2 {
        anyhow::bail!(
            "give exactly two finger placements with --at X,Y (got {})",
            a.at.len()
        );
    }
    softgrasp::grasp::check_rho(a.rho)?;
    let measured = match points(&a.measured)? {
        PointSet::Planar(p) => p,
        PointSet::Spatial(_) => anyhow::bail!(
            "{}: fit-material compares planar outlines; give x,y per line",
            a.measured.display()
        ),
    };
    let options = FitOptions {
        align: AlignOptions {
            scaling: scaling(a.no_scale),
            correspondence: if a.matched {
                Correspondence::ByOrder
            } else {
                Correspondence::Closest
            },
            ..AlignOptions::default()
        },
        outer_only: a.outer_only,
        free_depth: a.free_depth,
        exclude: a.exclude,
        confidence: a.confidence,
        force: a.force,
        ..FitOptions::default()
    };
    let mesh = load(&a.mesh)?;
    let mut fit = SqueezeFit::at_points(
        mesh,
        Point2::new(a.at[0][0], a.at[0][1]),
        Point2::new(a.at[1][0], a.at[1][1]),
        a.rho,
        a.thickness,
    )?;
    let (still, moving) = fit.fingers();
    let r = fit.fit(&measured, &options, None)?;
    let t = &r.comparison.transform;
    let report = FitReport {
        poisson: r.poisson,
        young: r.young,
        rms: r.rms,
        aligned: Aligned {
            scale: t.scale,
            rotation: t.angle(),
            translation: [t.translation.x, t.translation.y],
        },
        interval: r.interval,
        confidence: r.confidence,
        standard_error: r.standard_error,
        sigma: r.sigma,
        young_interval: r.young_interval,
        force_per_young: r.force_per_young,
        depth_factor: r.depth_factor,
        excluded: r.excluded.len(),
        at_bound: r.at_bound,
        points: measured.len(),
        still_node: still,
        moving_node: moving,
        evaluations: r.evaluations,
        curve: r.curve.clone(),
    };
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    outln!(
        "{} measured points ({} left out near the fingers); fingers at nodes {still} (still) and {moving} (moving), ρ = {}",
        measured.len(),
        r.excluded.len(),
        a.rho
    );
    outln!(
        "ν = {:.5}, {:.0} % interval [{:.5}, {:.5}] (standard error {:.2e}){}",
        r.poisson,
        100.0 * r.confidence,
        r.interval[0],
        r.interval[1],
        r.standard_error,
        if r.at_bound {
            " — at the end of the search range"
        } else {
            ""
        }
    );
    match (r.young, r.young_interval) {
        (Some(e), Some([lo, hi])) => outln!("E = {e:.5e} Pa, over the ν interval [{lo:.5e}, {hi:.5e}] Pa"),
        _ if a.force.is_some() => outln!(
            "E undetermined: the fitted depth factor λ = {:.3e} shows no squeeze in the measurement",
            r.depth_factor
        ),
        _ => {}
    }
    outln!(
        "rms residual {:.4e} m (noise estimate σ = {:.4e} m) after aligning by s = {:.6}, θ = {:.6} rad, t = ({:.4e}, {:.4e})",
        r.rms,
        r.sigma,
        t.scale,
        t.angle(),
        t.translation.x,
        t.translation.y
    );
    if a.free_depth {
        outln!("fitted depth factor λ = {:.5}", r.depth_factor);
    }
    outln!(
        "model force per unit E: {:.5e} N/Pa; {} model evaluations",
        r.force_per_young,
        r.evaluations
    );
    Ok(())
}
