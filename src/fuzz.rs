//! Mutation fuzzing of every loader and parser (issue 17): real files (made by Gmsh and
//! meshio, `tests/data/fuzz/make_seeds.py`, the outlines of `tests/data/outlines` and the
//! workbench scenes of `assets/scenes`) are mutated — bytes flipped, numbers replaced by NaN,
//! infinities, huge, negative or off-by-one values, lines dropped, duplicated or swapped,
//! binary words overwritten, truncated — and fed to the loader.
//!
//! Each case ends in one of five ways:
//! - **accepted**: the loader returned a value, which then passed validation again (a mesh
//!   rebuilt by its checking constructor, finite coordinates, an outline that meshes);
//! - **clean error**: the loader returned an error;
//! - **invalid**: the loader accepted input whose result fails validation (a bug: a silently
//!   wrong load);
//! - **panic** (a bug: bad input must give an error), caught by `catch_unwind`;
//! - **hang** (a bug: work must be bounded), the case over its time limit.
//!
//! [`check`] runs one case; [`fuzz_format`] runs many, each on a worker thread under a time
//! limit, for `softgrasp bench fuzz` and the in-test suite (`tests/fuzz.rs`).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::io::{AnyMeshSource, Format, MeshSource, SolidSource};
use crate::mesh::{ClosedSurface, MeshOptions, Outline, TetMesh3d, TriMesh2d, mesh_outline};

/// A fuzzed input format and the real files its cases are mutated from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FuzzFormat {
    /// Short name (`msh22`, `stl`, …), the key of `softgrasp bench fuzz --json`.
    pub name: &'static str,
    /// What is read.
    pub what: &'static str,
    kind: Kind,
    seeds: &'static [&'static [u8]],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// One buffer through [`crate::io::parse_any`] with this format.
    Any(Format),
    /// A TetGen pair: `.node` text, a NUL byte, `.ele` text (the seeds are the two files).
    Tetgen,
    /// Scene JSON.
    Scene,
    /// A CSV point set.
    Points,
}

macro_rules! seed {
    ($path:literal) => {
        include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/", $path)).as_slice()
    };
}

