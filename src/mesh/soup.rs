//! Triangle surfaces as scans and exports come (holes, flipped or duplicated triangles,
//! overlapping shells): repaired as far as that goes without guessing, with what was wrong
//! counted, and meshed by graded stuffing with the generalized winding number.

use std::collections::{HashMap, VecDeque};

use nalgebra::Point3;

use super::TetMesh3d;
use super::graded::GradedReport;
use super::surface::{ClosedSurface, checked_and_welded, degenerate, enclosed_volume};
use super::tet_error::TetMeshError;
use super::tet_mesh::count_components;

/// What was wrong with a triangle surface that is not one closed, oriented manifold, as
/// [`TriangleSoup::new`] found and repaired it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SurfaceDefects {
    /// Zero-area triangles, dropped.
    pub degenerate: usize,
    /// Triangles on the same three vertices as an earlier one, dropped.
    pub duplicated: usize,
    /// Triangles turned to agree with their neighbours and face outward.
    pub flipped: usize,
    /// Edges with only one triangle.
    pub open_edges: usize,
    /// Loops of open edges.
    pub holes: usize,
    /// Edges with more than two triangles.
    pub nonmanifold_edges: usize,
    /// Edge-connected pieces of the surface.
    pub pieces: usize,
}

impl SurfaceDefects {
    /// Whether nothing was wrong.
    pub fn is_clean(&self) -> bool {
        self.degenerate == 0
            && self.duplicated == 0
            && self.flipped == 0
            && self.open_edges == 0
            && self.nonmanifold_edges == 0
            && self.pieces <= 1
    }
}

impl std::fmt::Display for SurfaceDefects {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if self.holes > 0 || self.open_edges > 0 {
            parts.push(format!("{} holes ({} open edges)", self.holes, self.open_edges));
        }
        for (n, what) in [
            (self.flipped, "flipped triangles"),
            (self.duplicated, "duplicated triangles"),
            (self.degenerate, "zero-area triangles"),
            (self.nonmanifold_edges, "edges with more than two triangles"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        if self.pieces > 1 {
            parts.push(format!("{} separate pieces", self.pieces));
        }
        if parts.is_empty() {
            write!(f, "a closed manifold surface")
        } else {
            write!(f, "{}", parts.join(", "))
        }
    }
}

/// A triangle surface as scans and exports come — with small holes, flipped or duplicated
/// triangles, overlapping shells — repaired as far as it can be without guessing (welded,
/// zero-area and duplicated triangles dropped, orientations made to agree and face outward)
/// and meshed with inside decided by the generalized winding number
/// ([`super::winding`]).
#[derive(Debug, Clone)]
pub struct TriangleSoup {
    faces: ClosedSurface,
    defects: SurfaceDefects,
}

impl TriangleSoup {
    /// Repairs a triangle surface (see the type). Errors only where there is nothing to mesh:
    /// no triangles, non-finite coordinates, indices out of range, no enclosed volume.
    pub fn new(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> Result<Self, TetMeshError> {
        let (verts, welded) = checked_and_welded(vertices, triangles)?;
        let mut defects = SurfaceDefects::default();
        let mut seen = std::collections::HashSet::new();
        let mut tris: Vec<[usize; 3]> = Vec::with_capacity(welded.len());
        for tri in welded {
            if degenerate(&verts, &tri).is_some() {
                defects.degenerate += 1;
                continue;
            }
            let mut key = tri;
            key.sort_unstable();
            if !seen.insert(key) {
                defects.duplicated += 1;
                continue;
            }
            tris.push(tri);
        }
        if tris.is_empty() {
            return Err(TetMeshError::BadSurface {
                why: "has no triangle of non-zero area",
            });
        }
        let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                by_edge.entry((a.min(b), a.max(b))).or_default().push(t);
            }
        }
        // Orientation: a walk across edges with exactly two triangles; each piece then faces
        // outward by its signed volume.
        let input = tris.clone();
        let has_directed =
            |tri: &[usize; 3], a: usize, b: usize| (0..3).any(|k| tri[k] == a && tri[(k + 1) % 3] == b);
        let mut piece = vec![usize::MAX; tris.len()];
        let mut pieces = 0;
        for seed in 0..tris.len() {
            if piece[seed] != usize::MAX {
                continue;
            }
            piece[seed] = pieces;
            let mut members = vec![seed];
            let mut queue = VecDeque::from([seed]);
            while let Some(t) = queue.pop_front() {
                let tri = tris[t];
                for k in 0..3 {
                    let (a, b) = (tri[k], tri[(k + 1) % 3]);
                    let around = &by_edge[&(a.min(b), a.max(b))];
                    for &u in around {
                        if u == t || piece[u] != usize::MAX {
                            continue;
                        }
                        if around.len() == 2 && has_directed(&tris[u], a, b) {
                            tris[u].swap(1, 2);
                        }
                        piece[u] = pieces;
                        members.push(u);
                        queue.push_back(u);
                    }
                }
            }
            let signed: f64 = members
                .iter()
                .map(|&t| {
                    let [a, b, c] = tris[t].map(|v| verts[v].coords);
                    a.dot(&b.cross(&c))
                })
                .sum();
            if signed < 0.0 {
                for &t in &members {
                    tris[t].swap(1, 2);
                }
            }
            pieces += 1;
        }
        defects.pieces = pieces;
        defects.flipped = tris.iter().zip(&input).filter(|(a, b)| a != b).count();
        // Open edges and the loops they form.
        let open: Vec<(usize, usize)> = by_edge
            .iter()
            .filter(|(_, ts)| ts.len() == 1)
            .map(|(e, _)| *e)
            .collect();
        defects.open_edges = open.len();
        defects.nonmanifold_edges = by_edge.values().filter(|ts| ts.len() > 2).count();
        let mut boundary_vertices: Vec<usize> = open.iter().flat_map(|e| [e.0, e.1]).collect();
        boundary_vertices.sort_unstable();
        boundary_vertices.dedup();
        let slot: HashMap<usize, usize> = boundary_vertices
            .iter()
            .enumerate()
            .map(|(i, &v)| (v, i))
            .collect();
        let boundary_tris: Vec<[usize; 2]> = open.iter().map(|e| [slot[&e.0], slot[&e.1]]).collect();
        defects.holes = count_components(boundary_vertices.len(), &boundary_tris);
        let volume = enclosed_volume(&verts, &tris)?;
        Ok(Self {
            faces: ClosedSurface::unchecked(verts, tris, volume.abs()),
            defects,
        })
    }

