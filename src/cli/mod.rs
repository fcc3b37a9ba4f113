//! The `softgrasp` command line. Every subcommand only calls the headless core; errors reach
//! the user as one line through `anyhow` (see `main.rs`).

/// `println!` for command output: a closed pipe (`softgrasp … | head`) ends the program
/// quietly instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::emit(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// Writes command output to stdout; exits with status 0 if the reader has gone away.
pub(crate) fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

mod area_cmd;
mod bem_cmd;
mod bench_cmd;
mod calib_cmd;
mod grasp_cmd;
mod info;
mod mesh_cmd;
mod pickup_cmd;
mod plan_cmd;
mod solid_cmd;

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// softgrasp: displacement-based grasping of deformable objects with two fingers.
#[derive(Debug, Parser)]
#[command(name = "softgrasp", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the workbench (the default when no subcommand is given).
    Gui {
        /// A scene (.json), mesh or outline file to open instead of the built-in default scene.
        mesh: Option<PathBuf>,
    },
    /// Generate a mesh from a shape or an outline file, or convert a mesh file; writes MSH or VTK.
    Mesh(mesh_cmd::MeshArgs),
    /// Print statistics of a mesh (or of an outline after meshing it).
    Info(info::InfoArgs),
    /// Squeeze an object between two fingers and test the placement (ρ-squeeze grasp, Ch. 4).
    Squeeze(grasp_cmd::SqueezeArgs),
    /// Squeeze with round fingertips and area contact, tracking contact events (Ch. 5).
    SqueezeArea(area_cmd::AreaArgs),
    /// Map the graspable finger placements over one boundary loop (Figs. 4.8, 4.9).
    GraspMap(grasp_cmd::GraspMapArgs),
    /// Solve one squeeze in the finger set-up (3.30) by boundary elements and by FEM; compare.
    BemCheck(bem_cmd::BemCheckArgs),
    /// Plan finger paths that lift a ring off a table with minimum finger work (Ch. 8).
    Plan(plan_cmd::PlanArgs),
    /// The sag of a solid under its own weight on its base (3D, g = 9.81 m/s² along −z).
    Gravity(solid_cmd::GravityArgs),
    /// Restore the gravity-free shape of a solid observed under gravity (Ch. 7).
    Restore(solid_cmd::RestoreArgs),
    /// Pick a solid off the table with two round fingertips: rest, squeeze, liftability, lift
    /// (Ch. 6, Algorithm 2).
    Pickup(pickup_cmd::PickupArgs),
    /// Least-squares similarity between two matched point sets, p ≈ s R q + t (Appendix A).
    Match(calib_cmd::MatchArgs),
    /// Young's modulus and Poisson's ratio from pressed cuboids (Appendix B).
    Calibrate(calib_cmd::CalibrateArgs),
    /// Fit ν (and E from a measured force) to a measured deformed outline of a squeeze.
    FitMaterial(calib_cmd::FitMaterialArgs),
    /// Run a benchmark and print measured figures.
    Bench(bench_cmd::BenchArgs),
    /// Render the workbench headless (e.g. under Xvfb) into a PNG; refuses blank images.
    #[cfg(feature = "gui")]
    Screenshot {
        /// A scene (.json), mesh or outline file (default: the built-in scene).
        mesh: Option<PathBuf>,
        /// Output PNG file.
        #[arg(short, long)]
        output: PathBuf,
    },
}

/// Parses `args` and runs the command.
pub fn run<I, T>(args: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match cli.command {
        None => run_gui(None),
        Some(Command::Gui { mesh }) => run_gui(mesh),
        Some(Command::Mesh(a)) => mesh_cmd::run(&a),
        Some(Command::Info(a)) => info::run(&a),
        Some(Command::Squeeze(a)) => grasp_cmd::squeeze(&a),
        Some(Command::GraspMap(a)) => grasp_cmd::grasp_map(&a),
        Some(Command::SqueezeArea(a)) => area_cmd::run(&a),
        Some(Command::Plan(a)) => plan_cmd::run(&a),
        Some(Command::BemCheck(a)) => bem_cmd::run(&a),
        Some(Command::Gravity(a)) => solid_cmd::gravity(&a),
        Some(Command::Restore(a)) => solid_cmd::restore(&a),
        Some(Command::Pickup(a)) => pickup_cmd::pickup(&a),
        Some(Command::Match(a)) => calib_cmd::match_points(&a),
        Some(Command::Calibrate(a)) => calib_cmd::calibrate(&a),
        Some(Command::FitMaterial(a)) => calib_cmd::fit_material(&a),
        Some(Command::Bench(a)) => bench_cmd::run(&a),
        #[cfg(feature = "gui")]
        Some(Command::Screenshot { mesh, output }) => {
            let p = softgrasp::app::run_screenshot(mesh, output)?;
            outln!("wrote {}", p.display());
            Ok(())
        }
    }
}

#[cfg(feature = "gui")]
fn run_gui(mesh: Option<PathBuf>) -> anyhow::Result<()> {
    softgrasp::app::run(mesh)
}

#[cfg(not(feature = "gui"))]
fn run_gui(_mesh: Option<PathBuf>) -> anyhow::Result<()> {
    anyhow::bail!("this softgrasp was built without the `gui` feature; run a subcommand (see --help)")
}
