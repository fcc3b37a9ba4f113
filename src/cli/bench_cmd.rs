//! `softgrasp bench …`: measured figures, printed (never asserted).

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use softgrasp::bench::{
    CandidateComplianceRow, Fem3dBenchRow, FemBenchRow, MapTiming, candidate_compliance_bench,
    compliance_refusal, cube_with_vertices, fem_bench_mesh, fem3d_bench_mesh, finger_move_bench,
    fitted_exponent, square_with_vertices, time_grasp_map, time_grasp_map_with,
};
use softgrasp::grasp::{EngineKind, EngineOptions};
use softgrasp::solve::{ComplianceMethod, ComplianceOptions};

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub which: BenchKind,
}

#[derive(Debug, Subcommand)]
pub enum BenchKind {
    /// The corpus surfaces (a directory with objects.json, e.g. tests/data/objects) meshed by
    /// softgrasp beside Gmsh's meshes of them (gmsh_volume_reference.json in the same
    /// directory): vertices, tetrahedra, time, volume and dihedral angles.
    Mesh {
        /// The corpus directory.
        #[arg(long, default_value = "tests/data/objects")]
        corpus: std::path::PathBuf,
        /// graded or uniform.
        #[arg(long, default_value = "graded")]
        mesher: softgrasp::mesh::SurfaceMesher,
        /// Only these objects (by name).
        #[arg(long, value_delimiter = ',')]
        only: Vec<String>,
        /// Repetitions (best time kept).
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Mutation fuzzing of every loader and parser (issue 17): cases, panics, hangs, clean
    /// errors and accepted inputs per format.
    Fuzz {
        /// Cases per format.
        #[arg(long, default_value_t = 10_000)]
        cases: u64,
        /// Only these formats (default: all; see softgrasp::fuzz::FORMATS).
        #[arg(long, value_delimiter = ',')]
        formats: Vec<String>,
        /// Seed of the mutations (the same seed gives the same cases).
        #[arg(long, default_value_t = 17)]
        seed: u64,
        /// Time limit of one case (s); a case over it counts as a hang.
        #[arg(long, default_value_t = 5.0)]
        time_limit: f64,
        /// Write the inputs of the (first five) failing cases of each format to this folder.
        #[arg(long)]
        save_failures: Option<std::path::PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Assembly and factorization of K on unit-square meshes of growing size.
    Fem {
        /// Target vertex counts.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1_000usize, 10_000, 100_000])]
        sizes: Vec<usize>,
        /// Repetitions (best time kept) of each step.
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Assembly, factorization and a gravity solve on tetrahedral cubes of growing size (3D).
    Fem3d {
        /// Target vertex counts.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1_000usize, 10_000, 100_000])]
        sizes: Vec<usize>,
        /// Time this tet mesh (or closed surface) instead of the built-in cubes.
        #[arg(long)]
        mesh: Option<std::path::PathBuf>,
        /// Repetitions (best time kept) of each step.
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Gravity-free restoration (Ch. 7): the jelly whole, and the cost of an iteration at
    /// about 100k vertices beside one `bench fem3d` solve of the same mesh.
    Restore {
        /// Vertex count of the large frustum (0 to skip).
        #[arg(long, default_value_t = 100_000)]
        large: usize,
        /// Also plot the sphere's convergence for r = 1, r = 0.5 and Anderson (PNG).
        #[arg(long)]
        plot: Option<std::path::PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Pick-up (Ch. 6): the whole jelly pick-up (~1,100 vertices) and a sphere of about
    /// `large` vertices, with the solver's work counts.
    Pickup {
        /// Vertex count of the large sphere (0 to skip).
        #[arg(long, default_value_t = 10_000)]
        large: usize,
        /// Also pick up every object of a corpus directory (its objects.json manifest, e.g.
        /// tests/data/objects), at the two opposite surface points the corpus test uses.
        #[arg(long, value_name = "DIR")]
        corpus: Option<std::path::PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Workbench update time when a finger moves (CPU side of a frame: the state update, then
    /// the deformed plate and edge arrays), over every boundary node of a lobed solid.
    FingerMove {
        /// Vertex count of the lobed solid (3111: the reference mesh, else a refined one).
        #[arg(long, default_value_t = 3_111)]
        vertices: usize,
        /// Engine: compliance (default), spectral or bem.
        #[arg(long, default_value = "compliance")]
        engine: EngineKind,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Redrawing a deformed solid in the workbench (CPU side of a frame): the drawn points,
    /// the |δ| colours and the flat-shaded surface and edge meshes of a ~100k-tet cube.
    #[cfg(feature = "gui")]
    View {
        /// Cells per side of the Kuhn cube (6 tetrahedra each; 26 gives 105,456 tets).
        #[arg(long, default_value_t = 26)]
        cells: usize,
        /// Redraws timed (each with another exaggeration, as the slider does).
        #[arg(long, default_value_t = 50)]
        frames: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Whole graspable map by boundary elements vs the FEM compliance engine at growing size.
    Bem {
        /// Vertex counts of refined lobed solids (the first uses the reference mesh if 3111).
        #[arg(long, value_delimiter = ',', default_values_t = vec![3_111usize, 10_000, 30_000, 100_000])]
        sizes: Vec<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Planning the §8.4 ring lift over many seeds: time, success rate, way-point counts.
    Plan {
        /// Number of seeds.
        #[arg(long, default_value_t = 100)]
        seeds: usize,
        /// RRT iterations before a run counts as a failure.
        #[arg(long, default_value_t = 20_000)]
        iterations: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Whole graspable map of one solid with both engines, and the compliance engine's growth.
    GraspMap {
        /// Mesh to map (default: the built-in ~3,100-vertex lobed solid, meshes/lobed_tri3_3111.msh).
        #[arg(long)]
        mesh: Option<std::path::PathBuf>,
        /// Vertex counts of refined lobed solids for the compliance engine's growth (0 to skip).
        #[arg(long, value_delimiter = ',', default_values_t = vec![10_000usize, 30_000, 100_000])]
        sizes: Vec<usize>,
        /// Relative squeeze depth.
        #[arg(long, default_value_t = 0.1)]
        rho: f64,
        /// Friction coefficient.
        #[arg(long, default_value_t = 0.5)]
        mu: f64,
        /// Whole runs of the compliance engine per mesh (the fastest is reported; the spectral
        /// engine runs once).
        #[arg(long, default_value_t = 3)]
        reps: usize,
        /// How the compliance engine computes C: substructured (default), schur or solves.
        #[arg(long, default_value = "substructured")]
        method: ComplianceMethod,
        /// Dense memory budget of the compliance engine (MiB).
        #[arg(long, default_value_t = 1024)]
        budget_mib: usize,
        /// Budget (MiB) of a second run on the largest mesh that shows the typed refusal (0 to
        /// skip).
        #[arg(long, default_value_t = 64)]
        refusal_budget_mib: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Serialize)]
struct GraspBenchReport {
    nodes: usize,
    boundary: usize,
    spectral_s: f64,
    compliance_s: f64,
    ratio: f64,
    per_test_us: f64,
    /// Whether both engines produced the same map.
    maps_agree: bool,
    spectral: MapTiming,
    compliance: MapTiming,
    /// Compliance engine on refined meshes (the first row is the mesh above).
    scaling: Vec<MapTiming>,
    /// Fitted exponent of the compliance engine's whole-map time against vertices.
    exponent: Option<f64>,
    /// The compliance engine's dense budget (bytes).
    budget_bytes: usize,
    /// The largest mesh again with a smaller budget: the typed refusal.
    refusal: Option<Refusal>,
}

#[derive(Debug, Serialize)]
struct Refusal {
    nodes: usize,
    budget_bytes: usize,
    /// The error's message (`None`: accepted, the budget was large enough).
    error: Option<String>,
}

#[derive(Debug, Serialize)]
struct FemBenchReport {
    rows: Vec<FemBenchRow>,
    /// Fitted growth exponents t ∝ n^k over the rows.
    exponents: Exponents,
}

#[derive(Debug, Serialize)]
struct Exponents {
    assembly: f64,
    symbolic: f64,
    numeric: f64,
    solve: f64,
}

pub fn run(a: &BenchArgs) -> anyhow::Result<()> {
    match &a.which {
        BenchKind::Mesh {
            corpus,
            mesher,
            only,
            reps,
            json,
        } => super::bench_mesh::mesh_bench(corpus, *mesher, only, *reps, *json),
        BenchKind::Fuzz {
            cases,
            formats,
            seed,
            time_limit,
            save_failures,
            json,
        } => fuzz_bench(
            *cases,
            formats,
            *seed,
            *time_limit,
            save_failures.as_deref(),
            *json,
        ),
        BenchKind::Fem { sizes, reps, json } => {
            if sizes.len() < 2 || sizes.iter().any(|&s| s < 10) {
                anyhow::bail!("give at least two sizes of at least 10 vertices");
            }
            let bar = ProgressBar::new(sizes.len() as u64);
            bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} meshes {msg}")?);
            let mut rows = Vec::new();
            for &s in sizes {
                bar.set_message(format!("~{s} vertices"));
                let mesh = square_with_vertices(s)?;
                rows.push(fem_bench_mesh(&mesh, *reps)?);
                bar.inc(1);
            }
            bar.finish_and_clear();
            let n: Vec<f64> = rows.iter().map(|r| r.vertices as f64).collect();
            let fit =
                |f: fn(&FemBenchRow) -> f64| fitted_exponent(&n, &rows.iter().map(f).collect::<Vec<_>>());
            let exponents = Exponents {
                assembly: fit(|r| r.assembly_s),
                symbolic: fit(|r| r.symbolic_s),
                numeric: fit(|r| r.numeric_s),
                solve: fit(|r| r.solve_s),
            };
            let report = FemBenchReport { rows, exponents };
            if *json {
                outln!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                outln!(
                    "{:>9} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
                    "vertices",
                    "dofs",
                    "pattern_s",
                    "assembly_s",
                    "symbolic_s",
                    "numeric_s",
                    "solve_s"
                );
                for r in &report.rows {
                    outln!(
                        "{:>9} {:>9} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e}",
                        r.vertices,
                        r.dofs,
                        r.pattern_s,
                        r.assembly_s,
                        r.symbolic_s,
                        r.numeric_s,
                        r.solve_s
                    );
                }
                let e = &report.exponents;
                outln!(
                    "growth exponents (t ∝ n^k): assembly {:.2}, symbolic {:.2}, numeric {:.2}, solve {:.2}",
                    e.assembly,
                    e.symbolic,
                    e.numeric,
                    e.solve
                );
            }
            Ok(())
        }
        BenchKind::Fem3d {
            sizes,
            mesh,
            reps,
            json,
        } => fem3d_bench(sizes, mesh.as_deref(), *reps, *json),
        BenchKind::Restore { large, plot, json } => restore_bench(*large, plot.as_deref(), *json),
        BenchKind::Pickup { large, corpus, json } => pickup_bench(*large, corpus.as_deref(), *json),
        BenchKind::FingerMove {
            vertices,
            engine,
            json,
        } => finger_move(*vertices, *engine, *json),
        #[cfg(feature = "gui")]
        BenchKind::View { cells, frames, json } => view_bench(*cells, *frames, *json),
        BenchKind::Bem { sizes, json } => bem_bench(sizes, *json),
        BenchKind::Plan {
            seeds,
            iterations,
            json,
        } => plan_bench(*seeds, *iterations, *json),
        BenchKind::GraspMap {
            mesh,
            sizes,
            rho,
            mu,
            reps,
            method,
            budget_mib,
            refusal_budget_mib,
            json,
        } => {
            let mesh = std::sync::Arc::new(match mesh {
                Some(p) => softgrasp::io::load_mesh(p, None)?,
                None => softgrasp::mesh::reference::lobed_solid(),
            });
            let budget_bytes = budget_mib.saturating_mul(1 << 20);
            let options = EngineOptions {
                compliance: ComplianceOptions {
                    budget_bytes,
                    method: *method,
                    ..Default::default()
                },
            };
            let spinner = ProgressBar::new_spinner();
            spinner.enable_steady_tick(std::time::Duration::from_millis(120));
            spinner.set_message("compliance engine");
            let (compliance, cmap) =
                time_grasp_map_with(&mesh, EngineKind::Compliance, &options, *rho, *mu, *reps)?;
            spinner.set_message("spectral engine (dense decomposition, O(n³))");
            let (spectral, smap) = time_grasp_map(&mesh, EngineKind::Spectral, *rho, *mu)?;
            let mut scaling = vec![compliance.clone()];
            let mut largest = None;
            for &s in sizes.iter().filter(|&&s| s > 0) {
                spinner.set_message(format!("compliance engine, ~{s} vertices"));
                let refined = std::sync::Arc::new(softgrasp::mesh::reference::lobed_solid_with_vertices(s));
                scaling.push(
                    time_grasp_map_with(&refined, EngineKind::Compliance, &options, *rho, *mu, *reps)?.0,
                );
                largest = Some(refined);
            }
            let refusal = match (*refusal_budget_mib, largest.or_else(|| Some(mesh.clone()))) {
                (0, _) | (_, None) => None,
                (mib, Some(m)) => {
                    spinner.set_message(format!("compliance engine with a {mib} MiB budget"));
                    let budget_bytes = mib.saturating_mul(1 << 20);
                    Some(Refusal {
                        nodes: m.num_vertices(),
                        budget_bytes,
                        error: compliance_refusal(&m, budget_bytes)?,
                    })
                }
            };
            spinner.finish_and_clear();
            let exponent = (scaling.len() >= 2).then(|| {
                let n: Vec<f64> = scaling.iter().map(|r| r.nodes as f64).collect();
                let t: Vec<f64> = scaling.iter().map(|r| r.total_s).collect();
                fitted_exponent(&n, &t)
            });
            let report = GraspBenchReport {
                nodes: compliance.nodes,
                boundary: compliance.boundary,
                spectral_s: spectral.total_s,
                compliance_s: compliance.total_s,
                ratio: spectral.total_s / compliance.total_s,
                per_test_us: 1e6 * compliance.map_s / compliance.pairs as f64,
                maps_agree: cmap.matrix() == smap.matrix(),
                spectral,
                compliance,
                scaling,
                exponent,
                budget_bytes,
                refusal,
            };
            if *json {
                outln!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                outln!(
                    "{} vertices, {} boundary: whole map spectral {:.3} s, compliance {:.4} s, ratio {:.0}x, {:.2} µs per placement test; maps agree: {}",
                    report.nodes,
                    report.boundary,
                    report.spectral_s,
                    report.compliance_s,
                    report.ratio,
                    report.per_test_us,
                    report.maps_agree
                );
                let mb = |b: Option<usize>| b.map_or(f64::NAN, |b| b as f64 / 1e6);
                for r in &report.scaling {
                    outln!(
                        "  compliance: {:>7} vertices, {:>5} boundary, {:>8} pairs: preprocess {:.4} s, map {:.4} s, total {:.4} s (best of {}, CPU {:.4} s); factor {:.1} MB, C {:.1} MB, dense work {:.1} MB, peak RSS {:.1} MB; C by {}",
                        r.nodes,
                        r.boundary,
                        r.pairs,
                        r.preprocess_s,
                        r.map_s,
                        r.total_s,
                        r.reps,
                        r.cpu_s.unwrap_or(f64::NAN),
                        mb(r.factor_bytes),
                        mb(r.compliance_bytes),
                        mb(r.dense_work_bytes),
                        mb(r.peak_rss_bytes.map(|b| b as usize)),
                        r.method.map_or("-".to_string(), |m| m.to_string())
                    );
                }
                if let Some(k) = report.exponent {
                    outln!("  whole-map time ∝ n^{k:.2}");
                }
                if let Some(r) = &report.refusal {
                    outln!(
                        "  {} vertices with a dense budget of {} bytes: {}",
                        r.nodes,
                        r.budget_bytes,
                        r.error.as_deref().unwrap_or("accepted")
                    );
                }
            }
            Ok(())
        }
    }
}

/// Moves the moving finger over every boundary node of a lobed solid and times what one
/// workbench frame does on the CPU ([`softgrasp::bench::finger_move_bench`]).
fn finger_move(vertices: usize, engine: EngineKind, json: bool) -> anyhow::Result<()> {
    if vertices < 100 {
        anyhow::bail!("give at least 100 vertices");
    }
    let mesh = std::sync::Arc::new(if vertices == 3_111 {
        softgrasp::mesh::reference::lobed_solid()
    } else {
        softgrasp::mesh::reference::lobed_solid_with_vertices(vertices)
    });
    let r = finger_move_bench(mesh, engine, 0.1, 0.5, 1.0)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        outln!(
            "{} vertices, {} finger moves ({:?} engine, fields: {}): state update {:.0} µs mean / {:.0} µs median / {:.0} µs worst; with the plate and edge arrays {:.0} µs mean / {:.0} µs median / {:.0} µs worst (60 Hz frame: {:.0} µs); set-up {:.3} s, field columns {:.3} s",
            r.nodes,
            r.moves,
            r.engine,
            r.field_path,
            r.solve_mean_us,
            r.solve_median_us,
            r.solve_max_us,
            r.frame_mean_us,
            r.frame_median_us,
            r.frame_max_us,
            r.budget_us,
            r.setup_s,
            r.interior_s
        );
    }
    Ok(())
}

#[cfg(feature = "gui")]
#[derive(Debug, Serialize)]
struct ViewReport {
    tets: usize,
    nodes: usize,
    surface_triangles: usize,
    frames: usize,
    /// Mean and worst CPU time of one redraw (µs).
    redraw_mean_us: f64,
    redraw_max_us: f64,
    /// Mean and worst CPU time of one redraw while the clipping plane moves (µs).
    clipped_redraw_mean_us: f64,
    clipped_redraw_max_us: f64,
    /// The budget per frame (µs).
    budget_us: f64,
    /// The gravity solve that gives the field (assembly, factorization, solve; ms).
    solve_ms: f64,
}

/// Times the redraw of a sagging Kuhn cube of `cells`³ cells as the exaggeration slider
/// moves: what the workbench does on the CPU in a frame where the drawn shape changes.
#[cfg(feature = "gui")]
fn view_bench(cells: usize, frames: usize, json: bool) -> anyhow::Result<()> {
    use softgrasp::app::solid::SolidBench;
    use softgrasp::app::solid_view;
    use softgrasp::mesh::SolidShape;
    use softgrasp::scene::{ColorMode, ObjectSource, SolidScene};
    use std::time::Instant;
    anyhow::ensure!((2..=60).contains(&cells), "--cells must be in 2..=60");
    anyhow::ensure!(frames >= 1, "--frames must be at least 1");
    let side = 0.1;
    let mesh = SolidShape::Box { extent: [side; 3] }.mesh(side / cells as f64)?;
    let scene = SolidScene::foam(ObjectSource::Builtin("bench cube".into()));
    let t0 = Instant::now();
    let mut solid = SolidBench::new(mesh, &scene, "bench".into()).map_err(anyhow::Error::msg)?;
    while solid.sag.is_none() {
        solid.poll().map_err(anyhow::Error::msg)?;
        std::thread::sleep(std::time::Duration::from_millis(2));
        anyhow::ensure!(t0.elapsed().as_secs() < 600, "the gravity solve did not finish");
    }
    let solve_ms = solid.sag.as_ref().map_or(0.0, |r| 1e3 * r.seconds);
    let mut times = Vec::with_capacity(frames);
    for f in 0..frames {
        let x = 1.0 + 999.0 * f as f64 / frames.max(2) as f64;
        let t = Instant::now();
        let drawn = solid_view::drawn_solid(&solid, None, ColorMode::Displacement, x);
        std::hint::black_box(drawn);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    // The clipping plane's slider moving through the solid, the inside coloured by the
    // strain-energy density: the kept tetrahedra, their boundary and its edges every frame.
    let mut clipped = Vec::with_capacity(frames);
    for f in 0..frames {
        let clip = softgrasp::scene::ClipPlane {
            normal: [0.0, -1.0, 0.0],
            position: 0.2 + 0.6 * f as f64 / frames.max(2) as f64,
        };
        let t = Instant::now();
        let drawn = solid_view::drawn_solid(&solid, Some(&clip), ColorMode::StrainEnergy, 100.0);
        std::hint::black_box(drawn);
        clipped.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let r = ViewReport {
        tets: solid.mesh.num_tets(),
        nodes: solid.mesh.num_vertices(),
        surface_triangles: solid.mesh.surface_triangles().len(),
        frames,
        redraw_mean_us: times.iter().sum::<f64>() / frames as f64,
        redraw_max_us: times.iter().copied().fold(0.0, f64::max),
        clipped_redraw_mean_us: clipped.iter().sum::<f64>() / frames as f64,
        clipped_redraw_max_us: clipped.iter().copied().fold(0.0, f64::max),
        budget_us: 2000.0,
        solve_ms,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        outln!(
            "{} tets, {} nodes, {} surface triangles: redraw {:.0} µs mean / {:.0} µs worst over {} frames, with a moving clipping plane {:.0} µs / {:.0} µs (budget {:.0} µs); gravity solve {:.0} ms",
            r.tets,
            r.nodes,
            r.surface_triangles,
            r.redraw_mean_us,
            r.redraw_max_us,
            r.frames,
            r.clipped_redraw_mean_us,
            r.clipped_redraw_max_us,
            r.budget_us,
            r.solve_ms
        );
    }
    Ok(())
}

fn plan_bench(seeds: usize, iterations: usize, json: bool) -> anyhow::Result<()> {
    use softgrasp::plan::{ConeRatioDistribution, RingLift, RingLiftParams, Sampling};
    let t0 = std::time::Instant::now();
    let lift = RingLift::section_8_4(120, 0.0, RingLiftParams::default())?;
    let setup_ms = 1e3 * t0.elapsed().as_secs_f64();
    let bar = ProgressBar::new(2 * seeds as u64);
    let biased = Sampling::ConeBiased(ConeRatioDistribution::new([0.0, 0.0], [0.5, 0.5])?);
    let rows = [("uniform", Sampling::Uniform), ("biased (8.43)", biased)]
        .map(|(name, s)| softgrasp::bench::plan_seeds(&lift, s, name, seeds, iterations, || bar.inc(1)));
    bar.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    outln!(
        "§8.4 ellipse, 120 nodes, fingers at the equator, μ = 0.8, κ = 1; set-up (K, K⁺, C, L) {setup_ms:.2} ms; {seeds} seeds each"
    );
    for r in &rows {
        outln!(
            "  {:<14} success {}/{}; time mean {:.2} ms, median {:.2} ms, max {:.2} ms; iterations {:.1}; tree nodes {:.1}; way-points raw {:.2} -> shortened {:.2}",
            r.sampling,
            r.successes,
            r.seeds,
            1e3 * r.mean_s,
            1e3 * r.median_s,
            1e3 * r.max_s,
            r.mean_iterations,
            r.mean_tree_nodes,
            r.mean_raw_points,
            r.mean_short_points
        );
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct BemBenchRow {
    bem: MapTiming,
    compliance: MapTiming,
    /// Compliance total over BEM total (> 1: BEM is faster).
    speedup: f64,
    /// Placements where the verdicts differ.
    verdicts_differ: usize,
}

fn bem_bench(sizes: &[usize], json: bool) -> anyhow::Result<()> {
    let bar = ProgressBar::new(sizes.len() as u64);
    let mut rows = Vec::new();
    for &n in sizes {
        bar.set_message(format!("~{n} vertices"));
        let mesh = std::sync::Arc::new(if n == 3_111 {
            softgrasp::mesh::reference::lobed_solid()
        } else {
            softgrasp::mesh::reference::lobed_solid_with_vertices(n)
        });
        let (bem, bmap) = time_grasp_map(&mesh, EngineKind::Bem, 0.1, 0.5)?;
        let (compliance, cmap) = time_grasp_map(&mesh, EngineKind::Compliance, 0.1, 0.5)?;
        let (bm, cm) = (bmap.matrix(), cmap.matrix());
        let differ = bm
            .iter()
            .flatten()
            .zip(cm.iter().flatten())
            .filter(|(a, b)| a != b)
            .count();
        rows.push(BemBenchRow {
            speedup: compliance.total_s / bem.total_s,
            bem,
            compliance,
            verdicts_differ: differ,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    outln!("whole graspable map of the lobed solid (ρ = 0.1, μ = 0.5): BEM vs FEM compliance engine");
    for r in &rows {
        outln!(
            "  {:>7} vertices, {:>4} boundary: BEM {:.3} s (preprocess {:.3} s) | compliance {:.3} s (preprocess {:.3} s) | compliance/BEM {:.2}x | verdicts differ at {} of {} ordered placements",
            r.bem.nodes,
            r.bem.boundary,
            r.bem.total_s,
            r.bem.preprocess_s,
            r.compliance.total_s,
            r.compliance.preprocess_s,
            r.speedup,
            r.verdicts_differ,
            2 * r.bem.pairs
        );
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct Fem3dBenchReport {
    rows: Vec<Fem3dBenchRow>,
    /// Fitted growth exponents t ∝ n^k over the rows (absent for a single mesh).
    exponents: Option<Exponents>,
    /// The compliance of each mesh's contact candidates (near the fingertips; also the table
    /// band) from one factorization with the set ordered last.
    compliance: Vec<CandidateComplianceRow>,
}

fn fem3d_bench(
    sizes: &[usize],
    mesh: Option<&std::path::Path>,
    reps: usize,
    json: bool,
) -> anyhow::Result<()> {
    if sizes.is_empty() || sizes.iter().any(|&s| s < 8) {
        anyhow::bail!("give sizes of at least 8 vertices");
    }
    let given = mesh.map(|p| softgrasp::io::load_tet_mesh(p, None)).transpose()?;
    let meshes: Vec<usize> = if given.is_some() { vec![0] } else { sizes.to_vec() };
    let bar = ProgressBar::new(meshes.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} meshes {msg}")?);
    let mut rows = Vec::new();
    let mut compliance = Vec::new();
    let budget_bytes = softgrasp::solve::DEFAULT_COMPLIANCE_BUDGET;
    for &target in &meshes {
        let m = match &given {
            Some(m) => m.clone(),
            None => cube_with_vertices(target)?,
        };
        bar.set_message(format!("{} vertices", m.num_vertices()));
        rows.push(fem3d_bench_mesh(&m, reps)?);
        for table in [false, true] {
            compliance.push(candidate_compliance_bench(&m, table, budget_bytes)?);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let exponents = (rows.len() >= 2).then(|| {
        let n: Vec<f64> = rows.iter().map(|r| r.vertices as f64).collect();
        let fit = |f: fn(&Fem3dBenchRow) -> f64| fitted_exponent(&n, &rows.iter().map(f).collect::<Vec<_>>());
        Exponents {
            assembly: fit(|r| r.assembly_s),
            symbolic: fit(|r| r.symbolic_s),
            numeric: fit(|r| r.numeric_s),
            solve: fit(|r| r.solve_s),
        }
    });
    let report = Fem3dBenchReport {
        rows,
        exponents,
        compliance,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    outln!(
        "{:>9} {:>9} {:>9} {:>11} {:>11} {:>10} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>6} {:>8}",
        "vertices",
        "tets",
        "dofs",
        "L nnz",
        "L nnz amd",
        "pattern_s",
        "assembly_s",
        "symbolic_s",
        "numeric_s",
        "solve_s",
        "f32 num_s",
        "f32 solve_s",
        "refine",
        "gravity"
    );
    for r in &report.rows {
        outln!(
            "{:>9} {:>9} {:>9} {:>11} {:>11} {:>10.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {:>6} {:>8}",
            r.vertices,
            r.tetrahedra,
            r.dofs,
            r.factor_nnz,
            r.amd_factor_nnz,
            r.pattern_s,
            r.assembly_s,
            r.symbolic_s,
            r.numeric_s,
            r.solve_s,
            r.mixed_numeric_s,
            r.mixed_solve_s,
            r.mixed_refinement_iterations,
            r.precision
        );
    }
    if let Some(e) = &report.exponents {
        outln!(
            "growth exponents (t ∝ n^k): assembly {:.2}, symbolic {:.2}, numeric {:.2}, solve {:.2}",
            e.assembly,
            e.symbolic,
            e.numeric,
            e.solve
        );
    }
    outln!("compliance of the contact candidates (one factorization, the set ordered last):");
    for c in &report.compliance {
        match (&c.refused, c.schur_s) {
            (Some(e), _) => outln!(
                "  {:>9} vertices, {:<13} {:>5} nodes ({} DOFs): refused: {e}",
                c.vertices,
                c.set,
                c.candidates,
                c.dofs
            ),
            (None, Some(t)) => outln!(
                "  {:>9} vertices, {:<13} {:>5} nodes ({} DOFs): {:.3} s (assembly, ordering, factor {} entries, C {:.1} MB); peak RSS {:.0} MB{}",
                c.vertices,
                c.set,
                c.candidates,
                c.dofs,
                t,
                c.factor_nnz.unwrap_or(0),
                c.compliance_bytes as f64 / 1e6,
                c.peak_rss_bytes.map_or(f64::NAN, |b| b as f64 / 1e6),
                match (c.solves_s, c.solves_rel_diff) {
                    (Some(s), Some(d)) =>
                        format!("; one solve per DOF {s:.3} s, max difference {d:.1e} of max |C|"),
                    _ => String::new(),
                }
            ),
            (None, None) => {}
        }
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct SphereRun {
    label: String,
    iterations: usize,
    converged: bool,
    diverged: bool,
    reason: String,
    seconds: f64,
}

#[derive(Debug, Serialize)]
struct RestoreBenchReport {
    /// The Chapter 7 jelly (frustum, ~1,100 vertices, r = 1).
    jelly: softgrasp::bench::RestoreBenchRow,
    /// The thesis's sphere on its lowest facet: r = 1, r = 0.5 and Anderson (m = 5, r = 1).
    sphere: Vec<SphereRun>,
    /// A frustum of about `large` vertices: two iterations.
    large: Option<softgrasp::bench::RestoreBenchRow>,
    /// One `bench fem3d` row on the same large mesh (pattern, assembly, analysis, factor, solve).
    large_fem3d: Option<Fem3dBenchRow>,
    /// per_iteration_s / (the fem3d row's whole solve from scratch).
    iteration_over_solve: Option<f64>,
}

fn restore_bench(large: usize, plot: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
    use softgrasp::fem::SolidMaterial;
    use softgrasp::mesh::SolidShape;
    use softgrasp::restore::{RestoreOptions, restore};
    let frustum = |size: f64| {
        SolidShape::Frustum {
            bottom_radius: 0.031,
            top_radius: 0.025,
            height: 0.031,
        }
        .mesh(size)
    };
    let spinner = ProgressBar::new_spinner();
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner.set_message("jelly");
    let jelly = softgrasp::bench::restore_bench_mesh(
        &frustum(0.0055)?,
        &SolidMaterial::jelly(),
        &RestoreOptions::default(),
    )?;
    spinner.set_message("sphere");
    let sphere = SolidShape::Sphere { radius: 0.05 }.mesh(0.0165)?;
    let facet = sphere.surface_triangles()[sphere.lowest_surface_triangle()].to_vec();
    let mut runs = Vec::new();
    let mut curves = Vec::new();
    for (label, r, anderson) in [
        ("r = 1", 1.0, None),
        ("r = 0.5", 0.5, None),
        ("Anderson m = 5, r = 1", 1.0, Some(5)),
    ] {
        let options = RestoreOptions {
            r,
            anderson,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let res = restore(&sphere, &SolidMaterial::sphere(), &facet, &options, None)?;
        runs.push(SphereRun {
            label: label.into(),
            iterations: res.iterations,
            converged: res.converged,
            diverged: res.diverged(),
            reason: res.reason(),
            seconds: t.elapsed().as_secs_f64(),
        });
        curves.push((label, res.update_norms, res.jacobian_ratios));
    }
    if let Some(p) = plot {
        let series: Vec<softgrasp::report::ConvergenceRun<'_>> = curves
            .iter()
            .map(|(l, u, j)| softgrasp::report::ConvergenceRun {
                label: l,
                update_norms: u,
                jacobian_ratios: j,
            })
            .collect();
        softgrasp::report::restore_convergence_png(&series, 1e-6, p)?;
    }
    let (mut large_row, mut large_fem3d, mut ratio) = (None, None, None);
    if large > 0 {
        spinner.set_message(format!("frustum of ~{large} vertices"));
        // Vertex count grows as size⁻³: 1,085 vertices at 5.5 mm.
        let size = 0.0055 * (1085.0 / large as f64).cbrt();
        let mesh = frustum(size)?;
        let options = RestoreOptions {
            max_iter: 2,
            ..Default::default()
        };
        let row = softgrasp::bench::restore_bench_mesh(&mesh, &SolidMaterial::jelly(), &options)?;
        let fem = fem3d_bench_mesh(&mesh, 1)?;
        let from_scratch = fem.pattern_s + fem.assembly_s + fem.symbolic_s + fem.numeric_s + fem.solve_s;
        ratio = Some(row.per_iteration_s / from_scratch);
        large_row = Some(row);
        large_fem3d = Some(fem);
    }
    spinner.finish_and_clear();
    let report = RestoreBenchReport {
        jelly,
        sphere: runs,
        large: large_row,
        large_fem3d,
        iteration_over_solve: ratio,
    };
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let j = &report.jelly;
    outln!(
        "jelly ({} vertices): {} iterations, {:.3} s whole ({:.3} s set-up, {:.4} s per iteration; {} factorizations, {} solves by conjugate gradients with {} iterations)",
        j.vertices,
        j.iterations,
        j.whole_s,
        j.setup_s,
        j.per_iteration_s,
        j.factorizations,
        j.nearby_solves,
        j.krylov_iterations
    );
    for s in &report.sphere {
        outln!(
            "sphere, {}: {} iterations, {} ({:.3} s){}",
            s.label,
            s.iterations,
            if s.converged { "converged" } else { "not converged" },
            s.seconds,
            if s.reason.is_empty() {
                String::new()
            } else {
                format!(": {}", s.reason)
            }
        );
    }
    if let (Some(l), Some(f), Some(r)) = (&report.large, &report.large_fem3d, report.iteration_over_solve) {
        outln!(
            "frustum ({} vertices): {:.3} s per iteration vs {:.3} s for one bench fem3d solve from scratch (ratio {:.2})",
            l.vertices,
            l.per_iteration_s,
            f.pattern_s + f.assembly_s + f.symbolic_s + f.numeric_s + f.solve_s,
            r
        );
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct FuzzBenchReport {
    seed: u64,
    time_limit_s: f64,
    formats: Vec<softgrasp::fuzz::FuzzReport>,
}

fn fuzz_bench(
    cases: u64,
    names: &[String],
    seed: u64,
    time_limit: f64,
    save: Option<&std::path::Path>,
    json: bool,
) -> anyhow::Result<()> {
    use softgrasp::fuzz::{FORMATS, format, fuzz_format, quiet_panics};
    if !(time_limit.is_finite() && time_limit > 0.0) {
        anyhow::bail!("--time-limit {time_limit} must be a positive number of seconds");
    }
    let selected: Vec<&'static softgrasp::fuzz::FuzzFormat> = if names.is_empty() {
        FORMATS.iter().collect()
    } else {
        names
            .iter()
            .map(|n| {
                format(n).ok_or_else(|| {
                    let all: Vec<&str> = FORMATS.iter().map(|f| f.name).collect();
                    anyhow::anyhow!("unknown fuzz format {n:?}; the formats are {}", all.join(", "))
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let limit = std::time::Duration::from_secs_f64(time_limit);
    let mut reports = Vec::new();
    {
        let _quiet = quiet_panics();
        for f in selected {
            if !json {
                eprintln!("fuzzing {} ({}), {cases} cases …", f.name, f.what);
            }
            let r = fuzz_format(f, cases, seed, limit);
            if let Some(dir) = save {
                std::fs::create_dir_all(dir)?;
                for (case, _) in &r.failures {
                    let path = dir.join(format!("{}_{case}.bin", f.name));
                    std::fs::write(&path, softgrasp::fuzz::case_input(f, seed, *case))?;
                }
            }
            reports.push(r);
        }
    }
    if json {
        let out = FuzzBenchReport {
            seed,
            time_limit_s: time_limit,
            formats: reports.clone(),
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        outln!(
            "{:<14} {:>9} {:>7} {:>6} {:>13} {:>9} {:>8} {:>9} {:>11}",
            "format",
            "cases",
            "panics",
            "hangs",
            "clean_errors",
            "accepted",
            "invalid",
            "time (s)",
            "slowest (s)"
        );
        for r in &reports {
            outln!(
                "{:<14} {:>9} {:>7} {:>6} {:>13} {:>9} {:>8} {:>9.1} {:>11.3}",
                r.format,
                r.cases,
                r.panics,
                r.hangs,
                r.clean_errors,
                r.accepted,
                r.invalid,
                r.seconds,
                r.slowest_case
            );
            for (case, what) in &r.failures {
                outln!("    case {case}: {what}");
            }
        }
    }
    let bad: u64 = reports.iter().map(|r| r.panics + r.hangs + r.invalid).sum();
    if bad > 0 {
        anyhow::bail!("{bad} failing fuzz cases (panics, hangs or invalid accepted inputs)");
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct PickupBenchRow {
    object: String,
    vertices: usize,
    success: bool,
    reason: String,
    /// The whole pick-up: K assembled and factorised once, candidate compliance, rest,
    /// squeeze with the liftability test, lift.
    seconds: f64,
    states: usize,
    events: usize,
    /// Factorizations of K (one: every step reuses it and the candidate compliance).
    stiffness_factorizations: usize,
    /// Contact solves, Newton iterations and dense LU factorizations of Newton matrices.
    contact_solves: usize,
    newton_iterations: usize,
    newton_factorizations: usize,
    /// BiCGSTAB iterations (the Newton steps solved with a stale LU as preconditioner).
    krylov_iterations: usize,
}

/// One object of a corpus manifest, placed and meshed, with its pick-up.
struct CorpusCase {
    name: String,
    mesh: softgrasp::mesh::TetMesh3d,
    material: softgrasp::fem::SolidMaterial,
    params: softgrasp::pickup::PickupParams,
}

/// The pick-ups of a corpus directory's `objects.json` (entries with `skip` left out): each
/// object read in its unit and up axis, set down on its resting facet (meshed at its `size_m`),
/// the fingers at [`softgrasp::pickup::opposite_points`], the manifest's tips and friction.
fn corpus_cases(dir: &std::path::Path) -> anyhow::Result<Vec<CorpusCase>> {
    use anyhow::Context;
    use softgrasp::fem::SolidMaterial;
    use softgrasp::io::SolidOptions;
    use softgrasp::pickup::PickupParams;
    let manifest = dir.join("objects.json");
    let text =
        std::fs::read_to_string(&manifest).with_context(|| format!("cannot read {}", manifest.display()))?;
    let entries: Vec<serde_json::Value> = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a list of objects", manifest.display()))?;
    let mut out = Vec::new();
    for e in entries.iter().filter(|e| e.get("skip").is_none()) {
        let field = |k: &str| {
            e.get(k)
                .with_context(|| format!("{}: an object without `{k}`", manifest.display()))
        };
        let num = |v: &serde_json::Value, k: &str| {
            v.get(k)
                .and_then(serde_json::Value::as_f64)
                .with_context(|| format!("{}: `{k}` is not a number", manifest.display()))
        };
        let text_of = |k: &str| -> anyhow::Result<String> {
            field(k)?
                .as_str()
                .map(str::to_string)
                .with_context(|| format!("{}: `{k}` is not a string", manifest.display()))
        };
        let name = text_of("name")?;
        let options = SolidOptions {
            unit: text_of("unit")?.parse()?,
            up: text_of("up")?.parse()?,
            size: e.get("size_m").and_then(serde_json::Value::as_f64),
            ..SolidOptions::default()
        };
        let solid = softgrasp::io::load_solid(&dir.join(text_of("file")?), &options, None)
            .with_context(|| format!("cannot load the corpus object {name}"))?;
        let m = field("material")?;
        let material = SolidMaterial::new(num(m, "young")?, num(m, "poisson")?, num(m, "density")?)?;
        let k = field("pickup")?;
        let radius = num(k, "radius")?;
        let at = softgrasp::pickup::opposite_points(&solid.mesh, radius)
            .with_context(|| format!("{name}: no two opposite surface points"))?;
        let mut params = PickupParams::new(at, radius);
        params.mu_finger = num(k, "mu_finger")?;
        params.mu_table = num(k, "mu_table")?;
        params.step = num(k, "step")?;
        params.max_depth = num(k, "max_depth")?;
        params.lift = num(k, "lift")?;
        out.push(CorpusCase {
            name,
            mesh: solid.mesh,
            material,
            params,
        });
    }
    Ok(out)
}

fn pickup_bench(large: usize, corpus: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
    use nalgebra::Point3;
    use softgrasp::fem::SolidMaterial;
    use softgrasp::mesh::{SolidShape, TetMesh3d};
    use softgrasp::pickup::contact::{FACTORIZATIONS, ITERATIONS, KRYLOV, SOLVES};
    use softgrasp::pickup::{PickupParams, pickup};
    use std::sync::atomic::Ordering::Relaxed;
    let run = |object: &str, mesh: &TetMesh3d, material: &SolidMaterial, p: &PickupParams| {
        for c in [&SOLVES, &FACTORIZATIONS, &ITERATIONS, &KRYLOV] {
            c.store(0, Relaxed);
        }
        let t = std::time::Instant::now();
        let r = pickup(mesh, material, p, None)?;
        let seconds = t.elapsed().as_secs_f64();
        anyhow::Ok(PickupBenchRow {
            object: object.into(),
            vertices: mesh.num_vertices(),
            success: r.success,
            reason: r.reason.clone(),
            seconds,
            states: r.states.len(),
            events: r.events.len(),
            stiffness_factorizations: 1,
            contact_solves: SOLVES.load(Relaxed),
            newton_iterations: ITERATIONS.load(Relaxed),
            newton_factorizations: FACTORIZATIONS.load(Relaxed),
            krylov_iterations: KRYLOV.load(Relaxed),
        })
    };
    let spinner = ProgressBar::new_spinner();
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner.set_message("jelly");
    // The jelly case of the README: fingers low on the frustum, R = 11 mm, μ_F = 1.
    let jelly = SolidShape::Frustum {
        bottom_radius: 0.031,
        top_radius: 0.025,
        height: 0.031,
    }
    .mesh(0.0055)?;
    let x = 0.031 - 0.006 * 0.011 / 0.031 - 0.0002;
    let mut p = PickupParams::new([Point3::new(-x, 0.0, 0.011), Point3::new(x, 0.0, 0.011)], 0.011);
    p.mu_finger = 1.0;
    p.mu_table = 0.5;
    p.step = 5e-4;
    p.max_depth = 0.015;
    p.lift = 0.025;
    let mut rows = vec![run("jelly", &jelly, &SolidMaterial::jelly(), &p)?];
    if large > 0 {
        spinner.set_message(format!("sphere of ~{large} vertices"));
        // 7,815 vertices at 5.48 mm; the count grows as size⁻³.
        let size = 0.00548 * (7815.0 / large as f64).cbrt();
        let sphere = SolidShape::Sphere { radius: 0.05 }.mesh(size)?;
        // The README's sphere case: R = 20 mm fingertips on the equator.
        let mut p = PickupParams::new(
            [Point3::new(-0.05, 0.0, 0.05), Point3::new(0.05, 0.0, 0.05)],
            0.02,
        );
        p.step = 5e-4;
        p.lift = 0.01;
        rows.push(run("sphere", &sphere, &SolidMaterial::sphere(), &p)?);
    }
    if let Some(dir) = corpus {
        for c in corpus_cases(dir)? {
            spinner.set_message(c.name.clone());
            rows.push(run(&c.name, &c.mesh, &c.material, &c.params)?);
        }
    }
    spinner.finish_and_clear();
    if json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    for r in &rows {
        outln!(
            "{} ({} vertices): {} in {:.3} s; {} states, {} events; K factorised {}×, {} contact solves, {} Newton iterations, {} dense LUs, {} Krylov iterations{}",
            r.object,
            r.vertices,
            if r.success { "lifted" } else { "not lifted" },
            r.seconds,
            r.states,
            r.events,
            r.stiffness_factorizations,
            r.contact_solves,
            r.newton_iterations,
            r.newton_factorizations,
            r.krylov_iterations,
            if r.reason.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.reason)
            }
        );
    }
    Ok(())
}
