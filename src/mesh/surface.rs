//! Tetrahedral meshes of solids bounded by a closed triangle surface (as read from OBJ, STL
//! or PLY): the surface is checked and oriented, then its interior is meshed by isosurface
//! stuffing with parry3d's signed distance (inside/outside by the angle-weighted
//! pseudo-normals of the oriented surface).

use std::collections::{HashMap, VecDeque};

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::{PointQuery, PointQueryWithLocation, Ray, RayCast};
use parry3d_f64::shape::{Polyline, TriMesh, TriMeshFlags};

use super::TetMesh3d;
use super::graded::{GRADING, GradedReport, GradedSurface, Grading, THICKNESS_FACTOR, stuff_graded};
use super::procedural::positive;
use super::stuffing::find_root;
use super::stuffing::stuff;
use super::tet_error::TetMeshError;
use super::tet_mesh::{bounding_box, check_closed_manifold, check_finite, check_indices, count_components};
use super::winding::WindingTree;

/// Largest relative difference between a uniform mesh's volume and its surface's before the
/// lattice is called too coarse (a thin wall it missed).
const MAX_VOLUME_LOSS: f64 = 0.05;

/// How a closed surface's interior is meshed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceMesher {
    /// Graded isosurface stuffing ([`super::graded`]): fine at thin walls and small features,
    /// up to the element size inside.
    Graded,
    /// Isosurface stuffing on one uniform lattice at the element size.
    #[default]
    Uniform,
}

impl SurfaceMesher {
    /// Both, in the order the workbench offers them.
    pub const ALL: [Self; 2] = [Self::Uniform, Self::Graded];

    /// The name on the command line and in scenes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Graded => "graded",
            Self::Uniform => "uniform",
        }
    }
}

impl std::fmt::Display for SurfaceMesher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SurfaceMesher {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "graded" => Ok(Self::Graded),
            "uniform" => Ok(Self::Uniform),
            other => Err(format!("unknown mesher {other:?} (expected graded or uniform)")),
        }
    }
}

/// A thin place of a solid: a point on its surface and the thickness of the wall there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thickness {
    /// The surface point (a triangle's centroid).
    pub point: Point3<f64>,
    /// The distance from it through the solid to the opposite side of the surface (m).
    pub thickness: f64,
}

/// Surface edges whose two triangles' normals differ by more than this (degrees) are sharp:
/// the mesh is refined along them.
pub const SHARP_EDGE_DEG: f64 = 60.0;
/// Target element size at a sharp edge, as a fraction of the element size.
pub const SHARP_EDGE_SIZE: f64 = 0.5;

/// The signed distance of a surface through parry3d, with the nearest triangle, and the
/// sizing of graded meshing: per-triangle targets from the thickness, finer along sharp
/// edges.
struct ParrySurface {
    mesh: TriMesh,
    target: Vec<f64>,
    sharp: Option<Polyline>,
    sharp_size: f64,
    /// Inside by the winding number (a repaired soup) instead of the pseudo-normals.
    winding: Option<WindingTree>,
}

impl GradedSurface for ParrySurface {
    fn signed_distance(&self, p: &Point3<f64>) -> (f64, usize) {
        let q = PVector::new(p.x, p.y, p.z);
        let (proj, (tri, _)) = self.mesh.project_local_point_and_get_location(q, false);
        let d = (q - proj.point).length();
        let inside = match &self.winding {
            Some(w) => w.contains(p),
            None => proj.is_inside,
        };
        (if inside { -d } else { d }, tri as usize)
    }

    fn normal(&self, tri: usize) -> Vector3<f64> {
        let t = self.mesh.triangle(tri as u32);
        let n = (t.b - t.a).cross(t.c - t.a).normalize_or_zero();
        Vector3::new(n.x, n.y, n.z)
    }

    fn cut(&self, a: &Point3<f64>, b: &Point3<f64>, fa: f64, fb: f64) -> f64 {
        let Some(w) = &self.winding else {
            return find_root(|t| self.signed_distance(&(a + (b - a) * t)).0, fa, fb);
        };
        // Through the surface where the segment meets it; else (a hole) where the winding
        // number crosses one half, by bisection.
        let dir = b - a;
        let ray = Ray::new(PVector::new(a.x, a.y, a.z), PVector::new(dir.x, dir.y, dir.z));
        if let Some(t) = self.mesh.cast_local_ray(&ray, 1.0, false) {
            return t.clamp(0.0, 1.0);
        }
        let inside_a = fa < 0.0;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..48 {
            let m = 0.5 * (lo + hi);
            if w.contains(&(a + dir * m)) == inside_a {
                lo = m;
            } else {
                hi = m;
            }
        }
        0.5 * (lo + hi)
    }

