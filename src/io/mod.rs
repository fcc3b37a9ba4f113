//! Reading and writing meshes and outlines.
//!
//! | format | read | write |
//! |---|---|---|
//! | Gmsh MSH 4.1 (ASCII, binary) and 2.2 (ASCII) | 3-node triangles (2D, or a closed surface in space) or 4-node tetrahedra; points and lines ignored | 4.1 ASCII (2D and 3D) |
//! | Wavefront OBJ | planar (z = const): a 2D mesh; otherwise a closed surface; polygons fanned | – |
//! | STL (ASCII, binary), PLY (ASCII, binary) | closed surface, meshed in 3D | – |
//! | MEDIT `.mesh` (ASCII) | 4-node tetrahedra | – |
//! | TetGen `.node` + `.ele` | 4-node tetrahedra | – |
//! | SVG outlines (`path`, `polygon`, `polyline`, `rect`, `circle`, `ellipse`) | flattened, then meshed | – |
//! | plain polyline outline (`x y` per line, blank line between loops) | meshed | – |
//! | legacy VTK (unstructured grid, for ParaView) | – | 2D, with point fields |
//! | VTK XML UnstructuredGrid `.vtu` (ParaView) | – | tetrahedra, with point and cell fields |
//! | measured points (CSV `x,y` or `x,y,z` per line) and numeric tables | [`read_points`], [`parse_table`] | – |
//!
//! [`load_any`] decides the dimension from the data: tetrahedra, or a triangle surface that
//! is not planar, make a [`TetMesh3d`]; planar triangles and outlines a [`TriMesh2d`].

mod medit;
mod msh;
mod obj;
mod object;
mod points;
mod polyline;
mod surface;
mod svg;
mod tetgen;
mod vtk;
mod vtu;

use std::path::{Path, PathBuf};

pub use medit::parse_medit;
pub use msh::{parse_msh, parse_tet_msh, write_msh, write_tet_msh};
pub use obj::{parse_obj, parse_obj_surface};
pub use object::{PlacedSolid, SolidOptions, load_solid, place_solid};
pub use points::{PointSet, Table, parse_points, parse_table, read_points};
pub use polyline::parse_polyline;
pub use surface::{Surface, read_ply_surface, read_stl_surface};
pub use svg::{SvgOptions, parse_svg};
pub use tetgen::parse_tetgen;
pub use vtk::{VtkField, write_vtk};
pub use vtu::{VtuField, write_vtu};

use crate::mesh::{
    ClosedSurface, MeshError, MeshOptions, Outline, TetMesh3d, TetMeshError, TriMesh2d, TriangleSoup,
    mesh_outline,
};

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
    /// The data parsed but do not make a valid tetrahedral mesh or closed surface.
    #[error(transparent)]
    TetMesh(#[from] TetMeshError),
    /// A surface that is not one closed manifold, asked to be meshed by a mesher that needs
    /// one; the graded mesher takes its repaired triangles.
    #[error(
        "{refused}; repaired ({defects}) it meshes with the graded mesher (--mesher graded; in the workbench: Mesh it graded)"
    )]
    NeedsRepair {
        refused: TetMeshError,
        defects: crate::mesh::SurfaceDefects,
    },
    /// The solid cannot be put on the table.
    #[error(transparent)]
    Placement(#[from] crate::mesh::placement::PlacementError),
    /// Cancelled through the progress handle.
    #[error("cancelled")]
    Cancelled,
}

impl IoError {
    /// True when the graded mesher would mesh what this error refused: a surface the uniform
    /// lattice is too coarse for ([`TetMeshError::SizeTooCoarse`]) or one that needs repair
    /// ([`IoError::NeedsRepair`]). The workbench offers "Mesh it graded" on these.
    pub fn graded_mesher_would_help(&self) -> bool {
        matches!(
            self,
            IoError::NeedsRepair { .. } | IoError::TetMesh(TetMeshError::SizeTooCoarse { .. })
        )
    }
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
    Stl,
    Ply,
    /// MEDIT `.mesh`.
    Medit,
    /// TetGen `.node` (with its `.ele` beside it).
    TetgenNode,
    /// TetGen `.ele` (with its `.node` beside it).
    TetgenEle,
    Vtu,
}

const READ_FORMATS: &str = ".msh, .obj, .svg, .xy/.txt/.outline/.csv (polyline)";
const READ_FORMATS_ANY: &str =
    ".msh, .obj, .stl, .ply, .mesh, .node/.ele, .svg, .xy/.txt/.outline/.csv (polyline)";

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
            "stl" => Format::Stl,
            "ply" => Format::Ply,
            "mesh" => Format::Medit,
            "node" => Format::TetgenNode,
            "ele" => Format::TetgenEle,
            "vtu" => Format::Vtu,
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

fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a 2D mesh or outline file (format by extension).
pub fn read_file(path: &Path) -> Result<MeshSource, IoError> {
    let format = Format::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        expected: READ_FORMATS,
    })?;
    Ok(match format {
        Format::Msh => MeshSource::Mesh(msh::read_raw(&read_bytes(path)?, true)?.into_planar()?),
        Format::Obj => MeshSource::Mesh(parse_obj(&read_text(path)?)?),
        Format::Svg => MeshSource::Outline(parse_svg(&read_text(path)?, &SvgOptions::default())?),
        Format::Polyline => MeshSource::Outline(parse_polyline(&read_text(path)?)?),
        _ => {
            return Err(IoError::UnknownFormat {
                path: path.to_path_buf(),
                expected: READ_FORMATS,
            });
        }
    })
}

/// A mesh of either dimension, as [`load_any`] reads it.
#[derive(Debug, Clone)]
pub enum AnyMesh {
    /// A planar triangle mesh (2D objects, Chapters 3–5, 8).
    Planar(TriMesh2d),
    /// A tetrahedral mesh of a solid (Chapters 6–7).
    Solid(TetMesh3d),
}

impl AnyMesh {
    /// 2 for a planar mesh, 3 for a solid.
    pub fn dimension(&self) -> usize {
        match self {
            AnyMesh::Planar(_) => 2,
            AnyMesh::Solid(_) => 3,
        }
    }
}

/// What a 3D-capable file holds before meshing.
#[derive(Debug, Clone)]
pub enum SolidSource {
    /// Tetrahedra, ready to use.
    Tets(TetMesh3d),
    /// A closed triangle surface to be meshed.
    Surface(ClosedSurface),
    /// A triangle surface that is not one closed manifold (holes, flipped or duplicated
    /// triangles, overlapping shells), repaired as far as it goes: graded meshing takes it
    /// (inside by the winding number); `refused` is why it is not a closed surface, the
    /// error every other use of it gives.
    Soup {
        soup: TriangleSoup,
        refused: TetMeshError,
    },
}

impl SolidSource {
    /// A closed surface from a file's triangles, or the repaired soup of a broken one.
    fn from_triangles(v: &[nalgebra::Point3<f64>], t: &[[usize; 3]]) -> Result<Self, IoError> {
        match ClosedSurface::new(v, t) {
            Ok(s) => Ok(Self::Surface(s)),
            Err(
                refused @ (TetMeshError::SurfaceNotClosed { .. }
                | TetMeshError::NonManifoldEdge { .. }
                | TetMeshError::NonManifoldVertex { .. }
                | TetMeshError::Disconnected { .. }
                | TetMeshError::ZeroAreaTriangle { .. }
                | TetMeshError::BadSurface { .. }),
            ) => match TriangleSoup::new(v, t) {
                Ok(soup) => Ok(Self::Soup { soup, refused }),
                Err(_) => Err(refused.into()),
            },
            Err(e) => Err(e.into()),
        }
    }
}

/// The TetGen file pair of `path` (`x.node` or `x.ele`): (node text, ele text).
fn read_tetgen_pair(path: &Path) -> Result<TetMesh3d, IoError> {
    let node = read_text(&path.with_extension("node"))?;
    let ele = read_text(&path.with_extension("ele"))?;
    parse_tetgen(&node, &ele)
}

/// Reads an MSH file of either dimension: tetrahedra make a solid; triangles in a plane
/// z = const a planar mesh; triangles in space a closed surface.
pub fn read_msh(path: &Path) -> Result<AnyMeshSource, IoError> {
    parse_any_msh(&read_bytes(path)?)
}

/// [`read_msh`] on the bytes of an MSH file (ASCII or binary, 2.2 or 4.1).
pub fn parse_any_msh(data: &[u8]) -> Result<AnyMeshSource, IoError> {
    let raw = msh::read_raw(data, true)?;
    if !raw.tets.is_empty() {
        return Ok(AnyMeshSource::Solid(SolidSource::Tets(raw.into_tets()?)));
    }
    let xyz: Vec<[f64; 3]> = raw.nodes.iter().map(|n| n.1).collect();
    let index: std::collections::HashMap<u64, usize> =
        raw.nodes.iter().enumerate().map(|(i, n)| (n.0, i)).collect();
    let tris: Vec<[usize; 3]> = raw
        .triangles
        .iter()
        .filter_map(|t| Some([*index.get(&t[0])?, *index.get(&t[1])?, *index.get(&t[2])?]))
        .collect();
    if raw.triangles.is_empty() || obj::planar_z(&xyz, &tris).0 {
        return Ok(AnyMeshSource::Planar(MeshSource::Mesh(raw.into_planar()?)));
    }
    let (v, t) = raw.into_surface()?;
    Ok(AnyMeshSource::Solid(SolidSource::from_triangles(&v, &t)?))
}

/// What any readable file holds: a 2D mesh or outline, or a solid's tetrahedra or surface.
#[derive(Debug, Clone)]
pub enum AnyMeshSource {
    Planar(MeshSource),
    Solid(SolidSource),
}

