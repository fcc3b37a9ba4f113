//! Animations for teaching demos: the scene driven through time by [`Track`]s, rendered frame
//! by frame in the window and written as an animated GIF or numbered PNG frames — by
//! `softgrasp animate` (headless) and by the workbench's *Record* button (what is on screen).
//!
//! A track maps a time t ∈ [0, 1] to a state of the workbench (the squeeze depth, the
//! execution point of a planned path, the camera's yaw). New modes — the 3D workbench's
//! gravity sag with its exaggeration going 0 → 1, say — are new variants of [`Track`]; the
//! recorder only calls [`Track::apply`] and captures.

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};

use super::modes::{Mode, ModeJobs, ModeStates, ShowModeState};
use super::state::{Workbench, WorkbenchCommand};
use super::tasks::{BackgroundTask, flatten};
use super::view::OrbitCamera;
use crate::report::raster::{GifWriter, RgbImage};

/// One quantity an animation varies over t ∈ [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Track {
    /// The squeeze depth from 0 to ρ (point contacts), or through the recorded area-contact
    /// states (round tips).
    Squeeze,
    /// Execution along the planned path, 0 → 1 (the planning mode).
    PlanPath,
    /// The camera turned `turns` times around the object (yaw), from where it is.
    Orbit { turns: f32 },
    /// A solid's sag drawn growing from nothing to `exaggeration` × its true size.
    Sag { exaggeration: f64 },
    /// The active mode's recorded states in order (the pick-up's rest → squeeze → lift).
    ModeStates,
}

impl Track {
    /// The scene's own animation: the pick-up's states in the pick-up mode, a solid's sag, the
    /// planned path in the planning mode, else the squeeze.
    pub fn for_scene(bench: &Workbench) -> Vec<Track> {
        if Mode::of_scene(&bench.scene) == Mode::Pickup {
            vec![Track::ModeStates]
        } else if let Some(s) = bench.scene.solid.as_ref() {
            vec![Track::Sag {
                exaggeration: s.exaggeration,
            }]
        } else if bench.planning.is_some() {
            vec![Track::PlanPath]
        } else {
            vec![Track::Squeeze]
        }
    }

    /// Puts the workbench (and the camera) in the state of time `t`; `start` is the camera
    /// when the animation began. The active mode's state to show (for [`Track::ModeStates`])
    /// is returned: the mode shows it when it reads the message.
    pub fn apply(
        &self,
        t: f64,
        bench: &mut Workbench,
        orbit: &mut OrbitCamera,
        start: &OrbitCamera,
        states: &ModeStates,
    ) -> Option<ShowModeState> {
        let t = t.clamp(0.0, 1.0);
        match self {
            Track::Squeeze => bench.apply(&WorkbenchCommand::SetDepth(t)),
            Track::PlanPath => bench.apply(&WorkbenchCommand::SetPlanT(t)),
            Track::Orbit { turns } => {
                orbit.yaw = start.yaw + std::f32::consts::TAU * turns * t as f32;
            }
            // Exaggerations must be positive: frame 0 shows a millionth of the sag.
            Track::Sag { exaggeration } => {
                bench.apply(&WorkbenchCommand::SetExaggeration(exaggeration * t.max(1e-6)))
            }
            Track::ModeStates => {
                let n = states.count();
                return (n > 0).then(|| ShowModeState((t * (n - 1) as f64).round() as usize));
            }
        }
        None
    }
}

/// Where the frames go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordOutput {
    /// One animated GIF.
    Gif(PathBuf),
    /// `frame_0000.png`, `frame_0001.png`, … in a directory (created if missing).
    Frames(PathBuf),
}

impl RecordOutput {
    /// A `.gif` path is a GIF; anything else (an existing directory, a path ending in `/`, a
    /// name without extension) is a directory of PNG frames.
    pub fn from_path(path: &Path) -> Result<Self, String> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => Ok(Self::Gif(path.to_path_buf())),
            None => Ok(Self::Frames(path.to_path_buf())),
            _ if path.is_dir() => Ok(Self::Frames(path.to_path_buf())),
            Some(e) => Err(format!(
                "{}: write a .gif file or a directory of PNG frames, not .{e}",
                path.display()
            )),
        }
    }

    pub fn path(&self) -> &Path {
        match self {
            Self::Gif(p) | Self::Frames(p) => p,
        }
    }
}