    fn target_size(&self, p: &Point3<f64>, d: f64, tri: usize) -> f64 {
        let mut t = self.target[tri] + GRADING * d.abs();
        if let Some(sharp) = &self.sharp {
            let q = PVector::new(p.x, p.y, p.z);
            let e = (q - sharp.project_local_point(q, true).point).length();
            t = t.min(self.sharp_size + GRADING * e);
        }
        t
    }
}

/// A checked closed surface: welded, connected, consistently oriented outward.
#[derive(Debug, Clone)]
pub struct ClosedSurface {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[usize; 3]>,
    volume: f64,
}

impl ClosedSurface {
    /// Checks a triangle surface and orients it outward. Vertices no triangle uses are
    /// dropped and vertices at the same position (within 1e-10 of the bounding-box diagonal)
    /// are merged, as STL files repeat every corner. Then: no zero-area triangles, every
    /// edge shared by exactly two triangles, one fan of triangles at every vertex, one
    /// connected piece, a consistent orientation (flipped if it pointed inward), a
    /// non-zero enclosed volume. Self-intersections are not detected.
    pub fn new(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> Result<Self, TetMeshError> {
        let (verts, tris) = checked_and_welded(vertices, triangles)?;
        for (t, tri) in tris.iter().enumerate() {
            if let Some(area) = degenerate(&verts, tri) {
                return Err(TetMeshError::ZeroAreaTriangle {
                    triangle: t,
                    vertices: triangles[t],
                    area,
                });
            }
        }
        let mut tris = orient(&tris)?;
        check_closed_manifold(&verts, &tris)?;
        let components = count_components(verts.len(), &tris);
        if components > 1 {
            return Err(TetMeshError::Disconnected { components });
        }
        let mut volume = enclosed_volume(&verts, &tris)?;
        if volume < 0.0 {
            for t in &mut tris {
                t.swap(1, 2);
            }
            volume = -volume;
        }
        Ok(Self {
            vertices: verts,
            triangles: tris,
            volume,
        })
    }

    /// Triangles taken as they are (the repaired faces of a [`super::TriangleSoup`]: not
    /// necessarily closed).
    pub(super) fn unchecked(vertices: Vec<Point3<f64>>, triangles: Vec<[usize; 3]>, volume: f64) -> Self {
        Self {
            vertices,
            triangles,
            volume,
        }
    }

    /// Vertex positions (welded, only those used).
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// Triangles, counter-clockwise seen from outside.
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Enclosed volume (m³).
    pub fn volume(&self) -> f64 {
        self.volume
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bounding_box(&self) -> (Point3<f64>, Point3<f64>) {
        bounding_box(&self.vertices)
    }

    /// The centre of mass of the enclosed homogeneous solid.
    pub fn centroid(&self) -> Point3<f64> {
        super::placement::surface_centroid(&self.vertices, &self.triangles)
    }

    /// The same surface under the similarity `sim` (scaling s > 0: the volume scales by s³ and
    /// the orientation stays outward).
    pub fn similar(&self, sim: &nalgebra::Similarity3<f64>) -> Self {
        Self {
            vertices: self.vertices.iter().map(|p| sim * p).collect(),
            triangles: self.triangles.clone(),
            volume: self.volume * sim.scaling().powi(3),
        }
    }

    /// The element size used when none is given: a tenth of the cube root of the volume
    /// (some 12,000 tetrahedra).
    pub fn default_size(&self) -> f64 {
        self.volume.cbrt() / 10.0
    }

    /// The surface as a parry3d triangle mesh, with pseudo-normals (for inside/outside) when
    /// `oriented`.
    fn trimesh(&self, oriented: bool) -> Result<TriMesh, TetMeshError> {
        if self.vertices.len() > u32::MAX as usize {
            return Err(TetMeshError::TooLarge {
                what: "surface",
                count: self.vertices.len() as u64,
                limit: u32::MAX as u64,
            });
        }
        let pv: Vec<PVector> = self
            .vertices
            .iter()
            .map(|p| PVector::new(p.x, p.y, p.z))
            .collect();
        let pi: Vec<[u32; 3]> = self.triangles.iter().map(|t| t.map(|v| v as u32)).collect();
        let flags = if oriented {
            TriMeshFlags::ORIENTED
        } else {
            TriMeshFlags::empty()
        };
        TriMesh::with_flags(pv, pi, flags).map_err(|_| TetMeshError::BadSurface {
            why: "was refused by parry3d's triangle mesh builder",
        })
    }

    /// The local thickness at every triangle: the distance from its centroid along the inward
    /// normal to the opposite side of the surface (the bounding-box diagonal where the ray
    /// finds nothing).
    fn thickness_with(&self, tm: &TriMesh, winding: Option<&WindingTree>) -> Vec<f64> {
        use rayon::prelude::*;
        let (lo, hi) = self.bounding_box();
        let diag = (hi - lo).norm();
        self.triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| self.vertices[v]);
                let n = (b - a).cross(&(c - a));
                let len = n.norm();
                if len == 0.0 {
                    return diag;
                }
                let n = n / len;
                let g = Point3::from((a.coords + b.coords + c.coords) / 3.0);
                let eps = 1e-9 * diag;
                let mut start = g - n * eps;
                let mut travelled = eps;
                // Through the solid: with the winding number, past inner sheets (overlapping
                // shells) to where the ray leaves the solid.
                for _ in 0..8 {
                    let ray = Ray::new(
                        PVector::new(start.x, start.y, start.z),
                        PVector::new(-n.x, -n.y, -n.z),
                    );
                    let Some(toi) = tm.cast_local_ray(&ray, 2.0 * diag, false) else {
                        return diag;
                    };
                    travelled += toi;
                    let beyond = start - n * (toi + 1e-6 * diag);
                    match winding {
                        Some(w) if w.contains(&beyond) => {
                            start = beyond;
                            travelled += 1e-6 * diag;
                        }
                        _ => return travelled,
                    }
                }
                travelled
            })
            .collect()
    }

    /// Checks an element size (positive, at most `factor` × the smallest extent) and returns
    /// the bounding box.
    fn sized(
        &self,
        size: f64,
        factor: f64,
        why: &'static str,
    ) -> Result<(Point3<f64>, Point3<f64>), TetMeshError> {
        positive("size", size)?;
        let (lo, hi) = self.bounding_box();
        if size > factor * (hi - lo).min() {
            return Err(TetMeshError::InvalidParameter {
                name: "size",
                value: size,
                why,
            });
        }
        Ok((lo, hi))
    }

    /// The sharp edges of the surface (`SHARP_EDGE_DEG`) as a polyline of segments.
    fn sharp_edges(&self) -> Option<Polyline> {
        let normal = |t: &[usize; 3]| {
            let [a, b, c] = t.map(|v| self.vertices[v]);
            (b - a).cross(&(c - a)).normalize()
        };
        let normals: Vec<_> = self.triangles.iter().map(normal).collect();
        let mut first: HashMap<(usize, usize), usize> = HashMap::new();
        let mut segments: Vec<[u32; 2]> = Vec::new();
        let cos = SHARP_EDGE_DEG.to_radians().cos();
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                match first.remove(&key) {
                    Some(u) if normals[u].dot(&normals[t]) < cos => segments.push([a as u32, b as u32]),
                    Some(_) => {}
                    None => {
                        first.insert(key, t);
                    }
                }
            }
        }
        if segments.is_empty() {
            return None;
        }
        let pv: Vec<PVector> = self
            .vertices
            .iter()
            .map(|p| PVector::new(p.x, p.y, p.z))
            .collect();
        Some(Polyline::new(pv, Some(segments)))
    }

    /// The thinnest wall of the solid ([`Thickness`] at the triangle where the ray through the
    /// solid is shortest).
    pub fn thinnest_wall(&self) -> Result<Thickness, TetMeshError> {
        let tm = self.trimesh(true)?;
        Ok(self.thinnest(&self.thickness_with(&tm, None)))
    }

    fn thinnest(&self, thickness: &[f64]) -> Thickness {
        let (t, &w) = thickness
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))
            .unwrap_or((0, &f64::INFINITY));
        let [a, b, c] = self.triangles[t].map(|v| self.vertices[v]);
        Thickness {
            point: Point3::from((a.coords + b.coords + c.coords) / 3.0),
            thickness: w,
        }
    }

    /// Meshes the enclosed solid with `mesher` at element size `size` (the largest element
    /// for [`SurfaceMesher::Graded`], whose smallest is `min_size`, default from the
    /// thinnest wall).
    pub fn mesh_with(
        &self,
        mesher: SurfaceMesher,
        size: f64,
        min_size: Option<f64>,
    ) -> Result<TetMesh3d, TetMeshError> {
        match mesher {
            SurfaceMesher::Uniform => self.mesh(size),
            SurfaceMesher::Graded => self.mesh_graded(size, min_size).map(|(m, _)| m),
        }
    }

    /// The smallest element size graded meshing uses by default: what the thinnest wall
    /// needs ([`THICKNESS_FACTOR`] × its thickness) or the size at sharp edges
    /// (`SHARP_EDGE_SIZE` × `size`), whichever is smaller, but not below `size` / 64.
    pub fn default_min_size(&self, size: f64) -> Result<f64, TetMeshError> {
        Ok(default_min_size(self.thinnest_wall()?.thickness, size))
    }

    /// Meshes the enclosed solid by graded isosurface stuffing ([`super::graded`]): elements
    /// of edge at most `size` inside, down to `min_size` (default
    /// [`Self::default_min_size`]) at thin walls. A flat base at the lowest z stays in its
    /// plane, as with [`Self::mesh`]. A wall too thin for `min_size` that makes the mesh fall
    /// apart is reported as [`TetMeshError::WallTooThin`].
    pub fn mesh_graded(
        &self,
        size: f64,
        min_size: Option<f64>,
    ) -> Result<(TetMesh3d, GradedReport), TetMeshError> {
        self.graded(size, min_size, false)
    }

    /// [`Self::mesh_graded`], inside by the pseudo-normals of the oriented surface or
    /// (`winding`) by the generalized winding number of the triangles.
    pub(super) fn graded(
        &self,
        size: f64,
        min_size: Option<f64>,
        winding: bool,
    ) -> Result<(TetMesh3d, GradedReport), TetMeshError> {
        let (lo, hi) = self.sized(
            size,
            2.0,
            "the element size must be at most twice the smallest extent of the surface",
        )?;
        let tm = self.trimesh(!winding)?;
        let tree = winding.then(|| WindingTree::new(&self.vertices, &self.triangles));
        let thickness = self.thickness_with(&tm, tree.as_ref());
        let thinnest = self.thinnest(&thickness);
        let min_size = match min_size {
            Some(m) => {
                positive("min-size", m)?;
                if m > size {
                    return Err(TetMeshError::InvalidParameter {
                        name: "min-size",
                        value: m,
                        why: "the smallest element size must not exceed the element size",
                    });
                }
                m.max(size / 1024.0)
            }
            None => default_min_size(thinnest.thickness, size),
        };
        let target: Vec<f64> = thickness
            .iter()
            .map(|&w| (THICKNESS_FACTOR * w).clamp(min_size, size))
            .collect();
        let grading = Grading {
            max_size: size,
            min_size,
        };
        let anchor = Point3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z);
        let surface = ParrySurface {
            mesh: tm,
            target,
            sharp: self.sharp_edges(),
            sharp_size: (SHARP_EDGE_SIZE * size).max(min_size),
            winding: tree,
        };
        let thin = THICKNESS_FACTOR * thinnest.thickness < min_size;
        let too_thin = |components: usize| TetMeshError::WallTooThin {
            x: thinnest.point.x,
            y: thinnest.point.y,
            z: thinnest.point.z,
            thickness: thinnest.thickness,
            min_size,
            suggested: THICKNESS_FACTOR * thinnest.thickness,
            components,
        };
        let (m, report) = match stuff_graded(&surface, lo, hi, anchor, &grading, self.volume) {
            Err(
                TetMeshError::Disconnected { components }
                | TetMeshError::NonManifoldEdge {
                    count: components, ..
                }
                | TetMeshError::NonManifoldVertex { fans: components, .. },
            ) if thin => return Err(too_thin(components)),
            other => other?,
        };
        if !winding && (m.volume() - self.volume).abs() > MAX_VOLUME_LOSS * self.volume {
            return Err(too_thin(1));
        }
        Ok((snap_base(m, lo.z, min_size)?, report))
    }

    /// Meshes the enclosed solid by isosurface stuffing at lattice spacing `size`, the sign
    /// and distance from parry3d's point projection on the surface. The lattice has a plane
    /// of vertices at the lowest z of the surface, and nodes within 1e-9 `size` of that
    /// plane are put exactly on it, so a flat base stays in its plane; sharp edges and
    /// corners are rounded off at the scale of `size`.
    pub fn mesh(&self, size: f64) -> Result<TetMesh3d, TetMeshError> {
        let (lo, hi) = self.sized(
            size,
            0.5,
            "the element size must be at most half the smallest extent of the surface",
        )?;
        let tm = self.trimesh(true)?;
        let f = move |p: &Point3<f64>| {
            let q = PVector::new(p.x, p.y, p.z);
            let proj = tm.project_local_point(q, false);
            let d = (q - proj.point).length();
            if proj.is_inside { -d } else { d }
        };
        let anchor = Point3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z);
        let coarse = |components: usize| -> TetMeshError {
            // The surface is one piece: the lattice is too coarse for a wall.
            match self.thinnest_wall() {
                Ok(w) => TetMeshError::SizeTooCoarse {
                    x: w.point.x,
                    y: w.point.y,
                    z: w.point.z,
                    thickness: w.thickness,
                    size,
                    suggested: THICKNESS_FACTOR * w.thickness,
                    components,
                },
                Err(e) => e,
            }
        };
        let m = match stuff(&f, lo, hi, anchor, size, self.volume) {
            Err(TetMeshError::Disconnected { components }) => return Err(coarse(components)),
            // No lattice cell fell inside any wall (a thin-walled tube at a size above its
            // wall): too coarse, not an empty file.
            Err(TetMeshError::Empty { .. }) => return Err(coarse(0)),
            Err(e @ (TetMeshError::NonManifoldEdge { .. } | TetMeshError::NonManifoldVertex { .. })) => {
                // A pinched wall: too coarse if some wall is thinner than the lattice resolves.
                let w = self.thinnest_wall()?;
                return Err(if THICKNESS_FACTOR * w.thickness < size {
                    coarse(1)
                } else {
                    e
                });
            }
            other => other?,
        };
        // A wall the lattice missed altogether leaves one piece without it.
        if (m.volume() - self.volume).abs() > MAX_VOLUME_LOSS * self.volume {
            return Err(coarse(1));
        }
        snap_base(m, lo.z, size)
    }
}

