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
mod bench;
mod calib_cmd;
mod grasp_cmd;
mod info;
mod mesh_cmd;
mod object;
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
        #[command(flatten)]
        place: object::PlaceArgs,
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
    Bench(bench::BenchArgs),
    /// Render the workbench headless (e.g. under Xvfb) into a PNG; refuses blank images.
    /// With --compare, a snapshot test against a reference PNG.
    #[cfg(feature = "gui")]
    Screenshot(ScreenshotArgs),
    /// Render the scene's animation headless (squeeze 0 → ρ, area-contact states, or the
    /// planned path) into an animated GIF or a directory of PNG frames.
    #[cfg(feature = "gui")]
    Animate(AnimateArgs),
}

#[cfg(feature = "gui")]
#[derive(Debug, clap::Args)]
pub struct ScreenshotArgs {
    /// A scene (.json), mesh or outline file (default: the built-in scene).
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub place: object::PlaceArgs,
    /// Output PNG file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Reference PNG: print the fraction of pixels that differ from it and fail beyond the
    /// tolerance.
    #[arg(long, value_name = "REF.png")]
    pub compare: Option<PathBuf>,
    /// Largest accepted fraction of changed pixels (with --compare).
    #[arg(long, default_value_t = softgrasp::app::DEFAULT_SNAPSHOT_TOLERANCE)]
    pub tolerance: f64,
    /// A pixel counts as changed when one of its channels differs by more than this (0–255).
    #[arg(long, default_value_t = softgrasp::report::raster::DEFAULT_PIXEL_THRESHOLD)]
    pub threshold: u8,
}

#[cfg(feature = "gui")]
#[derive(Debug, clap::Args)]
pub struct AnimateArgs {
    /// A scene (.json), mesh or outline file (default: the built-in scene).
    pub mesh: Option<PathBuf>,
    #[command(flatten)]
    pub place: object::PlaceArgs,
    /// Output: FILE.gif, or a directory for frame_0000.png, frame_0001.png, …
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of frames (frame i shows t = i / (N − 1)).
    #[arg(long, default_value_t = 40)]
    pub frames: u32,
    /// Frames per second of the GIF.
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// Shrink every frame by this integer factor (2 halves the window's size).
    #[arg(long, default_value_t = 1)]
    pub downscale: u32,
    /// Also turn the camera this many times around the object.
    #[arg(long, value_name = "TURNS")]
    pub orbit: Option<f32>,
}

/// Parses `args` and runs the command.
pub fn run<I, T>(args: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match cli.command {
        None => run_gui(None, &object::PlaceArgs::default()),
        Some(Command::Gui { mesh, place }) => run_gui(mesh, &place),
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
        Some(Command::Bench(a)) => bench::run(&a),
        #[cfg(feature = "gui")]
        Some(Command::Screenshot(a)) => screenshot(a),
        #[cfg(feature = "gui")]
        Some(Command::Animate(a)) => animate(a),
    }
}

#[cfg(feature = "gui")]
fn screenshot(a: ScreenshotArgs) -> anyhow::Result<()> {
    use softgrasp::app::SnapshotCheck;
    if !(a.tolerance.is_finite() && a.tolerance >= 0.0) {
        anyhow::bail!("invalid --tolerance {} (a fraction of pixels, ≥ 0)", a.tolerance);
    }
    if let Some(r) = &a.compare
        && !r.is_file()
    {
        anyhow::bail!("reference image {} not found", r.display());
    }
    let p = softgrasp::app::run_screenshot(&a.place.launch(a.mesh.clone()), a.output)?;
    outln!("wrote {}", p.display());
    let Some(reference) = a.compare else {
        return Ok(());
    };
    let check = SnapshotCheck {
        reference,
        tolerance: a.tolerance,
        threshold: a.threshold,
    };
    let d = softgrasp::app::compare_snapshot(&p, &check)?;
    let bbox = d.bbox.map_or("none".to_string(), |[x0, y0, x1, y1]| {
        format!("x {x0}..{x1}, y {y0}..{y1}")
    });
    outln!(
        "changed pixels {} of {} = {:.6} (tolerance {}, threshold {}, max channel difference {}, box {bbox}) against {}",
        d.changed,
        d.total,
        d.fraction,
        check.tolerance,
        check.threshold,
        d.max_delta,
        check.reference.display()
    );
    if d.fraction > check.tolerance {
        anyhow::bail!(
            "snapshot differs from {}: {:.6} of the pixels changed, tolerance {}",
            check.reference.display(),
            d.fraction,
            check.tolerance
        );
    }
    Ok(())
}

#[cfg(feature = "gui")]
fn animate(a: AnimateArgs) -> anyhow::Result<()> {
    use softgrasp::app::record::{RecordOutput, RecordSettings, Track};
    let output = RecordOutput::from_path(&a.output).map_err(anyhow::Error::msg)?;
    let mut tracks = Vec::new();
    if let Some(turns) = a.orbit {
        if !turns.is_finite() {
            anyhow::bail!("invalid --orbit {turns}");
        }
        tracks.push(Track::Orbit { turns });
    }
    // run_animation puts the scene's own track (squeeze or planned path) first.
    let settings = RecordSettings {
        tracks,
        frames: a.frames,
        fps: a.fps,
        downscale: a.downscale,
        output,
    };
    let p = softgrasp::app::run_animation(&a.place.launch(a.mesh.clone()), settings)?;
    outln!("wrote {} ({} frames at {} fps)", p.display(), a.frames, a.fps);
    Ok(())
}

#[cfg(feature = "gui")]
fn run_gui(mesh: Option<PathBuf>, place: &object::PlaceArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        place.min_size.is_none(),
        "--min-size applies to the commands that mesh a surface (mesh, info, gravity, …); the workbench sizes the mesh itself"
    );
    softgrasp::app::run(&place.launch(mesh))
}

#[cfg(not(feature = "gui"))]
fn run_gui(_mesh: Option<PathBuf>, _place: &object::PlaceArgs) -> anyhow::Result<()> {
    anyhow::bail!("this softgrasp was built without the `gui` feature; run a subcommand (see --help)")
}
