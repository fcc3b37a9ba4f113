//! `softgrasp gravity` (the sag of a solid on its base) and `softgrasp restore` (its
//! gravity-free shape, Chapter 7).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Point3;
use serde::Serialize;

use softgrasp::fem::{SolidMaterial, strain_energy_density};
use softgrasp::gravity::{self, GravitySolver, Support};
use softgrasp::io::{PlacedSolid, VtuField};

use super::object::{PlaceArgs, PlacementOut};
use softgrasp::mesh::TetMesh3d;
use softgrasp::restore::{self, RestoreOptions, ShapeMeasures};
use softgrasp::solve::Precision;

/// E, ν and density of a solid.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct SolidMaterialArgs {
    /// Young's modulus E (Pa).
    #[arg(long)]
    pub young: f64,
    /// Poisson's ratio ν (−1 < ν < 0.5).
    #[arg(long)]
    pub poisson: f64,
    /// Density ρ (kg/m³).
    #[arg(long)]
    pub density: f64,
}

impl SolidMaterialArgs {
    fn material(&self) -> anyhow::Result<SolidMaterial> {
        Ok(SolidMaterial::new(self.young, self.poisson, self.density)?)
    }
}

/// Which nodes hold the solid (default: every node on its resting facet). An explicit support
/// keeps the object in the file's own frame (after --unit and --up) instead of setting it
/// down on its resting facet.
#[derive(Debug, Args)]
#[group(multiple = false)]
#[command(allow_negative_numbers = true)]
pub struct FixArgs {
    /// Fix the nodes whose z is at most Z (in --unit, the file's frame).
    #[arg(long, value_name = "Z")]
    pub fix_below: Option<f64>,
    /// Fix the N lowest nodes.
    #[arg(long, value_name = "N")]
    pub fix_lowest: Option<usize>,
    /// Fix the three vertices of surface triangle I (the facet the object rests on; `info`
    /// and the workbench show the indices).
    #[arg(long, value_name = "I")]
    pub fix_facet: Option<usize>,
}

impl FixArgs {
    /// Whether a support was given (then the object stays in the file's frame).
    pub fn is_explicit(&self) -> bool {
        self.fix_below.is_some() || self.fix_lowest.is_some() || self.fix_facet.is_some()
    }

    /// The fixed nodes: the explicit support, or the resting facet's support nodes.
    fn nodes(&self, solid: &PlacedSolid, place: &PlaceArgs) -> anyhow::Result<Vec<usize>> {
        let mesh = &solid.mesh;
        if !self.is_explicit()
            && let Some(f) = &solid.resting
        {
            return Ok(Support::Nodes(f.support.clone()).nodes(mesh.vertices())?);
        }
        let support = if let Some(z) = self.fix_below {
            Support::Below(place.metres(z))
        } else if let Some(n) = self.fix_lowest {
            Support::Lowest(n)
        } else if let Some(i) = self.fix_facet {
            let tris = mesh.surface_triangles();
            let t = tris.get(i).with_context(|| {
                format!(
                    "--fix-facet {i}: the surface has {} triangles (0 … {})",
                    tris.len(),
                    tris.len().saturating_sub(1)
                )
            })?;
            Support::Nodes(t.to_vec())
        } else {
            Support::BasePlane
        };
        Ok(support.nodes(mesh.vertices())?)
    }
}

#[derive(Debug, Args)]
pub struct GravityArgs {
    /// Tet mesh (.msh, .mesh, .node/.ele) or closed surface (.obj, .stl, .ply; meshed first).
    pub mesh: PathBuf,
    #[command(flatten)]
    pub material: SolidMaterialArgs,
    #[command(flatten)]
    pub fix: FixArgs,
    #[command(flatten)]
    pub place: PlaceArgs,
    /// Element size for meshing a surface file (in --unit).
    #[arg(long)]
    pub size: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the deformed solid with its displacement and strain-energy density (.vtu) or the
    /// deformed mesh (.msh).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Precision of the factorization: `auto` (single precision refined in double for factors
    /// of at least 4 M entries, double below), `double` or `mixed`. Every choice gives the
    /// double-precision answer.
    #[arg(long, value_enum, default_value_t = PrecisionArg::Auto)]
    pub precision: PrecisionArg,
}

