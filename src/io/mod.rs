//! Reading and writing meshes and outlines.
//!
//! | format | read | write |
//! |---|---|---|
//! | Gmsh MSH 4.1 ASCII (and 2.2 ASCII) | 3-node triangles; points and lines ignored | 4.1 |
//! | Wavefront OBJ (planar, z = const) | triangles and convex polygons (fanned) | – |
//! | SVG outlines (`path`, `polygon`, `polyline`, `rect`, `circle`, `ellipse`) | flattened, then meshed | – |
//! | plain polyline outline (`x y` per line, blank line between loops) | meshed | – |
//! | legacy VTK (unstructured grid, for ParaView) | – | with point fields |

mod msh;
mod obj;
mod polyline;
mod svg;
mod vtk;

use std::path::{Path, PathBuf};

pub use msh::{parse_msh, write_msh};
pub use obj::parse_obj;
pub use polyline::parse_polyline;
pub use svg::{SvgOptions, parse_svg};
pub use vtk::{VtkField, write_vtk};

use crate::mesh::{MeshError, MeshOptions, Outline, TriMesh2d, mesh_outline};

/// Errors of reading or writing files.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file extension names no format softgrasp reads or writes.
    #[error("{}: unknown file format (expected one of {expected})", path.display())]
    UnknownFormat { path: PathBuf, expected: &'static str },
    /// The text does not follow the format.
    #[error("{format} line {line}: {message}")]
    Parse {
        format: &'static str,
        line: usize,
        message: String,
    },
    /// A valid file uses a feature softgrasp does not support.
    #[error("{format}: {what} is not supported")]
    Unsupported { format: &'static str, what: String },
    /// A 3D file does not lie in a plane z = const.
    #[error(
        "{format}: the mesh is not planar (z ranges from {z_min} to {z_max}); softgrasp's 2D meshes lie in z = const"
    )]
    NotPlanar {
        format: &'static str,
        z_min: f64,
        z_max: f64,
    },
    /// The file contains no triangles (or no closed outline).
    #[error("{format}: the file contains {what}")]
    Nothing {
        format: &'static str,
        what: &'static str,
    },
    /// The data parsed but do not make a valid mesh or outline.
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

/// What a file holds: a mesh, or an outline that still has to be meshed.
#[derive(Debug, Clone)]
pub enum MeshSource {
    Mesh(TriMesh2d),
    Outline(Outline),
}

/// File formats by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Msh,
    Obj,
    Svg,
    Polyline,
    Vtk,
}

const READ_FORMATS: &str = ".msh, .obj, .svg, .xy/.txt/.outline/.csv (polyline)";

impl Format {
    /// The format of `path` by its extension.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "msh" => Format::Msh,
            "obj" => Format::Obj,
            "svg" => Format::Svg,
            "xy" | "txt" | "outline" | "csv" => Format::Polyline,
            "vtk" => Format::Vtk,
            _ => return None,
        })
    }
}

fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a mesh or outline file (format by extension).
pub fn read_file(path: &Path) -> Result<MeshSource, IoError> {
    let format = Format::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        expected: READ_FORMATS,
    })?;
    let text = read_text(path)?;
    Ok(match format {
        Format::Msh => MeshSource::Mesh(parse_msh(&text)?),
        Format::Obj => MeshSource::Mesh(parse_obj(&text)?),
        Format::Svg => MeshSource::Outline(parse_svg(&text, &SvgOptions::default())?),
        Format::Polyline => MeshSource::Outline(parse_polyline(&text)?),
        Format::Vtk => {
            return Err(IoError::UnknownFormat {
                path: path.to_path_buf(),
                expected: READ_FORMATS,
            });
        }
    })
}

/// The element size used for an outline when none is given: 1/200 of its perimeter.
pub fn default_outline_size(outline: &Outline) -> f64 {
    outline.perimeter() / 200.0
}

/// Reads a mesh file, or reads an outline and meshes it with `opts` (default: a size of
/// 1/200 of the perimeter).
pub fn load_mesh(path: &Path, opts: Option<&MeshOptions>) -> Result<TriMesh2d, IoError> {
    match read_file(path)? {
        MeshSource::Mesh(m) => Ok(m),
        MeshSource::Outline(o) => {
            let opts = opts
                .copied()
                .unwrap_or_else(|| MeshOptions::with_size(default_outline_size(&o)));
            Ok(mesh_outline(&o, &opts)?)
        }
    }
}

/// Writes a mesh in the format named by the extension (`.msh` or `.vtk`).
pub fn write_mesh(path: &Path, mesh: &TriMesh2d) -> Result<(), IoError> {
    let text = match Format::from_path(path) {
        Some(Format::Msh) => write_msh(mesh),
        Some(Format::Vtk) => write_vtk(mesh, &[]),
        _ => {
            return Err(IoError::UnknownFormat {
                path: path.to_path_buf(),
                expected: ".msh or .vtk",
            });
        }
    };
    std::fs::write(path, text).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A cursor over the non-empty lines of a text, remembering line numbers for errors.
pub(crate) struct Lines<'a> {
    lines: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    pub(crate) format: &'static str,
    pub(crate) last: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(text: &'a str, format: &'static str) -> Self {
        Self {
            lines: text.lines().enumerate().peekable(),
            format,
            last: 0,
        }
    }

    /// The next non-blank line, trimmed.
    pub(crate) fn next_line(&mut self) -> Option<&'a str> {
        for (i, l) in self.lines.by_ref() {
            let t = l.trim();
            if !t.is_empty() {
                self.last = i + 1;
                return Some(t);
            }
        }
        None
    }

    pub(crate) fn expect_line(&mut self, what: &str) -> Result<&'a str, IoError> {
        self.next_line()
            .ok_or_else(|| self.err(format!("unexpected end of file, expected {what}")))
    }

    pub(crate) fn err(&self, message: String) -> IoError {
        IoError::Parse {
            format: self.format,
            line: self.last,
            message,
        }
    }

    /// Parses every whitespace-separated token of `line` as `T`.
    pub(crate) fn numbers<T: std::str::FromStr>(&self, line: &str, what: &str) -> Result<Vec<T>, IoError> {
        line.split_whitespace()
            .map(|t| {
                t.parse::<T>()
                    .map_err(|_| self.err(format!("cannot read {what} from {t:?}")))
            })
            .collect()
    }
}