fn default_min_size(thinnest: f64, size: f64) -> f64 {
    (THICKNESS_FACTOR * thinnest)
        .min(SHARP_EDGE_SIZE * size)
        .clamp(size / 64.0, size)
}

/// Nodes the root finder left a rounding error (1e-9 `size`) away from the lowest plane
/// `z0` go onto it, so that a flat base stays in its plane.
fn snap_base(m: TetMesh3d, z0: f64, size: f64) -> Result<TetMesh3d, TetMeshError> {
    let tol = 1e-9 * size;
    if m.vertices()
        .iter()
        .all(|p| p.z >= z0 && (p.z > z0 + tol || p.z == z0))
    {
        return Ok(m);
    }
    let snapped = m
        .vertices()
        .iter()
        .map(|p| {
            if p.z < z0 + tol {
                Point3::new(p.x, p.y, z0)
            } else {
                *p
            }
        })
        .collect();
    TetMesh3d::new(snapped, m.tets().to_vec())
}

/// Tetrahedral mesh of the solid bounded by a closed triangle surface, at element size
/// `size` (see [`ClosedSurface::new`] for the checks and [`ClosedSurface::mesh`] for the
/// method).
pub fn mesh_closed_surface(
    vertices: &[Point3<f64>],
    triangles: &[[usize; 3]],
    size: f64,
) -> Result<TetMesh3d, TetMeshError> {
    ClosedSurface::new(vertices, triangles)?.mesh(size)
}

