//! Built-in solids and their tetrahedral meshes.
//!
//! Every solid rests on the table: centred on the z axis with its lowest point at z = 0.
//!
//! * Boxes: a structured grid of cells, each split into the six Kuhn tetrahedra along its
//!   main diagonal (dihedral angles 45°–90° for cubic cells). All six faces are exactly flat.
//! * Cylinders and frustums: a quality 2D triangulation of the disk (constrained Delaunay
//!   with refinement, see [`mesh_outline`](super::mesh_outline)) extruded in equal layers,
//!   each layer scaled to the radius at its height, every prism split into three
//!   tetrahedra by the smallest-index rule (Dompierre et al. 1999), which makes neighbouring
//!   prisms agree on their shared faces. The base lies exactly in z = 0 and the top
//!   exactly in z = height.
//! * Spheres, ellipsoids and tori: isosurface stuffing of an implicit function (see
//!   [`stuffing`](super::stuffing)), dihedral angles within about 10.7°–164.8°.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};

use super::TetMesh3d;
use super::generate::{MeshOptions, Shape};
use super::limits::check_count;
use super::stuffing::stuff;
use super::tet_error::TetMeshError;

/// Smallest angle (degrees) the 2D cross-section of an extruded solid is refined to.
pub const SECTION_MIN_ANGLE_DEG: f64 = 30.0;

/// A signed implicit function of space: negative inside a solid, zero on its surface,
/// positive outside.
pub type Implicit = Box<dyn Fn(&Point3<f64>) -> f64 + Send + Sync>;

/// The built-in solids, in metres. Each rests on the table: centred on the z axis with its
/// lowest point at z = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolidShape {
    /// Axis-aligned box of the given extent along x, y and z: x ∈ [−X/2, X/2],
    /// y ∈ [−Y/2, Y/2], z ∈ [0, Z].
    Box { extent: [f64; 3] },
    /// Ball of the given radius, centred at (0, 0, radius).
    Sphere { radius: f64 },
    /// Solid ellipsoid with semi-axes `radii` along x, y, z, centred at (0, 0, `radii[2]`).
    Ellipsoid { radii: [f64; 3] },
    /// Upright circular cylinder from z = 0 to z = height.
    Cylinder { radius: f64, height: f64 },
    /// Truncated cone (the thesis's jelly): radius `bottom_radius` at z = 0 and
    /// `top_radius` at z = height.
    Frustum {
        bottom_radius: f64,
        top_radius: f64,
        height: f64,
    },
    /// Ring torus lying on the table: the tube of radius `tube` swept around the z axis at
    /// distance `radius` (> tube), centre plane z = tube.
    Torus { radius: f64, tube: f64 },
}

pub(crate) fn positive(name: &'static str, v: f64) -> Result<(), TetMeshError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(TetMeshError::InvalidParameter {
            name,
            value: v,
            why: "must be a positive length",
        })
    }
}

/// Number of equal intervals of length at most `size` (within 1e-9) that cover `length`.
pub(crate) fn divisions(length: f64, size: f64) -> usize {
    ((length / size) * (1.0 - 1e-9)).ceil().max(1.0) as usize
}

/// The stuffing's dihedral bounds are checked (and hold) wherever the smallest radius of
/// curvature of a curved solid (sphere radius; c²/a for an ellipsoid with largest semi-axis a
/// and smallest c; torus tube) spans at least this many lattice spacings, i.e. for sizes up
/// to [`SolidShape::max_quality_size`]. Coarser lattices still give valid meshes, but no
/// longer resolve the surface, and there angles down to 9.8° were seen (a sphere at
/// radius / size = 2).
pub const MIN_RADIUS_OVER_SIZE: f64 = 2.5;

/// The smallest principal radius of curvature of an ellipsoid, c²/a (at the ends of its
/// longest axis a, across its shortest c).
fn ellipsoid_min_curvature_radius(radii: [f64; 3]) -> f64 {
    let a = radii[0].max(radii[1]).max(radii[2]);
    let c = radii[0].min(radii[1]).min(radii[2]);
    c * c / a
}

/// Refuses an element size larger than the smallest radius of a curved solid (the lattice
/// would not resolve it at all).
fn not_coarser(size: f64, name: &'static str, feature: f64) -> Result<(), TetMeshError> {
    if size > feature {
        return Err(TetMeshError::InvalidParameter {
            name: "size",
            value: size,
            why: match name {
                "tube" => "the element size must not exceed the tube radius",
                _ => "the element size must not exceed the smallest radius",
            },
        });
    }
    Ok(())
}