/// Reads a file of either dimension without meshing it (format by extension; the dimension
/// from the data for MSH and OBJ).
pub fn read_any(path: &Path) -> Result<AnyMeshSource, IoError> {
    let format = Format::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        expected: READ_FORMATS_ANY,
    })?;
    match format {
        Format::TetgenNode | Format::TetgenEle => {
            Ok(AnyMeshSource::Solid(SolidSource::Tets(read_tetgen_pair(path)?)))
        }
        Format::Vtk | Format::Vtu => Err(IoError::UnknownFormat {
            path: path.to_path_buf(),
            expected: READ_FORMATS_ANY,
        }),
        _ => parse_any(format, &read_bytes(path)?),
    }
}

/// What [`read_any`] reads from a file of `format`, on the file's bytes (TetGen, a pair of
/// files, is read by [`parse_tetgen`]; VTK and VTU are written, not read).
pub fn parse_any(format: Format, data: &[u8]) -> Result<AnyMeshSource, IoError> {
    let surface = |(v, t): Surface| -> Result<AnyMeshSource, IoError> {
        Ok(AnyMeshSource::Solid(SolidSource::from_triangles(&v, &t)?))
    };
    let text = |format: &'static str| {
        std::str::from_utf8(data).map_err(|e| IoError::Parse {
            format,
            line: 0,
            message: format!("not UTF-8 text: {e}"),
        })
    };
    match format {
        Format::Msh => parse_any_msh(data),
        Format::Obj => {
            let text = text("OBJ")?;
            let (v, t) = obj::parse_obj_raw(text)?;
            if obj::planar_z(&v, &t).0 {
                Ok(AnyMeshSource::Planar(MeshSource::Mesh(parse_obj(text)?)))
            } else {
                surface(parse_obj_surface(text)?)
            }
        }
        Format::Stl => surface(read_stl_surface(data)?),
        Format::Ply => surface(read_ply_surface(data)?),
        Format::Medit => Ok(AnyMeshSource::Solid(SolidSource::Tets(parse_medit(text(
            "MEDIT",
        )?)?))),
        Format::Svg => Ok(AnyMeshSource::Planar(MeshSource::Outline(parse_svg(
            text("SVG")?,
            &SvgOptions::default(),
        )?))),
        Format::Polyline => Ok(AnyMeshSource::Planar(MeshSource::Outline(parse_polyline(text(
            "polyline",
        )?)?))),
        Format::TetgenNode | Format::TetgenEle | Format::Vtk | Format::Vtu => Err(IoError::Parse {
            format: "mesh",
            line: 0,
            message: format!("{format:?} cannot be read from one buffer"),
        }),
    }
}

/// Reads a mesh of either dimension, meshing outlines and closed surfaces at `size` (m;
/// default: 1/200 of an outline's perimeter, [`ClosedSurface::default_size`] for a surface).
pub fn load_any(path: &Path, size: Option<f64>) -> Result<AnyMesh, IoError> {
    Ok(match read_any(path)? {
        AnyMeshSource::Planar(MeshSource::Mesh(m)) => AnyMesh::Planar(m),
        AnyMeshSource::Planar(MeshSource::Outline(o)) => {
            let opts = MeshOptions::with_size(size.unwrap_or_else(|| default_outline_size(&o)));
            AnyMesh::Planar(mesh_outline(&o, &opts)?)
        }
        AnyMeshSource::Solid(SolidSource::Tets(m)) => AnyMesh::Solid(m),
        AnyMeshSource::Solid(SolidSource::Surface(s)) => {
            AnyMesh::Solid(s.mesh(size.unwrap_or_else(|| s.default_size()))?)
        }
        AnyMeshSource::Solid(SolidSource::Soup { refused, soup }) => {
            return Err(IoError::NeedsRepair {
                refused,
                defects: *soup.defects(),
            });
        }
    })
}

/// Reads a tetrahedral mesh (MSH with tetrahedra, MEDIT, TetGen) or a closed surface (MSH
/// or OBJ in space, STL, PLY) meshed at `size` (default [`ClosedSurface::default_size`]).
pub fn load_tet_mesh(path: &Path, size: Option<f64>) -> Result<TetMesh3d, IoError> {
    match load_any(path, size)? {
        AnyMesh::Solid(m) => Ok(m),
        AnyMesh::Planar(_) => Err(IoError::Nothing {
            format: "3D mesh",
            what: "a planar (2D) mesh or outline, not a solid",
        }),
    }
}

/// Writes a tetrahedral mesh in the format named by the extension (`.msh`: Gmsh 4.1 ASCII,
/// `.vtu`: VTK XML without fields).
pub fn write_tet_mesh(path: &Path, mesh: &TetMesh3d) -> Result<(), IoError> {
    let text = match Format::from_path(path) {
        Some(Format::Msh) => write_tet_msh(mesh),
        Some(Format::Vtu) => write_vtu(mesh, &[], &[]),
        _ => {
            return Err(IoError::UnknownFormat {
                path: path.to_path_buf(),
                expected: ".msh or .vtu",
            });
        }
    };
    std::fs::write(path, text).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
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