/// Welded vertices and the triangles on them.
type Welded = (Vec<Point3<f64>>, Vec<[usize; 3]>);

/// The checks every triangle surface gets (something there, finite, indices in range), then
/// [`weld`].
pub(super) fn checked_and_welded(
    vertices: &[Point3<f64>],
    triangles: &[[usize; 3]],
) -> Result<Welded, TetMeshError> {
    if vertices.is_empty() || triangles.is_empty() {
        return Err(TetMeshError::Empty {
            vertices: vertices.len(),
            elements: triangles.len(),
        });
    }
    check_finite(vertices)?;
    check_indices(vertices.len(), triangles.iter().map(|t| t.as_slice()))?;
    Ok(weld(vertices, triangles))
}

/// The area of a triangle with a repeated vertex or an area below 1e-10 of its longest edge
/// squared; `None` for a proper triangle.
pub(super) fn degenerate(verts: &[Point3<f64>], tri: &[usize; 3]) -> Option<f64> {
    let [a, b, c] = tri.map(|v| verts[v]);
    let twice = (b - a).cross(&(c - a)).norm();
    let longest = (b - a)
        .norm_squared()
        .max((c - b).norm_squared())
        .max((a - c).norm_squared());
    (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || twice <= 1e-10 * longest)
        .then_some(0.5 * twice)
}