impl SolidShape {
    /// The exact volume of the solid (m³).
    pub fn volume(&self) -> f64 {
        match *self {
            SolidShape::Box { extent } => extent[0] * extent[1] * extent[2],
            SolidShape::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            SolidShape::Ellipsoid { radii } => 4.0 / 3.0 * PI * radii[0] * radii[1] * radii[2],
            SolidShape::Cylinder { radius, height } => PI * radius * radius * height,
            SolidShape::Frustum {
                bottom_radius: r1,
                top_radius: r2,
                height,
            } => PI * height / 3.0 * (r1 * r1 + r1 * r2 + r2 * r2),
            SolidShape::Torus { radius, tube } => 2.0 * PI * PI * radius * tube * tube,
        }
    }

    /// The largest element size at which the isosurface-stuffing dihedral bounds are
    /// checked for a curved solid: its smallest radius of curvature over
    /// [`MIN_RADIUS_OVER_SIZE`]. None for the solids with flat faces.
    pub fn max_quality_size(&self) -> Option<f64> {
        let rho = match *self {
            SolidShape::Sphere { radius } => radius,
            SolidShape::Ellipsoid { radii } => ellipsoid_min_curvature_radius(radii),
            SolidShape::Torus { tube, .. } => tube,
            _ => return None,
        };
        Some(rho / MIN_RADIUS_OVER_SIZE)
    }

    /// The element size used when none is given: a tenth of the cube root of the volume
    /// (some 12,000 tetrahedra for the curved solids), and never more than
    /// [`SolidShape::max_quality_size`].
    pub fn default_size(&self) -> f64 {
        let s = self.volume().cbrt() / 10.0;
        self.max_quality_size().map_or(s, |q| s.min(q))
    }

    /// The signed implicit function of a curved solid (negative inside, zero on the surface):
    /// the exact signed distance for spheres and tori, the distance scaled to the unit sphere
    /// (times the smallest semi-axis) for ellipsoids. None for the solids with flat faces.
    pub fn implicit(&self) -> Option<Implicit> {
        match *self {
            SolidShape::Sphere { radius } => {
                let c = Point3::new(0.0, 0.0, radius);
                Some(Box::new(move |p| (p - c).norm() - radius))
            }
            SolidShape::Ellipsoid { radii: [a, b, c] } => {
                let m = a.min(b).min(c);
                Some(Box::new(move |p| {
                    let q = Vector3::new(p.x / a, p.y / b, (p.z - c) / c);
                    (q.norm() - 1.0) * m
                }))
            }
            SolidShape::Torus { radius, tube } => Some(Box::new(move |p| {
                let rho = p.x.hypot(p.y) - radius;
                rho.hypot(p.z - tube) - tube
            })),
            _ => None,
        }
    }

    /// Meshes the solid with tetrahedra of edge length about `size` (m): the cell size of
    /// boxes, the triangle size and layer thickness of cylinders and frustums, the lattice
    /// spacing h of the curved solids.
    pub fn mesh(&self, size: f64) -> Result<TetMesh3d, TetMeshError> {
        positive("size", size)?;
        match *self {
            SolidShape::Box { extent } => {
                for (name, v) in ["extent x", "extent y", "extent z"].into_iter().zip(extent) {
                    positive(name, v)?;
                }
                mesh_box(extent, size)
            }
            SolidShape::Sphere { radius } => {
                positive("radius", radius)?;
                not_coarser(size, "radius", radius)?;
                self.stuffed(size, [radius, radius, 2.0 * radius])
            }
            SolidShape::Ellipsoid { radii } => {
                for (name, v) in ["radius x", "radius y", "radius z"].into_iter().zip(radii) {
                    positive(name, v)?;
                }
                not_coarser(size, "radius", radii[0].min(radii[1]).min(radii[2]))?;
                self.stuffed(size, [radii[0], radii[1], 2.0 * radii[2]])
            }
            SolidShape::Torus { radius, tube } => {
                positive("radius", radius)?;
                positive("tube", tube)?;
                if tube >= radius {
                    return Err(TetMeshError::InvalidParameter {
                        name: "tube",
                        value: tube,
                        why: "the tube radius must be smaller than the ring radius",
                    });
                }
                not_coarser(size, "tube", tube)?;
                let r = radius + tube;
                self.stuffed(size, [r, r, 2.0 * tube])
            }
            SolidShape::Cylinder { radius, height } => {
                positive("radius", radius)?;
                positive("height", height)?;
                mesh_extruded(radius, radius, height, size)
            }
            SolidShape::Frustum {
                bottom_radius,
                top_radius,
                height,
            } => {
                positive("bottom radius", bottom_radius)?;
                positive("top radius", top_radius)?;
                positive("height", height)?;
                mesh_extruded(bottom_radius, top_radius, height, size)
            }
        }
    }