/// What to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSettings {
    pub tracks: Vec<Track>,
    /// Number of frames (≥ 2): frame i shows t = i / (frames − 1).
    pub frames: u32,
    /// Playback rate of the GIF.
    pub fps: f64,
    /// Shrink each captured frame by this integer factor (1 = full window).
    pub downscale: u32,
    pub output: RecordOutput,
}

impl RecordSettings {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), String> {
        if self.frames < 2 {
            return Err(format!(
                "an animation needs at least 2 frames, not {}",
                self.frames
            ));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(format!("invalid frame rate {}", self.fps));
        }
        if self.downscale == 0 {
            return Err("the downscale factor must be at least 1".into());
        }
        Ok(())
    }
}

/// Frames rendered after a state change before it is captured. A state set in `Last` is
/// drawn by the next frame (meshes, gizmos and panels are rebuilt in its `Update` and
/// `PostUpdate`, the font atlas reaches the GPU in the same frame); one more is margin.
const SETTLE_FRAMES: u32 = 1;
/// Captures retried when the first frame comes out blank (early frames can).
const BLANK_RETRIES: u32 = 20;

enum SinkJob {
    Frame(RgbImage),
}

/// Writes frames on a background thread (GIF encoding takes a while per frame).
struct FrameSink {
    tx: Option<mpsc::Sender<SinkJob>>,
    task: BackgroundTask<Result<PathBuf, String>>,
}

impl FrameSink {
    fn start(output: RecordOutput, frames: u32, fps: f64) -> Self {
        let (tx, rx) = mpsc::channel::<SinkJob>();
        let task = BackgroundTask::spawn("writing the animation", move |p| {
            p.start(frames as usize);
            let mut gif: Option<GifWriter> = None;
            let mut n = 0usize;
            if let RecordOutput::Frames(dir) = &output {
                std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            }
            for job in rx {
                let SinkJob::Frame(img) = job;
                if p.is_cancelled() {
                    continue;
                }
                match &output {
                    RecordOutput::Gif(path) => {
                        if gif.is_none() {
                            gif = Some(
                                GifWriter::create(path, img.width(), img.height(), fps)
                                    .map_err(|e| e.to_string())?,
                            );
                        }
                        if let Some(w) = gif.as_mut() {
                            w.push(&img).map_err(|e| e.to_string())?;
                        }
                    }
                    RecordOutput::Frames(dir) => {
                        let path = dir.join(format!("frame_{n:04}.png"));
                        write_png(&path, &img)?;
                    }
                }
                n += 1;
                p.done.store(n, std::sync::atomic::Ordering::Relaxed);
            }
            if p.is_cancelled() {
                if let RecordOutput::Gif(path) = &output {
                    drop(gif);
                    let _ = std::fs::remove_file(path);
                }
                return Err("recording cancelled".into());
            }
            match gif {
                Some(w) => w.finish().map_err(|e| e.to_string()),
                None if n > 0 => Ok(output.path().to_path_buf()),
                None => Err("no frame was captured".into()),
            }
        });
        Self { tx: Some(tx), task }
    }

    fn send(&self, img: RgbImage) -> Result<(), String> {
        self.tx
            .as_ref()
            .ok_or_else(|| "the animation is already closed".to_string())?
            .send(SinkJob::Frame(img))
            .map_err(|_| "the animation writer stopped".to_string())
    }
}