/// The signed volume the triangles enclose (divergence theorem); an error if it is zero on
/// the scale of the bounding box.
pub(super) fn enclosed_volume(verts: &[Point3<f64>], tris: &[[usize; 3]]) -> Result<f64, TetMeshError> {
    let volume: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| verts[v].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    let (lo, hi) = bounding_box(verts);
    if volume.abs() <= 1e-12 * (hi - lo).norm().powi(3) {
        return Err(TetMeshError::BadSurface {
            why: "encloses no volume",
        });
    }
    Ok(volume)
}

/// Drops unused vertices and merges coincident ones (within 1e-10 of the diagonal).
fn weld(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> Welded {
    let mut used = vec![false; vertices.len()];
    for t in triangles {
        for &v in t {
            used[v] = true;
        }
    }
    let pts: Vec<Point3<f64>> = (0..vertices.len())
        .filter(|&v| used[v])
        .map(|v| vertices[v])
        .collect();
    let (lo, hi) = bounding_box(&pts);
    let tol = 1e-10 * (hi - lo).norm().max(f64::MIN_POSITIVE);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut map = vec![usize::MAX; vertices.len()];
    let mut out: Vec<Point3<f64>> = Vec::new();
    for v in (0..vertices.len()).filter(|&v| used[v]) {
        let p = vertices[v];
        let cell = [0, 1, 2].map(|k| ((p[k] - lo[k]) / tol).floor() as i64);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    if let Some(&j) = grid
                        .get(&key)
                        .and_then(|list| list.iter().find(|&&j| (out[j] - p).norm() <= tol))
                    {
                        found = Some(j);
                        break 'search;
                    }
                }
            }
        }
        map[v] = match found {
            Some(j) => j,
            None => {
                grid.entry(cell).or_default().push(out.len());
                out.push(p);
                out.len() - 1
            }
        };
    }
    (out, triangles.iter().map(|t| t.map(|v| map[v])).collect())
}