/// Every fuzzed format, with its seed files.
pub const FORMATS: &[FuzzFormat] = &[
    FuzzFormat {
        name: "msh22",
        what: "Gmsh MSH 2.2 ASCII (tetrahedra, planar triangles)",
        kind: Kind::Any(Format::Msh),
        seeds: &[
            seed!("tests/data/fuzz/box_tet_msh22.msh"),
            seed!("tests/data/fuzz/plate_tri_msh22.msh"),
            seed!("tests/data/square_gmsh22.msh"),
        ],
    },
    FuzzFormat {
        name: "msh22_binary",
        what: "Gmsh MSH 2.2 binary (tetrahedra; refused as unsupported, cleanly)",
        kind: Kind::Any(Format::Msh),
        seeds: &[seed!("tests/data/fuzz/box_tet_msh22_binary.msh")],
    },
    FuzzFormat {
        name: "msh41",
        what: "Gmsh MSH 4.1 ASCII (tetrahedra, planar triangles, a closed surface)",
        kind: Kind::Any(Format::Msh),
        seeds: &[
            seed!("tests/data/fuzz/box_tet_msh41.msh"),
            seed!("tests/data/fuzz/plate_tri_msh41.msh"),
            seed!("tests/data/fuzz/ball_surface.msh"),
        ],
    },
    FuzzFormat {
        name: "msh41_binary",
        what: "Gmsh MSH 4.1 binary (tetrahedra, planar triangles)",
        kind: Kind::Any(Format::Msh),
        seeds: &[
            seed!("tests/data/fuzz/box_tet_msh41_binary.msh"),
            seed!("tests/data/fuzz/plate_tri_msh41_binary.msh"),
        ],
    },
    FuzzFormat {
        name: "obj",
        what: "Wavefront OBJ (a closed surface)",
        kind: Kind::Any(Format::Obj),
        seeds: &[seed!("tests/data/fuzz/ball.obj")],
    },
    FuzzFormat {
        name: "stl",
        what: "STL ASCII and binary (a closed surface)",
        kind: Kind::Any(Format::Stl),
        seeds: &[
            seed!("tests/data/fuzz/ball_ascii.stl"),
            seed!("tests/data/fuzz/ball_binary.stl"),
        ],
    },
    FuzzFormat {
        name: "ply",
        what: "PLY ASCII and binary (a closed surface)",
        kind: Kind::Any(Format::Ply),
        seeds: &[
            seed!("tests/data/fuzz/ball_ascii.ply"),
            seed!("tests/data/fuzz/ball_binary.ply"),
        ],
    },
    FuzzFormat {
        name: "medit",
        what: "MEDIT .mesh (tetrahedra)",
        kind: Kind::Any(Format::Medit),
        seeds: &[seed!("tests/data/fuzz/box_tet.mesh")],
    },
    FuzzFormat {
        name: "tetgen",
        what: "TetGen .node + .ele (tetrahedra)",
        kind: Kind::Tetgen,
        seeds: &[
            seed!("tests/data/fuzz/box_tet.node"),
            seed!("tests/data/fuzz/box_tet.ele"),
        ],
    },
    FuzzFormat {
        name: "svg",
        what: "SVG outlines (paths, arcs, shapes, transforms), meshed",
        kind: Kind::Any(Format::Svg),
        seeds: &[
            seed!("tests/data/outlines/plate_with_holes.svg"),
            seed!("tests/data/outlines/pad_bezier.svg"),
            seed!("tests/data/outlines/square_with_hole.svg"),
        ],
    },
    FuzzFormat {
        name: "polyline",
        what: "polyline outlines (.xy, .csv), meshed",
        kind: Kind::Any(Format::Polyline),
        seeds: &[
            seed!("tests/data/outlines/ring.xy"),
            seed!("tests/data/outlines/bracket.csv"),
        ],
    },
    FuzzFormat {
        name: "scene",
        what: "workbench scene JSON",
        kind: Kind::Scene,
        seeds: &[
            seed!("assets/scenes/area_contact.json"),
            seed!("assets/scenes/planning_solid.json"),
            seed!("assets/scenes/bem_engine.json"),
        ],
    },
    FuzzFormat {
        name: "points",
        what: "CSV point sets (calibration)",
        kind: Kind::Points,
        seeds: &[seed!("tests/data/fuzz/cap_points.csv")],
    },
];

/// The format called `name`.
pub fn format(name: &str) -> Option<&'static FuzzFormat> {
    FORMATS.iter().find(|f| f.name == name)
}

impl FuzzFormat {
    /// Number of seed inputs (a TetGen pair is one).
    pub fn num_seeds(&self) -> usize {
        match self.kind {
            Kind::Tetgen => 1,
            _ => self.seeds.len(),
        }
    }

    /// Seed input `i` (modulo the number of seeds) as one buffer.
    pub fn seed(&self, i: usize) -> Vec<u8> {
        match self.kind {
            Kind::Tetgen => {
                let mut v = self.seeds[0].to_vec();
                v.push(0);
                v.extend_from_slice(self.seeds[1]);
                v
            }
            _ => self.seeds[i % self.seeds.len()].to_vec(),
        }
    }

    /// Whether the seeds are binary files (mutations then also overwrite machine words).
    fn binary(&self, data: &[u8]) -> bool {
        data.iter().take(4096).any(|&b| b == 0 || b > 127) && self.kind != Kind::Tetgen
    }
}

/// How one case ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Loaded, and the result passed validation.
    Accepted,
    /// The loader returned an error (its message).
    CleanError(String),
    /// Loaded, but the result fails validation (what failed).
    Invalid(String),
}

/// Size used to mesh accepted outlines: their perimeter over this (coarser than the CLI's
/// default of 1/200, so that a case stays fast; the mesher runs all the same).
const OUTLINE_DIVISIONS: f64 = 40.0;