    /// What was wrong with the surface.
    pub fn defects(&self) -> &SurfaceDefects {
        &self.defects
    }

    /// The repaired triangles: welded vertices, triangles facing outward where they could
    /// be made to agree (not a closed surface).
    pub fn faces(&self) -> (&[Point3<f64>], &[[usize; 3]]) {
        (self.faces.vertices(), self.faces.triangles())
    }

    /// The volume the repaired triangles enclose by the divergence theorem (approximate
    /// where there are holes or overlaps).
    pub fn volume(&self) -> f64 {
        self.faces.volume()
    }

    /// The bounding box of the vertices.
    pub fn bounding_box(&self) -> (Point3<f64>, Point3<f64>) {
        self.faces.bounding_box()
    }

    /// The centre of mass by the divergence theorem (approximate, as [`Self::volume`]).
    pub fn centroid(&self) -> Point3<f64> {
        self.faces.centroid()
    }

    /// The same soup under the similarity `sim`.
    pub fn similar(&self, sim: &nalgebra::Similarity3<f64>) -> Self {
        Self {
            faces: self.faces.similar(sim),
            defects: self.defects,
        }
    }

    /// The default element size ([`ClosedSurface::default_size`] of the enclosed volume).
    pub fn default_size(&self) -> f64 {
        self.faces.default_size()
    }

    /// Graded isosurface stuffing ([`ClosedSurface::mesh_graded`]) with inside decided by the
    /// winding number of the triangles.
    pub fn mesh_graded(
        &self,
        size: f64,
        min_size: Option<f64>,
    ) -> Result<(TetMesh3d, GradedReport), TetMeshError> {
        self.faces.graded(size, min_size, true)
    }
}
