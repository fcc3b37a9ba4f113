//! A user's solid from a file, on the table: read in its own unit, turned so that its up axis
//! is +z, meshed if it is a surface, and set down on its resting facet
//! ([`crate::mesh::placement`]).

use std::path::Path;

use nalgebra::{Isometry3, Similarity3};

use super::{AnyMeshSource, IoError, SolidSource, read_any};
use crate::mesh::placement::{Placement, RestingFacet, Unit, UpAxis, resting_facet};
use crate::mesh::{ClosedSurface, SurfaceDefects, SurfaceMesher, TetMesh3d, TriangleSoup};
use crate::task::Progress;

/// How to read a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidOptions {
    /// The unit of the file's coordinates.
    pub unit: Unit,
    /// The file's axis that points up.
    pub up: UpAxis,
    /// Element size for meshing a surface, in metres (default:
    /// [`ClosedSurface::default_size`] of the surface in metres).
    pub size: Option<f64>,
    /// The smallest element size (m) for graded meshing of a surface (default: what its
    /// thinnest wall needs, [`ClosedSurface::default_min_size`]).
    pub min_size: Option<f64>,
    /// How a surface is meshed.
    pub mesher: SurfaceMesher,
    /// Set the object down on its resting facet (the default). `false` keeps the file's own
    /// frame after the unit and the up axis: what explicit supports (`--fix-below`,
    /// `--fix-lowest`, `--fix-facet`) refer to.
    pub rest: bool,
}

impl Default for SolidOptions {
    fn default() -> Self {
        Self {
            unit: Unit::M,
            up: UpAxis::Z,
            size: None,
            min_size: None,
            mesher: SurfaceMesher::default(),
            rest: true,
        }
    }
}

/// A solid read from a file and put on the table.
#[derive(Debug, Clone)]
pub struct PlacedSolid {
    /// The tetrahedral mesh in metres with z up, on its resting facet when set down.
    pub mesh: TetMesh3d,
    /// From the file's coordinates to the mesh's.
    pub placement: Placement,
    /// The facet it rests on, in the mesh's frame (normal −z, in z = 0), when set down.
    pub resting: Option<RestingFacet>,
    /// The element size a surface was meshed at (m); `None` for a tetrahedral mesh.
    pub meshed_at: Option<f64>,
    /// What was wrong with a surface that was not one closed manifold (and was repaired and
    /// meshed by its winding number); `None` for a clean surface or a tetrahedral mesh.
    pub defects: Option<SurfaceDefects>,
}

impl PlacedSolid {
    /// The resting facet's normal in the file's frame (the side of the object that faces the
    /// table).
    pub fn facet_normal_in_file(&self) -> Option<nalgebra::Vector3<f64>> {
        self.resting
            .as_ref()
            .map(|f| self.placement.similarity().isometry.rotation.inverse() * f.normal)
    }
}

fn check_cancel(progress: Option<&Progress>) -> Result<(), IoError> {
    if progress.is_some_and(|p| p.is_cancelled()) {
        return Err(IoError::Cancelled);
    }
    Ok(())
}

/// Counts a finished step and names the next.
fn step(progress: Option<&Progress>, next: &'static str) {
    if let Some(p) = progress {
        p.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        p.set_stage(next);
    }
}

/// The resting facet of `mesh` and the motion that sets it down on it.
fn rest_mesh(mesh: &TetMesh3d) -> Result<(RestingFacet, Isometry3<f64>, bool), IoError> {
    let com = mesh.centroid();
    let facet = resting_facet(mesh.vertices(), mesh.surface_nodes(), &com)?;
    let (iso, moved) = facet.rest_motion(&com);
    Ok((facet, iso, moved))
}

/// Reads the solid in `path` (tetrahedra, or a closed surface meshed at `options.size`) and
/// puts it on the table. `progress`, when given, counts four steps (read; turn upright and set
/// down; mesh a surface; set the mesh down), names each with [`Progress::set_stage`] and is
/// checked for cancellation between them.
pub fn load_solid(
    path: &Path,
    options: &SolidOptions,
    progress: Option<&Progress>,
) -> Result<PlacedSolid, IoError> {
    if let Some(p) = progress {
        p.start(STEPS);
        p.set_stage("reading the file");
    }
    let source = match read_any(path)? {
        AnyMeshSource::Solid(s) => s,
        AnyMeshSource::Planar(_) => {
            return Err(IoError::Nothing {
                format: "3D mesh",
                what: "a planar (2D) mesh or outline, not a solid",
            });
        }
    };
    place_solid(source, options, progress)
}

/// The steps [`load_solid`] counts.
const STEPS: usize = 4;

/// A surface that can be set down on its resting facet before it is meshed.
trait Rests: Sized {
    fn points(&self) -> &[nalgebra::Point3<f64>];
    fn centre_of_mass(&self) -> nalgebra::Point3<f64>;
    fn moved(&self, sim: &Similarity3<f64>) -> Self;
}