/// Runs the loader of `format` on `data` and validates what it accepted. Panics propagate
/// (callers catch them).
pub fn check(format: &FuzzFormat, data: &[u8]) -> Outcome {
    match load(format, data) {
        Ok(Ok(())) => Outcome::Accepted,
        Ok(Err(why)) => Outcome::Invalid(why),
        Err(e) => Outcome::CleanError(e),
    }
}

/// `Err` = a clean loader error, `Ok(Err)` = accepted but invalid.
fn load(format: &FuzzFormat, data: &[u8]) -> Result<Result<(), String>, String> {
    match format.kind {
        Kind::Any(f) => {
            let source = crate::io::parse_any(f, data).map_err(|e| e.to_string())?;
            if let AnyMeshSource::Solid(SolidSource::Soup { refused, .. }) = &source {
                // Not a closed surface: the error every use but graded meshing gives.
                return Err(refused.to_string());
            }
            Ok(validate_source(source))
        }
        Kind::Tetgen => {
            let text = std::str::from_utf8(data).map_err(|e| e.to_string())?;
            let (node, ele) = text.split_once('\0').unwrap_or((text, ""));
            let mesh = crate::io::parse_tetgen(node, ele).map_err(|e| e.to_string())?;
            Ok(validate_tets(&mesh))
        }
        Kind::Scene => {
            let text = std::str::from_utf8(data).map_err(|e| e.to_string())?;
            let scene =
                crate::scene::Scene::parse(text, Path::new("fuzz/scene.json")).map_err(|e| e.to_string())?;
            Ok(validate_scene(&scene))
        }
        Kind::Points => {
            let text = std::str::from_utf8(data).map_err(|e| e.to_string())?;
            let points = crate::io::parse_points(text).map_err(|e| e.to_string())?;
            Ok(match points {
                crate::io::PointSet::Planar(p) if p.iter().all(|p| p.iter().all(|x| x.is_finite())) => Ok(()),
                crate::io::PointSet::Spatial(p) if p.iter().all(|p| p.iter().all(|x| x.is_finite())) => {
                    Ok(())
                }
                _ => Err("a point set with a non-finite coordinate".into()),
            })
        }
    }
}

fn validate_source(source: AnyMeshSource) -> Result<(), String> {
    match source {
        AnyMeshSource::Planar(MeshSource::Mesh(m)) => validate_planar(&m),
        AnyMeshSource::Planar(MeshSource::Outline(o)) => validate_outline(&o),
        AnyMeshSource::Solid(SolidSource::Tets(m)) => validate_tets(&m),
        AnyMeshSource::Solid(SolidSource::Surface(s)) => validate_surface(&s),
        AnyMeshSource::Solid(SolidSource::Soup { refused, .. }) => Err(refused.to_string()),
    }
}

/// A planar mesh: finite, rebuilt by [`TriMesh2d::new`], positive area.
pub fn validate_planar(m: &TriMesh2d) -> Result<(), String> {
    if !m.vertices().iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
        return Err("a planar mesh with a non-finite vertex".into());
    }
    let again = TriMesh2d::new(m.vertices().to_vec(), m.triangles().to_vec())
        .map_err(|e| format!("the loaded planar mesh fails validation: {e}"))?;
    if again.loops().is_empty() {
        return Err("a planar mesh without a boundary".into());
    }
    Ok(())
}

/// A tetrahedral mesh: finite, rebuilt by [`TetMesh3d::new`].
pub fn validate_tets(m: &TetMesh3d) -> Result<(), String> {
    if !m.vertices().iter().all(|p| p.iter().all(|x| x.is_finite())) {
        return Err("a tet mesh with a non-finite vertex".into());
    }
    TetMesh3d::new(m.vertices().to_vec(), m.tets().to_vec())
        .map(|_| ())
        .map_err(|e| format!("the loaded tet mesh fails validation: {e}"))
}

/// A closed surface: finite, rebuilt by [`ClosedSurface::new`].
pub fn validate_surface(s: &ClosedSurface) -> Result<(), String> {
    if !s.vertices().iter().all(|p| p.iter().all(|x| x.is_finite())) {
        return Err("a surface with a non-finite vertex".into());
    }
    ClosedSurface::new(s.vertices(), s.triangles())
        .map(|_| ())
        .map_err(|e| format!("the loaded surface fails validation: {e}"))
}