/// Writes an RGB image as PNG (through Bevy's image conversion).
pub fn write_png(path: &Path, img: &RgbImage) -> Result<(), String> {
    use bevy::asset::RenderAssetUsages;
    use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat};
    let rgba: Vec<u8> = img
        .as_raw()
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let image = Image::new(
        Extent3d {
            width: img.width(),
            height: img.height(),
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        rgba,
        TextureFormat::Rgba8UnormSrgb,
        RenderAssetUsages::MAIN_WORLD,
    );
    let dynamic = image
        .try_into_dynamic()
        .map_err(|e| format!("cannot convert the frame: {e}"))?;
    dynamic
        .to_rgb8()
        .save(path)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// What the workbench looked like before the recording, restored afterwards.
#[derive(Debug, Clone, Copy)]
struct Restore {
    depth: f64,
    plan_t: Option<f64>,
    exaggeration: Option<f64>,
    /// The pick-up state shown.
    mode_shown: Option<usize>,
    orbit: OrbitCamera,
}

struct Job {
    settings: RecordSettings,
    frame: u32,
    posed: bool,
    settle: u32,
    in_flight: bool,
    blank_retries: u32,
    restore: Restore,
    sink: FrameSink,
}

/// The recorder: at most one recording at a time.
#[derive(Resource, Default)]
pub struct Recorder {
    job: Option<Job>,
    /// Frames already handed over, waiting for the writer to finish.
    finishing: Option<FrameSink>,
    /// The outcome of the last recording, for the UI: the file written, or why not.
    pub status: Option<Result<PathBuf, String>>,
    /// Quit the app when the recording ends (`softgrasp animate`).
    pub exit_when_done: bool,
    cancel_requested: bool,
}

impl Recorder {
    /// True while frames are being rendered or written.
    pub fn is_active(&self) -> bool {
        self.job.is_some() || self.finishing.is_some()
    }

    /// (frames captured, frames in all) of the running recording.
    pub fn progress(&self) -> Option<(u32, u32)> {
        if let Some(j) = &self.job {
            return Some((j.frame, j.settings.frames));
        }
        self.finishing.as_ref().map(|s| {
            let f = s.task.progress.fraction();
            let total = s.task.progress.total.load(std::sync::atomic::Ordering::Relaxed) as u32;
            ((f * f64::from(total)).round() as u32, total)
        })
    }

    /// Starts recording (refused while another one runs or with invalid settings).
    pub fn start(
        &mut self,
        settings: RecordSettings,
        bench: &Workbench,
        states: &ModeStates,
        orbit: &OrbitCamera,
    ) -> Result<(), String> {
        if self.is_active() {
            return Err("a recording is already running".into());
        }
        settings.validate()?;
        let sink = FrameSink::start(settings.output.clone(), settings.frames, settings.fps);
        self.status = None;
        self.job = Some(Job {
            restore: Restore {
                depth: bench.scene.depth,
                plan_t: bench.planning.as_ref().map(|p| p.settings.t),
                exaggeration: bench.scene.solid.as_ref().map(|s| s.exaggeration),
                mode_shown: states.shown(),
                orbit: *orbit,
            },
            settings,
            frame: 0,
            posed: false,
            settle: SETTLE_FRAMES,
            in_flight: false,
            blank_retries: 0,
            sink,
        });
        Ok(())
    }

    /// Stops the recording (at the next frame) and deletes a partial GIF.
    pub fn cancel(&mut self) {
        self.cancel_requested = true;
    }
}

fn restore(
    job: &Job,
    bench: &mut Workbench,
    orbit: &mut OrbitCamera,
    show: &mut MessageWriter<ShowModeState>,
) {
    bench.apply(&WorkbenchCommand::SetDepth(job.restore.depth));
    if let Some(t) = job.restore.plan_t {
        bench.apply(&WorkbenchCommand::SetPlanT(t));
    }
    if let Some(x) = job.restore.exaggeration {
        bench.apply(&WorkbenchCommand::SetExaggeration(x));
    }
    if let Some(i) = job.restore.mode_shown {
        show.write(ShowModeState(i));
    }
    *orbit = job.restore.orbit;
}

/// Poses the scene for the next frame, waits for it to be drawn, captures it.
#[allow(clippy::too_many_arguments)]
fn drive(
    mut commands: Commands,
    mut recorder: ResMut<Recorder>,
    mut bench: ResMut<Workbench>,
    mut orbit: ResMut<OrbitCamera>,
    mut exit: MessageWriter<AppExit>,
    (states, jobs, next_mode): (Res<ModeStates>, Res<ModeJobs>, Res<NextState<Mode>>),
    mut show: MessageWriter<ShowModeState>,
) {
    let rec = &mut *recorder;
    if std::mem::take(&mut rec.cancel_requested) {
        if let Some(mut job) = rec.job.take() {
            restore(&job, &mut bench, &mut orbit, &mut show);
            job.sink.task.cancel();
            job.sink.tx = None;
            rec.finishing = Some(job.sink);
        } else if let Some(s) = &rec.finishing {
            s.task.cancel();
        }
    }
    if let Some(sink) = rec.finishing.as_mut()
        && let Some(result) = sink.task.poll()
    {
        rec.finishing = None;
        // A capture error (set first) wins over the writer's "cancelled".
        if rec.status.is_none() {
            rec.status = Some(flatten(result).map_err(|e| e.to_string()));
        }
        if rec.exit_when_done {
            let failed = matches!(rec.status, Some(Err(_)));
            exit.write(if failed {
                AppExit::error()
            } else {
                AppExit::Success
            });
        }
        return;
    }
    let Some(job) = rec.job.as_mut() else {
        return;
    };
    if job.frame >= job.settings.frames {
        let mut job = rec.job.take().expect("the job is there");
        restore(&job, &mut bench, &mut orbit, &mut show);
        job.sink.tx = None;
        rec.finishing = Some(job.sink);
        return;
    }
    if !job.posed {
        bench.playing = false;
        if let Some(p) = bench.planning.as_mut() {
            p.playing = false;
        }
        let t = f64::from(job.frame) / f64::from(job.settings.frames - 1);
        let start = job.restore.orbit;
        for track in &job.settings.tracks {
            if let Some(s) = track.apply(t, &mut bench, &mut orbit, &start, &states) {
                show.write(s);
            }
        }
        job.posed = true;
        job.settle = SETTLE_FRAMES;
        return;
    }
    if job.in_flight || !super::idle::idle(&bench, &jobs, &next_mode) {
        return;
    }
    if job.settle > 0 {
        job.settle -= 1;
        return;
    }
    job.in_flight = true;
    commands.spawn(Screenshot::primary_window()).observe(on_frame);
}

fn on_frame(captured: On<ScreenshotCaptured>, mut recorder: ResMut<Recorder>) {
    let rec = &mut *recorder;
    let Some(job) = rec.job.as_mut() else {
        return;
    };
    job.in_flight = false;
    let result = super::capture::captured_rgb(&captured.image).and_then(|img| {
        if job.frame == 0 && super::capture::rgb_spread(img.as_raw()) < 2.0 {
            job.blank_retries += 1;
            job.settle = 2 * SETTLE_FRAMES;
            return if job.blank_retries > BLANK_RETRIES {
                Err(format!("every one of {} captures was blank", job.blank_retries))
            } else {
                Ok(false)
            };
        }
        job.sink.send(img.downscale(job.settings.downscale))?;
        Ok(true)
    });
    match result {
        Ok(true) => {
            job.frame += 1;
            job.posed = false;
        }
        Ok(false) => {}
        Err(e) => {
            rec.status = Some(Err(e));
            rec.cancel_requested = true;
        }
    }
}

/// The recorder's system (in `Last`).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct RecorderSystems;

/// Shows the recording's progress in the window title (the frames do not include it).
fn progress_in_title(
    recorder: Res<Recorder>,
    mut window: Single<&mut Window, With<bevy::window::PrimaryWindow>>,
    mut base: Local<Option<String>>,
) {
    if !recorder.is_changed() {
        return;
    }
    let base = base.get_or_insert_with(|| window.title.clone()).clone();
    let title = match recorder.progress() {
        Some((done, all)) => format!("{base} — recording frame {done} of {all}"),
        None => base,
    };
    if window.title != title {
        window.title = title;
    }
}

/// The recorder (needs the render plugins for captures).
pub fn plugin(app: &mut App) {
    app.init_resource::<Recorder>()
        .add_systems(Last, (drive.in_set(RecorderSystems), progress_in_title).chain());
}