impl Rests for ClosedSurface {
    fn points(&self) -> &[nalgebra::Point3<f64>] {
        self.vertices()
    }
    fn centre_of_mass(&self) -> nalgebra::Point3<f64> {
        self.centroid()
    }
    fn moved(&self, sim: &Similarity3<f64>) -> Self {
        self.similar(sim)
    }
}

impl Rests for TriangleSoup {
    fn points(&self) -> &[nalgebra::Point3<f64>] {
        self.faces().0
    }
    fn centre_of_mass(&self) -> nalgebra::Point3<f64> {
        self.centroid()
    }
    fn moved(&self, sim: &Similarity3<f64>) -> Self {
        self.similar(sim)
    }
}

/// The surface set down on its resting facet: the motion and whether it moves it.
fn rest_surface<S: Rests>(s: S) -> Result<(S, Isometry3<f64>, bool), IoError> {
    let com = s.centre_of_mass();
    let all: Vec<usize> = (0..s.points().len()).collect();
    let (iso, moved) = resting_facet(s.points(), &all, &com)?.rest_motion(&com);
    let s = if moved {
        s.moved(&Similarity3::from_isometry(iso, 1.0))
    } else {
        s
    };
    Ok((s, iso, moved))
}

/// [`load_solid`] on what a file held.
pub fn place_solid(
    source: SolidSource,
    options: &SolidOptions,
    progress: Option<&Progress>,
) -> Result<PlacedSolid, IoError> {
    step(progress, "turning it upright and setting it down");
    check_cancel(progress)?;
    let mut placement = Placement::upright(options.unit, options.up);
    let upright = placement.upright_similarity();
    let turn = placement.changes_coordinates();
    let mut defects = None;
    let (mesh, meshed_at) = match source {
        SolidSource::Tets(m) => {
            step(progress, "setting it down");
            (if turn { m.similar(&upright) } else { m }, None)
        }
        SolidSource::Soup { refused, soup } if options.mesher != SurfaceMesher::Graded => {
            return Err(IoError::NeedsRepair {
                refused,
                defects: *soup.defects(),
            });
        }
        SolidSource::Soup { soup, .. } => {
            let mut s = if turn { soup.similar(&upright) } else { soup };
            if options.rest {
                let (rested, iso, moved) = rest_surface(s)?;
                s = rested;
                placement = placement.then(&iso, moved);
            }
            let size = options.size.unwrap_or_else(|| s.default_size());
            step(progress, "meshing the repaired surface");
            check_cancel(progress)?;
            defects = Some(*s.defects());
            (s.mesh_graded(size, options.min_size)?.0, Some(size))
        }
        SolidSource::Surface(s) => {
            let mut s = if turn { s.similar(&upright) } else { s };
            if options.rest {
                // Set down before meshing, so that the lattice's planes lie along the table.
                let (rested, iso, moved) = rest_surface(s)?;
                s = rested;
                placement = placement.then(&iso, moved);
            }
            let size = options.size.unwrap_or_else(|| s.default_size());
            step(progress, "meshing the surface");
            check_cancel(progress)?;
            (s.mesh_with(options.mesher, size, options.min_size)?, Some(size))
        }
    };
    step(progress, "setting the mesh down");
    check_cancel(progress)?;
    if !options.rest {
        return Ok(PlacedSolid {
            mesh,
            placement,
            resting: None,
            meshed_at,
            defects,
        });
    }
    // The mesh's own hull (a meshed ball's lowest facets are the mesh's, not the file's).
    let (facet, iso, moved) = rest_mesh(&mesh)?;
    let mesh = if moved { mesh.transformed(&iso) } else { mesh };
    let facet = facet.moved_by(&iso);
    let mesh = onto_the_table(mesh, &facet.support);
    Ok(PlacedSolid {
        mesh,
        placement: placement.then(&iso, moved),
        resting: Some(facet),
        meshed_at,
        defects,
    })
}

/// The support nodes put exactly on the table plane z = 0: a turned facet lies there up to
/// rounding, and a file's flat base often only to its single-precision digits (each node is
/// within [`crate::mesh::placement::RESTING_TOL`] × the object's size of it). Contacts that
/// all start at zero gap settle like a machined base. The mesh is kept as it is if a
/// tetrahedron would flatten (a sliver lying in the base).
fn onto_the_table(mesh: TetMesh3d, support: &[usize]) -> TetMesh3d {
    if support.iter().all(|&k| mesh.vertices()[k].z == 0.0) {
        return mesh;
    }
    let mut v = mesh.vertices().to_vec();
    for &k in support {
        v[k].z = 0.0;
    }
    TetMesh3d::new(v, mesh.tets().to_vec()).unwrap_or(mesh)
}