/// An outline: rebuilt by [`Outline::new`], and it meshes (as `softgrasp info` would, at a
/// coarser size) into a valid mesh — or the mesher refuses it with an error.
pub fn validate_outline(o: &Outline) -> Result<(), String> {
    let again =
        Outline::new(o.loops().to_vec()).map_err(|e| format!("the loaded outline fails validation: {e}"))?;
    let size = again.perimeter() / OUTLINE_DIVISIONS;
    match mesh_outline(&again, &MeshOptions::with_size(size)) {
        Ok(m) => validate_planar(&m),
        // A clean refusal by the mesher (a budget, a degenerate hole) is not a bad load.
        Err(_) => Ok(()),
    }
}

fn validate_scene(s: &crate::scene::Scene) -> Result<(), String> {
    s.validate()
        .map_err(|e| format!("the loaded scene fails validation: {e}"))?;
    if let crate::scene::ObjectSource::Builtin(_) = &s.object {
        // The built-in object is meshed and the fingers checked against it; a clean error
        // (an unknown object, a finger off the boundary) is the loader's answer.
        let _ = s.resolve_mesh();
    }
    Ok(())
}

/// A small deterministic generator (SplitMix64): the mutations need no statistical quality,
/// only reproducibility from a seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (0 for n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

/// Replacements for a number in a text file.
const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e400",
    "1e-320",
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "3",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "2147483648",
    "99999999999",
    "",
    "1.5",
    "0x10",
];

/// Machine words for binary files: extreme integers and non-finite doubles.
const WORDS: &[u64] = &[
    0,
    1,
    u32::MAX as u64,
    i32::MAX as u64,
    u64::MAX,
    i64::MAX as u64,
    0x7FF8_0000_0000_0000, // NaN
    0x7FF0_0000_0000_0000, // +inf
    0xFFF0_0000_0000_0000, // -inf
    0x7FEF_FFFF_FFFF_FFFF, // f64::MAX
    0x0000_0000_0000_0001, // denormal
];