    /// Stuffs a curved solid whose bounding box is [−hx, hx] × [−hy, hy] × [0, z_top]. The
    /// lattice has a vertex at a lowest point of the solid (the south pole of spheres and
    /// ellipsoids, a point of the bottom circle of a torus), which lies exactly on the
    /// surface, so the mesh touches z = 0 there.
    fn stuffed(&self, size: f64, [hx, hy, z_top]: [f64; 3]) -> Result<TetMesh3d, TetMeshError> {
        let f = self.implicit().ok_or(TetMeshError::InvalidParameter {
            name: "shape",
            value: 0.0,
            why: "this solid has flat faces and is not meshed by isosurface stuffing",
        })?;
        let anchor = match *self {
            SolidShape::Torus { radius, .. } => Point3::new(radius, 0.0, 0.0),
            _ => Point3::origin(),
        };
        stuff(
            &*f,
            Point3::new(-hx, -hy, 0.0),
            Point3::new(hx, hy, z_top),
            anchor,
            size,
            self.volume(),
        )
    }
}

/// Cylinder (`r1 == r2`) or frustum: a disk triangulated at `size`, extruded in layers of
/// thickness at most `size`, each layer scaled to its radius. The disk has the geometric
/// mean radius √(r1 r2), so the triangles of the bottom and the top layers are off the
/// target size by the same factor.
fn mesh_extruded(r1: f64, r2: f64, height: f64, size: f64) -> Result<TetMesh3d, TetMeshError> {
    let r_ref = if r1 == r2 { r1 } else { (r1 * r2).sqrt() };
    let r_max = r1.max(r2);
    let layers_estimate = (height / size).ceil();
    let tris_estimate = PI * r_max * r_max / (3f64.sqrt() / 4.0 * size * size) + 2.0 * PI * r_max / size;
    check_count("extruded solid", 3.0 * tris_estimate * layers_estimate)?;
    let opts = MeshOptions {
        size,
        boundary_size: None,
        min_angle_deg: SECTION_MIN_ANGLE_DEG,
    };
    let section = Shape::Disk { radius: r_ref }.mesh(&opts)?;
    let nz = divisions(height, size);
    let n2 = section.num_vertices();
    let mut vertices = Vec::with_capacity(n2 * (nz + 1));
    for k in 0..=nz {
        let s = k as f64 / nz as f64;
        let z = height * s;
        let r = if k == 0 {
            r1
        } else if k == nz {
            r2
        } else {
            r1 + (r2 - r1) * s
        };
        let scale = r / r_ref;
        for p in section.vertices() {
            vertices.push(Point3::new(p.x * scale, p.y * scale, z));
        }
    }
    let mut tets = Vec::with_capacity(3 * section.num_triangles() * nz);
    for k in 0..nz {
        let (lo, hi) = (k * n2, (k + 1) * n2);
        for tri in section.triangles() {
            let mut t = *tri;
            t.sort_unstable();
            let [a, b, c] = t;
            // Quadrilateral a b: diagonal a–b'; b c: b–c'; a c: a–c' (from the smallest
            // index of each quadrilateral), which these three tetrahedra realise.
            tets.push([lo + a, lo + b, lo + c, hi + c]);
            tets.push([lo + a, lo + b, hi + b, hi + c]);
            tets.push([lo + a, hi + a, hi + b, hi + c]);
        }
    }
    TetMesh3d::new(vertices, tets)
}

/// The six Kuhn tetrahedra of the unit cube, as corner indices `dx + 2 dy + 4 dz`: one per
/// axis permutation, each a monotone path from corner 0 to corner 7.
const KUHN: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

fn mesh_box(extent: [f64; 3], size: f64) -> Result<TetMesh3d, TetMeshError> {
    let n = extent.map(|e| (e / size).ceil());
    check_count("box", 6.0 * n[0] * n[1] * n[2])?;
    let [nx, ny, nz] = [0, 1, 2].map(|k| divisions(extent[k], size));
    let id = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
    let coord = |i: usize, count: usize, e: f64| e * (i as f64 / count as f64 - 0.5);
    let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        // z from the exact layer fraction so the top and bottom are exactly flat.
        let z = extent[2] * k as f64 / nz as f64;
        for j in 0..=ny {
            for i in 0..=nx {
                vertices.push(Point3::new(coord(i, nx, extent[0]), coord(j, ny, extent[1]), z));
            }
        }
    }
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let corner = |c: usize| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for t in KUHN {
                    tets.push(t.map(corner));
                }
            }
        }
    }
    TetMesh3d::new(vertices, tets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_is_six_kuhn_tets() {
        let m = SolidShape::Box { extent: [1.0; 3] }.mesh(1.0).unwrap();
        assert_eq!(m.num_tets(), 6);
        assert!((m.volume() - 1.0).abs() < 1e-14);
        assert_eq!(m.surface_triangles().len(), 12);
        let q = m.quality();
        assert!((q.min_dihedral_deg - 45.0).abs() < 1e-9, "{q:?}");
        assert!((q.max_dihedral_deg - 90.0).abs() < 1e-9, "{q:?}");
    }
}