/// Orients triangles consistently across shared edges by a breadth-first walk; errors on
/// open edges, edges with more than two triangles, and non-orientable surfaces.
fn orient(triangles: &[[usize; 3]]) -> Result<Vec<[usize; 3]>, TetMeshError> {
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut keys: Vec<&(usize, usize)> = by_edge.keys().collect();
    keys.sort_unstable();
    for key in keys {
        let n = by_edge[key].len();
        if n == 1 {
            return Err(TetMeshError::SurfaceNotClosed { a: key.0, b: key.1 });
        }
        if n > 2 {
            return Err(TetMeshError::NonManifoldEdge {
                a: key.0,
                b: key.1,
                count: n,
            });
        }
    }
    let has_directed =
        |tri: &[usize; 3], a: usize, b: usize| (0..3).any(|k| tri[k] == a && tri[(k + 1) % 3] == b);
    let mut out = triangles.to_vec();
    let mut done = vec![false; triangles.len()];
    for seed in 0..triangles.len() {
        if done[seed] {
            continue;
        }
        done[seed] = true;
        let mut queue = VecDeque::from([seed]);
        while let Some(t) = queue.pop_front() {
            let tri = out[t];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                for &u in &by_edge[&(a.min(b), a.max(b))] {
                    if u == t {
                        continue;
                    }
                    // The neighbour must traverse the shared edge as b → a.
                    let agrees = !has_directed(&out[u], a, b);
                    if done[u] {
                        if !agrees {
                            return Err(TetMeshError::BadSurface {
                                why: "cannot be oriented consistently (it is not orientable)",
                            });
                        }
                    } else {
                        if !agrees {
                            out[u].swap(1, 2);
                        }
                        done[u] = true;
                        queue.push_back(u);
                    }
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron with one face flipped.
    fn octahedron() -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
        let v = vec![
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, -1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(0.0, 0.0, -1.0),
        ];
        let t = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [5, 3, 0], // flipped
        ];
        (v, t)
    }

    #[test]
    fn orientation_is_repaired_and_made_outward() {
        let (v, t) = octahedron();
        let s = ClosedSurface::new(&v, &t).unwrap();
        assert!((s.volume() - 4.0 / 3.0).abs() < 1e-14);
        let inward: Vec<[usize; 3]> = s.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
        let s2 = ClosedSurface::new(&v, &inward).unwrap();
        assert_eq!(s2.triangles(), s.triangles());
    }
}
