//! Tetrahedral meshes of solids bounded by a closed triangle surface (as read from OBJ, STL
//! or PLY): the surface is checked and oriented, then its interior is meshed by isosurface
//! stuffing with parry3d's signed distance (inside/outside by the angle-weighted
//! pseudo-normals of the oriented surface).

use std::collections::{HashMap, VecDeque};

use nalgebra::Point3;
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};

use super::TetMesh3d;
use super::solid::positive;
use super::stuffing::stuff;
use super::tet_error::TetMeshError;
use super::tet_mesh::{bounding_box, check_closed_manifold, check_finite, check_indices, count_components};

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
        if vertices.is_empty() || triangles.is_empty() {
            return Err(TetMeshError::Empty {
                vertices: vertices.len(),
                elements: triangles.len(),
            });
        }
        check_finite(vertices)?;
        check_indices(vertices.len(), triangles.iter().map(|t| t.as_slice()))?;
        let (verts, tris) = weld(vertices, triangles);
        for (t, tri) in tris.iter().enumerate() {
            let [a, b, c] = tri.map(|v| verts[v]);
            let twice = (b - a).cross(&(c - a)).norm();
            let longest = (b - a)
                .norm_squared()
                .max((c - b).norm_squared())
                .max((a - c).norm_squared());
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || twice <= 1e-10 * longest {
                return Err(TetMeshError::ZeroAreaTriangle {
                    triangle: t,
                    vertices: triangles[t],
                    area: 0.5 * twice,
                });
            }
        }
        let mut tris = orient(&tris)?;
        check_closed_manifold(&verts, &tris)?;
        let components = count_components(verts.len(), &tris);
        if components > 1 {
            return Err(TetMeshError::Disconnected { components });
        }
        let mut volume: f64 = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| verts[v].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum();
        let (lo, hi) = bounding_box(&verts);
        if volume.abs() <= 1e-12 * (hi - lo).norm().powi(3) {
            return Err(TetMeshError::BadSurface {
                why: "encloses no volume",
            });
        }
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

    /// Meshes the enclosed solid by isosurface stuffing at lattice spacing `size`, the sign
    /// and distance from parry3d's point projection on the surface. The lattice has a plane
    /// of vertices at the lowest z of the surface, and nodes within 1e-9 `size` of that
    /// plane are put exactly on it, so a flat base stays in its plane; sharp edges and
    /// corners are rounded off at the scale of `size`.
    pub fn mesh(&self, size: f64) -> Result<TetMesh3d, TetMeshError> {
        positive("size", size)?;
        let (lo, hi) = self.bounding_box();
        let smallest = (hi - lo).min();
        if size > 0.5 * smallest {
            return Err(TetMeshError::InvalidParameter {
                name: "size",
                value: size,
                why: "the element size must be at most half the smallest extent of the surface",
            });
        }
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
        let tm =
            TriMesh::with_flags(pv, pi, TriMeshFlags::ORIENTED).map_err(|_| TetMeshError::BadSurface {
                why: "was refused by parry3d's triangle mesh builder",
            })?;
        let f = move |p: &Point3<f64>| {
            let q = PVector::new(p.x, p.y, p.z);
            let proj = tm.project_local_point(q, false);
            let d = (q - proj.point).length();
            if proj.is_inside { -d } else { d }
        };
        let anchor = Point3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z);
        let m = stuff(&f, lo, hi, anchor, size, self.volume)?;
        // Nodes the root finder left a rounding error away from the lowest plane go onto it.
        let tol = 1e-9 * size;
        if m.vertices()
            .iter()
            .all(|p| p.z >= lo.z && (p.z > lo.z + tol || p.z == lo.z))
        {
            return Ok(m);
        }
        let snapped = m
            .vertices()
            .iter()
            .map(|p| {
                if p.z < lo.z + tol {
                    Point3::new(p.x, p.y, lo.z)
                } else {
                    *p
                }
            })
            .collect();
        TetMesh3d::new(snapped, m.tets().to_vec())
    }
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

/// Drops unused vertices and merges coincident ones (within 1e-10 of the diagonal).
fn weld(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> (Vec<Point3<f64>>, Vec<[usize; 3]>) {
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
