//! `softgrasp bench …`: measured figures, printed (never asserted). One file per bench.

mod bem;
mod fem2d;
mod fem3d;
mod frame;
mod fuzz;
mod map;
mod mesh;
mod pickup;
mod plan;
mod restore;

use clap::{Args, Subcommand};
use softgrasp::grasp::EngineKind;
use softgrasp::solve::ComplianceMethod;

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

pub fn run(a: &BenchArgs) -> anyhow::Result<()> {
    match &a.which {
        BenchKind::Mesh {
            corpus,
            mesher,
            only,
            reps,
            json,
        } => mesh::mesh_bench(corpus, *mesher, only, *reps, *json),
        BenchKind::Fuzz {
            cases,
            formats,
            seed,
            time_limit,
            save_failures,
            json,
        } => fuzz::fuzz_bench(
            *cases,
            formats,
            *seed,
            *time_limit,
            save_failures.as_deref(),
            *json,
        ),
        BenchKind::Fem { sizes, reps, json } => fem2d::fem2d_bench(sizes, *reps, *json),
        BenchKind::Fem3d {
            sizes,
            mesh,
            reps,
            json,
        } => fem3d::fem3d_bench(sizes, mesh.as_deref(), *reps, *json),
        BenchKind::Restore { large, plot, json } => restore::restore_bench(*large, plot.as_deref(), *json),
        BenchKind::Pickup { large, corpus, json } => pickup::pickup_bench(*large, corpus.as_deref(), *json),
        BenchKind::FingerMove {
            vertices,
            engine,
            json,
        } => frame::finger_move(*vertices, *engine, *json),
        #[cfg(feature = "gui")]
        BenchKind::View { cells, frames, json } => frame::view_bench(*cells, *frames, *json),
        BenchKind::Bem { sizes, json } => bem::bem_bench(sizes, *json),
        BenchKind::Plan {
            seeds,
            iterations,
            json,
        } => plan::plan_bench(*seeds, *iterations, *json),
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
        } => map::grasp_map_bench(
            mesh.as_deref(),
            sizes,
            *rho,
            *mu,
            *reps,
            *method,
            *budget_mib,
            *refusal_budget_mib,
            *json,
        ),
    }
}