/// `--precision` of `softgrasp gravity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PrecisionArg {
    Auto,
    Double,
    Mixed,
}

impl PrecisionArg {
    fn precision(self) -> Option<Precision> {
        match self {
            PrecisionArg::Auto => None,
            PrecisionArg::Double => Some(Precision::Double),
            PrecisionArg::Mixed => Some(Precision::Mixed),
        }
    }
}

#[derive(Debug, Serialize)]
struct GravityReport {
    nodes: Vec<[f64; 3]>,
    displacement: Vec<[f64; 3]>,
    fixed: Vec<usize>,
    max_displacement: f64,
    height: [f64; 2],
    volume: [f64; 2],
    /// The weight m g the supports carry (N).
    weight: f64,
    /// The factorization's precision: "double", or "mixed" (f32 factor, solve refined in f64).
    precision: &'static str,
    /// How the file's coordinates became these (unit, up axis, resting facet).
    placement: PlacementOut,
}

fn xyz(points: &[Point3<f64>]) -> Vec<[f64; 3]> {
    points.iter().map(|p| [p.x, p.y, p.z]).collect()
}

fn triples(v: &[f64]) -> Vec<[f64; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Writes `mesh` at `vertices` as MSH, or as VTU with the given point and cell fields.
fn write_solid(
    path: &Path,
    mesh: &TetMesh3d,
    vertices: Vec<Point3<f64>>,
    point_fields: &[VtuField<'_>],
    cell_fields: &[VtuField<'_>],
) -> anyhow::Result<()> {
    let moved =
        TetMesh3d::new(vertices, mesh.tets().to_vec()).context("the shape to write is not a valid mesh")?;
    if path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vtu"))
    {
        std::fs::write(path, softgrasp::io::write_vtu(&moved, point_fields, cell_fields))
            .with_context(|| format!("cannot write {}", path.display()))?;
    } else {
        softgrasp::io::write_tet_mesh(path, &moved)?;
    }
    Ok(())
}

pub fn gravity(a: &GravityArgs) -> anyhow::Result<()> {
    let material = a.material.material()?;
    let solid = super::object::load_solid(&a.mesh, &a.place, a.size, !a.fix.is_explicit())?;
    let fixed = a.fix.nodes(&solid, &a.place)?;
    let mesh = &solid.mesh;
    let solver = GravitySolver::with_precision(mesh, &material, &fixed, a.precision.precision())?;
    let precision = match solver.constrained().precision() {
        Precision::Double => "double",
        Precision::Mixed => "mixed",
    };
    let sag = solver.solve(mesh, &material)?;
    drop(solver);
    if let Some(out) = &a.output {
        let sed = strain_energy_density(mesh, &material, &sag.displacement);
        write_solid(
            out,
            mesh,
            gravity::moved_vertices(mesh.vertices(), &sag.displacement, 1.0),
            &[VtuField::Vector {
                name: "displacement",
                values: &sag.displacement,
            }],
            &[VtuField::Scalar {
                name: "strain_energy_density",
                values: &sed,
            }],
        )?;
    }
    let report = GravityReport {
        nodes: xyz(mesh.vertices()),
        displacement: triples(&sag.displacement),
        fixed: sag.fixed.clone(),
        max_displacement: sag.max_displacement,
        height: sag.height,
        volume: sag.volume,
        weight: sag.weight,
        precision,
        placement: PlacementOut::of(&solid),
    };
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        if let Some(line) = report.placement.text() {
            outln!("{line}");
        }
        outln!(
            "{} nodes ({} fixed), weight {:.4e} N: max |δ| {:.4e} m, height {:.6e} → {:.6e} m, volume {:.6e} → {:.6e} m³ ({} precision)",
            mesh.num_vertices(),
            report.fixed.len(),
            report.weight,
            report.max_displacement,
            report.height[0],
            report.height[1],
            report.volume[0],
            report.volume[1],
            report.precision
        );
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct RestoreArgs {
    /// The observed (gravity-deformed) solid: tet mesh or closed surface.
    pub mesh: PathBuf,
    #[command(flatten)]
    pub material: SolidMaterialArgs,
    /// Damping r of (7.2), 0 < r ≤ 1.
    #[arg(long, default_value_t = 1.0)]
    pub r: f64,
    /// Anderson acceleration with window M (beyond the thesis).
    #[arg(long, value_name = "M")]
    pub anderson: Option<usize>,
    /// Stop when ‖Δ(l+1) − Δ(l)‖₂ < T (m).
    #[arg(long, default_value_t = 1e-6)]
    pub tol: f64,
    /// Iteration limit.
    #[arg(long, default_value_t = 100)]
    pub max_iter: usize,
    #[command(flatten)]
    pub fix: FixArgs,
    #[command(flatten)]
    pub place: PlaceArgs,
    /// Also predict the shape of the object turned upside down, from the observed and from
    /// the restored mesh (Table 7.1).
    #[arg(long)]
    pub flip: bool,
    /// Element size for meshing a surface file (in --unit).
    #[arg(long)]
    pub size: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the restored mesh (.msh, or .vtu with the sag as a point field); only when the
    /// iteration converged.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Plot the update norms and Jacobian ratios (PNG).
    #[arg(long, value_name = "CONV.png")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Serialize)]
struct Measures {
    height: f64,
    top_diameter: f64,
    bottom_diameter: f64,
    volume: f64,
}

impl From<ShapeMeasures> for Measures {
    fn from(m: ShapeMeasures) -> Self {
        Self {
            height: m.height,
            top_diameter: m.top_diameter,
            bottom_diameter: m.bottom_diameter,
            volume: m.volume,
        }
    }
}

#[derive(Debug, Serialize)]
struct Flipped {
    from_observed: Measures,
    from_restored: Measures,
}

#[derive(Debug, Serialize)]
struct RestoreReport {
    nodes: Vec<[f64; 3]>,
    restored: Vec<[f64; 3]>,
    fixed: Vec<usize>,
    iterations: usize,
    converged: bool,
    diverged: bool,
    reason: String,
    update_norms: Vec<f64>,
    jacobian_ratios: Vec<f64>,
    delta_norm: f64,
    height: [f64; 2],
    volume: [f64; 2],
    top_diameter: [f64; 2],
    bottom_diameter: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    flipped: Option<Flipped>,
    /// Anderson steps taken and safeguard fallbacks (0 without --anderson).
    anderson_steps: usize,
    safeguard_fallbacks: usize,
    /// How the file's coordinates became these (unit, up axis, resting facet).
    placement: PlacementOut,
}

pub fn restore(a: &RestoreArgs) -> anyhow::Result<()> {
    let material = a.material.material()?;
    let solid = super::object::load_solid(&a.mesh, &a.place, a.size, !a.fix.is_explicit())?;
    let fixed = a.fix.nodes(&solid, &a.place)?;
    let mesh = &solid.mesh;
    let options = RestoreOptions {
        r: a.r,
        anderson: a.anderson,
        tol: a.tol,
        max_iter: a.max_iter,
        ..Default::default()
    };
    options.validate()?;
    let progress = softgrasp::task::Progress::new();
    let bar = ProgressBar::new(a.max_iter as u64);
    bar.set_style(ProgressStyle::with_template(
        "{spinner} restoring: iteration {pos} {msg}",
    )?);
    let res = std::thread::scope(|s| {
        let job = s.spawn(|| restore::restore(mesh, &material, &fixed, &options, Some(&progress)));
        while !job.is_finished() {
            bar.set_position(progress.done.load(std::sync::atomic::Ordering::Relaxed) as u64);
            std::thread::sleep(std::time::Duration::from_millis(80));
        }
        job.join()
    })
    .map_err(|_| anyhow::anyhow!("the restoration thread panicked"))??;
    bar.finish_and_clear();
    let (top, bottom) = restore::face_nodes(mesh.vertices());
    let before = ShapeMeasures::of(mesh, mesh.vertices(), &top, &bottom);
    let after = ShapeMeasures::of(mesh, &res.restored, &top, &bottom);
    let flipped = if a.flip {
        Some(Flipped {
            from_observed: restore::flipped_prediction(mesh, mesh.vertices(), &material, &top, &bottom)
                .context("predicting the flipped shape from the observed mesh")?
                .into(),
            from_restored: restore::flipped_prediction(mesh, &res.restored, &material, &top, &bottom)
                .context("predicting the flipped shape from the restored mesh")?
                .into(),
        })
    } else {
        None
    };
    if let Some(p) = &a.plot {
        let label = match a.anderson {
            Some(m) => format!("r = {}, Anderson m = {m}", a.r),
            None => format!("r = {}", a.r),
        };
        softgrasp::report::restore_convergence_png(
            &[softgrasp::report::ConvergenceRun {
                label: &label,
                update_norms: &res.update_norms,
                jacobian_ratios: &res.jacobian_ratios,
            }],
            a.tol,
            p,
        )?;
    }
    if let Some(out) = &a.output {
        if res.converged {
            write_solid(
                out,
                mesh,
                res.restored.clone(),
                &[VtuField::Vector {
                    name: "gravity_sag",
                    values: &res.delta,
                }],
                &[],
            )?;
        } else {
            eprintln!(
                "note: {} not written: the restoration did not converge ({})",
                out.display(),
                res.reason()
            );
        }
    }
    let report = RestoreReport {
        nodes: xyz(mesh.vertices()),
        restored: xyz(&res.restored),
        fixed: res.fixed.clone(),
        iterations: res.iterations,
        converged: res.converged,
        diverged: res.diverged(),
        reason: res.reason(),
        update_norms: res.update_norms.clone(),
        jacobian_ratios: res.jacobian_ratios.clone(),
        delta_norm: res.delta.iter().map(|x| x * x).sum::<f64>().sqrt(),
        height: [before.height, after.height],
        volume: [before.volume, after.volume],
        top_diameter: [before.top_diameter, after.top_diameter],
        bottom_diameter: [before.bottom_diameter, after.bottom_diameter],
        flipped,
        anderson_steps: res.anderson_steps,
        safeguard_fallbacks: res.safeguard_fallbacks,
        placement: PlacementOut::of(&solid),
    };
    if a.json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    if let Some(line) = report.placement.text() {
        outln!("{line}");
    }
    let pct = |x: [f64; 2]| 100.0 * (x[1] / x[0] - 1.0);
    if res.converged {
        outln!(
            "converged in {} iterations (r = {}{}): ‖Δ‖ = {:.4e} m",
            report.iterations,
            a.r,
            a.anderson
                .map(|m| format!(", Anderson m = {m}"))
                .unwrap_or_default(),
            report.delta_norm
        );
    } else {
        outln!("{} after {} iterations", report.reason, report.iterations);
    }
    outln!(
        "height {:.5} → {:.5} m ({:+.2} %), volume {:.4e} → {:.4e} m³ ({:+.2} %)",
        report.height[0],
        report.height[1],
        pct(report.height),
        report.volume[0],
        report.volume[1],
        pct(report.volume)
    );
    outln!(
        "top diameter {:.5} → {:.5} m, bottom diameter {:.5} → {:.5} m",
        report.top_diameter[0],
        report.top_diameter[1],
        report.bottom_diameter[0],
        report.bottom_diameter[1]
    );
    if let Some(f) = &report.flipped {
        for (name, m) in [("observed", &f.from_observed), ("restored", &f.from_restored)] {
            outln!(
                "flipped, from the {name} mesh: height {:.5} m, top Ø {:.5} m, bottom Ø {:.5} m, volume {:.4e} m³",
                m.height,
                m.top_diameter,
                m.bottom_diameter,
                m.volume
            );
        }
    }
    Ok(())
}