/// Byte spans of the numbers in `data` (runs starting with a digit, or a sign or dot followed
/// by one).
fn number_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    let is_num = |b: u8| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'+' | b'-');
    while i < data.len() {
        let b = data[i];
        let starts = b.is_ascii_digit()
            || (matches!(b, b'-' | b'+' | b'.') && data.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        let after_word = i > 0 && (data[i - 1].is_ascii_alphabetic() || data[i - 1] == b'_');
        if starts && !after_word {
            let start = i;
            i += 1;
            while i < data.len() && is_num(data[i]) {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

fn line_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in data.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < data.len() {
        out.push((start, data.len()));
    }
    out
}

/// Applies one to three random mutations to `data`.
pub fn mutate(data: &[u8], rng: &mut Rng, binary: bool) -> Vec<u8> {
    let mut d = data.to_vec();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        if d.is_empty() {
            break;
        }
        match rng.below(if binary { 10 } else { 9 }) {
            // Flip bits of a few bytes.
            0 => {
                for _ in 0..1 + rng.below(4) {
                    let i = rng.below(d.len());
                    d[i] ^= 1 << rng.below(8);
                }
            }
            // Replace a byte by a random one.
            1 => {
                let i = rng.below(d.len());
                d[i] = rng.next_u64() as u8;
            }
            // Replace a number by an extreme or off-by-one value (twice as likely: numbers
            // carry the counts, indices and coordinates).
            2 | 3 => {
                let spans = number_spans(&d);
                if spans.is_empty() {
                    continue;
                }
                let (a, b) = spans[rng.below(spans.len())];
                let old = std::str::from_utf8(&d[a..b]).unwrap_or("0").to_string();
                let new = match rng.below(4) {
                    0 => match old.parse::<i64>() {
                        Ok(v) => v
                            .saturating_add(if rng.below(2) == 0 { 1 } else { -1 })
                            .to_string(),
                        Err(_) => NUMBERS[rng.below(NUMBERS.len())].to_string(),
                    },
                    1 => format!("-{old}"),
                    2 => format!("{old}e6"),
                    _ => NUMBERS[rng.below(NUMBERS.len())].to_string(),
                };
                d.splice(a..b, new.into_bytes());
            }
            // Drop, duplicate or swap lines.
            4 => {
                let lines = line_spans(&d);
                let (a, b) = lines[rng.below(lines.len())];
                d.drain(a..b);
            }
            5 => {
                let lines = line_spans(&d);
                let (a, b) = lines[rng.below(lines.len())];
                let line = d[a..b].to_vec();
                let at = lines[rng.below(lines.len())].0;
                d.splice(at..at, line);
            }
            6 => {
                let lines = line_spans(&d);
                let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                let (first, second) = (lines[i.min(j)], lines[i.max(j)]);
                if first != second {
                    let mut out = d[..first.0].to_vec();
                    out.extend_from_slice(&d[second.0..second.1]);
                    out.extend_from_slice(&d[first.1..second.0]);
                    out.extend_from_slice(&d[first.0..first.1]);
                    out.extend_from_slice(&d[second.1..]);
                    d = out;
                }
            }
            // Truncate.
            7 => {
                let at = rng.below(d.len());
                d.truncate(at);
            }
            // Copy a chunk of the file elsewhere (repeated blocks, shifted sections).
            8 => {
                let a = rng.below(d.len());
                let len = 1 + rng.below(64.min(d.len() - a));
                let chunk = d[a..a + len].to_vec();
                let at = rng.below(d.len());
                d.splice(at..at, chunk);
            }
            // Overwrite a machine word (binary files).
            _ => {
                let w = WORDS[rng.below(WORDS.len())];
                let bytes = if rng.below(2) == 0 {
                    (w as u32).to_le_bytes().to_vec()
                } else {
                    w.to_le_bytes().to_vec()
                };
                if d.len() >= bytes.len() {
                    let at = rng.below(d.len() - bytes.len() + 1);
                    d[at..at + bytes.len()].copy_from_slice(&bytes);
                }
            }
        }
    }
    d
}

/// The mutated input of case `case` of `format` under `seed` (deterministic).
pub fn case_input(format: &FuzzFormat, seed: u64, case: u64) -> Vec<u8> {
    let mut rng = Rng::new(seed ^ case.wrapping_mul(0xA076_1D64_78BD_642F) ^ fnv(format.name));
    let base = format.seed(rng.below(format.num_seeds()));
    let binary = format.binary(&base);
    mutate(&base, &mut rng, binary)
}

fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// Counts of one format's run, as `softgrasp bench fuzz --json` prints them.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FuzzReport {
    pub format: &'static str,
    pub cases: u64,
    pub panics: u64,
    pub hangs: u64,
    pub clean_errors: u64,
    pub accepted: u64,
    /// Accepted inputs whose result failed validation.
    pub invalid: u64,
    /// Wall time of the run (s).
    pub seconds: f64,
    /// The slowest case (s).
    pub slowest_case: f64,
    /// Up to five failing cases (panic, hang or invalid): case number and what happened.
    pub failures: Vec<(u64, String)>,
}

/// Runs `cases` mutated inputs of `format` (case numbers `0..cases` under `seed`), each on a
/// worker thread with `time_limit`; a case over the limit counts as a hang and its worker is
/// abandoned (a new one takes over). Panics are caught; install a quiet panic hook first to
/// keep their messages off the terminal ([`quiet_panics`]).
pub fn fuzz_format(format: &'static FuzzFormat, cases: u64, seed: u64, time_limit: Duration) -> FuzzReport {
    type Job = (u64, Vec<u8>);
    type Done = (u64, Result<Outcome, String>, f64);
    let spawn = |done: mpsc::Sender<Done>| {
        let (tx, rx) = mpsc::channel::<Job>();
        std::thread::spawn(move || {
            for (case, data) in rx {
                let t = Instant::now();
                let r =
                    catch_unwind(AssertUnwindSafe(|| check(format, &data))).map_err(|p| panic_message(&*p));
                if done.send((case, r, t.elapsed().as_secs_f64())).is_err() {
                    break;
                }
            }
        });
        tx
    };
    let start = Instant::now();
    let mut report = FuzzReport {
        format: format.name,
        ..FuzzReport::default()
    };
    let (done_tx, done_rx) = mpsc::channel::<Done>();
    let mut worker = spawn(done_tx.clone());
    for case in 0..cases {
        let data = case_input(format, seed, case);
        if worker.send((case, data)).is_err() {
            worker = spawn(done_tx.clone());
            continue;
        }
        report.cases += 1;
        let note = |report: &mut FuzzReport, what: String| {
            if report.failures.len() < 5 {
                report.failures.push((case, what));
            }
        };
        // Answers of an abandoned worker (a case that hung and finished late) are skipped.
        let deadline = Instant::now() + time_limit;
        let answer = loop {
            match done_rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok((c, result, secs)) if c == case => break Some((result, secs)),
                Ok(_) => continue,
                Err(_) => break None,
            }
        };
        match answer {
            Some((result, secs)) => {
                report.slowest_case = report.slowest_case.max(secs);
                match result {
                    Ok(Outcome::Accepted) => report.accepted += 1,
                    Ok(Outcome::CleanError(_)) => report.clean_errors += 1,
                    Ok(Outcome::Invalid(why)) => {
                        report.invalid += 1;
                        note(&mut report, format!("invalid: {why}"));
                    }
                    Err(msg) => {
                        report.panics += 1;
                        note(&mut report, format!("panic: {msg}"));
                    }
                }
            }
            None => {
                report.hangs += 1;
                report.slowest_case = report.slowest_case.max(time_limit.as_secs_f64());
                note(&mut report, format!("hang: over {time_limit:?}"));
                // Abandon the busy worker (it stops once its case ends and it finds its job
                // channel closed) and go on with a new one.
                worker = spawn(done_tx.clone());
            }
        }
    }
    report.seconds = start.elapsed().as_secs_f64();
    report
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// Replaces the panic hook with one that prints nothing (fuzzing expects no panics, but
/// counts them instead of flooding the terminal); returns a guard that restores the default
/// hook when dropped.
pub fn quiet_panics() -> QuietPanics {
    std::panic::set_hook(Box::new(|_| {}));
    QuietPanics
}

/// Restores the default panic hook on drop (see [`quiet_panics`]).
#[derive(Debug)]
pub struct QuietPanics;

impl Drop for QuietPanics {
    fn drop(&mut self) {
        let _ = std::panic::take_hook();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_seed_loads_and_is_valid() {
        for f in FORMATS {
            for i in 0..f.num_seeds() {
                let out = check(f, &f.seed(i));
                if f.name == "msh22_binary" {
                    // Binary MSH 2.2 is refused (cleanly): its cases fuzz the refusal and, when
                    // a mutation clears the binary flag, the ASCII reader on binary data.
                    assert!(
                        matches!(&out, Outcome::CleanError(e) if e.contains("not supported")),
                        "{out:?}"
                    );
                } else {
                    assert_eq!(out, Outcome::Accepted, "{} seed {i}", f.name);
                }
            }
        }
    }

    #[test]
    fn mutations_are_deterministic_and_change_the_input() {
        let f = format("msh41").unwrap();
        assert_eq!(case_input(f, 7, 3), case_input(f, 7, 3));
        let changed = (0..50)
            .filter(|&c| case_input(f, 7, c) != f.seed(0) && case_input(f, 7, c) != f.seed(1))
            .count();
        assert!(changed > 40, "{changed}");
    }

    #[test]
    fn number_spans_find_signed_and_exponent_numbers() {
        let s = b"v 1.5 -2e-3 x3 +7\n";
        let spans: Vec<&[u8]> = number_spans(s).into_iter().map(|(a, b)| &s[a..b]).collect();
        assert_eq!(spans, vec![&b"1.5"[..], b"-2e-3", b"+7"]);
    }
}
