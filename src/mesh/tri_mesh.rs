//! [`TriMesh2d`]: a validated planar mesh of 3-node triangles with ordered boundary loops.

use std::collections::HashMap;

use nalgebra::Point2;

use super::error::MeshError;
use super::geometry::{bounding_box as bbox, ensure_no_crossing, orient2d, polygon_signed_area};

/// One closed boundary loop of a [`TriMesh2d`], in traversal order.
///
/// The outer loop runs counter-clockwise and holes clockwise, so the object is always on the
/// left of the direction of travel. The loop starts at its lowest vertex index.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryLoop {
    /// Vertex indices in traversal order (the closing edge runs from the last back to the first).
    pub nodes: Vec<usize>,
    /// Arc length from `nodes[0]` to each node along the loop; `arc_length[0] == 0`.
    pub arc_length: Vec<f64>,
    /// Total length of the closed loop.
    pub length: f64,
    /// Signed area enclosed by the loop (positive for the counter-clockwise outer loop).
    pub signed_area: f64,
}

impl BoundaryLoop {
    /// Whether the loop runs counter-clockwise (true for the outer loop, false for holes).
    pub fn is_ccw(&self) -> bool {
        self.signed_area > 0.0
    }

    /// Number of nodes (equal to the number of edges) of the loop.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// A loop is never empty once built; provided for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The neighbours of the loop node at position `i`: (previous, next) vertex indices.
    pub fn neighbours(&self, i: usize) -> (usize, usize) {
        let n = self.nodes.len();
        (self.nodes[(i + n - 1) % n], self.nodes[(i + 1) % n])
    }
}

/// Where a vertex sits on the boundary: loop index and position in that loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundaryPosition {
    pub loop_index: usize,
    pub position: usize,
}

/// A connected planar triangle mesh (3-node triangles, "Tri3") that passed validation:
/// finite coordinates, every vertex used, no coincident vertices, counter-clockwise
/// triangles of positive area, manifold edges and vertices, one outer boundary loop and any
/// number of holes, no boundary self-intersection.
#[derive(Debug, Clone)]
pub struct TriMesh2d {
    vertices: Vec<Point2<f64>>,
    triangles: Vec<[usize; 3]>,
    loops: Vec<BoundaryLoop>,
    boundary_lookup: HashMap<usize, BoundaryPosition>,
}

/// Relative tolerance used to decide that two vertices coincide or a triangle is flat.
const REL_TOL: f64 = 1e-10;

impl TriMesh2d {
    /// Builds and validates a mesh. Triangles must be counter-clockwise.
    pub fn new(vertices: Vec<Point2<f64>>, triangles: Vec<[usize; 3]>) -> Result<Self, MeshError> {
        validate_basic(&vertices, &triangles)?;
        let loops = boundary_loops(&vertices, &triangles)?;
        let mut boundary_lookup = HashMap::new();
        for (li, l) in loops.iter().enumerate() {
            for (pos, &v) in l.nodes.iter().enumerate() {
                boundary_lookup.insert(
                    v,
                    BoundaryPosition {
                        loop_index: li,
                        position: pos,
                    },
                );
            }
        }
        Ok(Self {
            vertices,
            triangles,
            loops,
            boundary_lookup,
        })
    }

    /// Builds a mesh from raw data as files store it: drops vertices no triangle uses and, if
    /// every triangle is clockwise (a file written with the opposite convention), flips them
    /// all. Mixed orientations are still an error.
    pub fn from_raw(vertices: Vec<Point2<f64>>, triangles: Vec<[usize; 3]>) -> Result<Self, MeshError> {
        if vertices.is_empty() || triangles.is_empty() {
            return Err(MeshError::Empty {
                vertices: vertices.len(),
                triangles: triangles.len(),
            });
        }
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v >= vertices.len() {
                    return Err(MeshError::IndexOutOfRange {
                        triangle: t,
                        vertex: v,
                        count: vertices.len(),
                    });
                }
            }
        }
        let mut used = vec![usize::MAX; vertices.len()];
        let mut compact = Vec::new();
        let mut tris = triangles;
        for tri in tris.iter_mut() {
            for v in tri.iter_mut() {
                if used[*v] == usize::MAX {
                    used[*v] = compact.len();
                    compact.push(vertices[*v]);
                }
                *v = used[*v];
            }
        }
        // Keep the original relative order of the vertices that survive.
        let mut order: Vec<usize> = (0..vertices.len()).filter(|&v| used[v] != usize::MAX).collect();
        order.sort_unstable();
        let mut remap = vec![0usize; compact.len()];
        let mut verts = Vec::with_capacity(compact.len());
        for (new, &old) in order.iter().enumerate() {
            remap[used[old]] = new;
            verts.push(vertices[old]);
        }
        for tri in tris.iter_mut() {
            for v in tri.iter_mut() {
                *v = remap[*v];
            }
        }
        let all_cw = tris
            .iter()
            .all(|t| orient2d(&verts[t[0]], &verts[t[1]], &verts[t[2]]) < 0.0);
        if all_cw {
            for t in tris.iter_mut() {
                t.swap(1, 2);
            }
        }
        Self::new(verts, tris)
    }

    /// Vertex positions.
    pub fn vertices(&self) -> &[Point2<f64>] {
        &self.vertices
    }

    /// Triangles as counter-clockwise vertex index triples.
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// Number of vertices `n` (the stiffness matrix is 2n × 2n).
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Boundary loops: the outer (counter-clockwise) loop first, then the holes (clockwise),
    /// largest first.
    pub fn loops(&self) -> &[BoundaryLoop] {
        &self.loops
    }

    /// Total number of boundary vertices `m` over all loops.
    pub fn num_boundary_vertices(&self) -> usize {
        self.loops.iter().map(|l| l.len()).sum()
    }

    /// Where vertex `v` sits on the boundary, if it does.
    pub fn boundary_position(&self, v: usize) -> Option<BoundaryPosition> {
        self.boundary_lookup.get(&v).copied()
    }

    /// Signed area of triangle `t` (positive: all triangles are counter-clockwise).
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangles[t];
        0.5 * orient2d(&self.vertices[a], &self.vertices[b], &self.vertices[c])
    }

    /// Total area of the mesh.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Area centroid of the mesh.
    pub fn centroid(&self) -> Point2<f64> {
        let mut c = nalgebra::Vector2::zeros();
        let mut a_sum = 0.0;
        for (t, tri) in self.triangles.iter().enumerate() {
            let a = self.triangle_area(t);
            let g =
                (self.vertices[tri[0]].coords + self.vertices[tri[1]].coords + self.vertices[tri[2]].coords)
                    / 3.0;
            c += g * a;
            a_sum += a;
        }
        Point2::from(c / a_sum)
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bounding_box(&self) -> (Point2<f64>, Point2<f64>) {
        bbox(&self.vertices)
    }

    /// The boundary vertex nearest to `p` (over all loops), with its distance.
    pub fn nearest_boundary_vertex(&self, p: &Point2<f64>) -> (usize, f64) {
        let mut best = (usize::MAX, f64::INFINITY);
        for l in &self.loops {
            for &v in &l.nodes {
                let d = (self.vertices[v] - p).norm();
                if d < best.1 {
                    best = (v, d);
                }
            }
        }
        best
    }

    /// A copy of this mesh with every vertex moved by `displacement` (2 entries per vertex),
    /// unvalidated geometry for drawing; use [`TriMesh2d::new`] to check it.
    pub fn displaced_vertices(&self, displacement: &[f64], scale: f64) -> Vec<Point2<f64>> {
        self.vertices
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Point2::new(
                    p.x + scale * displacement[2 * i],
                    p.y + scale * displacement[2 * i + 1],
                )
            })
            .collect()
    }
}

fn validate_basic(vertices: &[Point2<f64>], triangles: &[[usize; 3]]) -> Result<(), MeshError> {
    if vertices.is_empty() || triangles.is_empty() {
        return Err(MeshError::Empty {
            vertices: vertices.len(),
            triangles: triangles.len(),
        });
    }
    for (i, p) in vertices.iter().enumerate() {
        if !p.x.is_finite() || !p.y.is_finite() {
            return Err(MeshError::NonFiniteCoordinate {
                vertex: i,
                x: p.x,
                y: p.y,
            });
        }
    }
    let n = vertices.len();
    for (t, tri) in triangles.iter().enumerate() {
        for &v in tri {
            if v >= n {
                return Err(MeshError::IndexOutOfRange {
                    triangle: t,
                    vertex: v,
                    count: n,
                });
            }
        }
    }
    // Element areas: zero (flat or repeated vertex) and inverted.
    for (t, tri) in triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| vertices[v]);
        let twice = orient2d(&a, &b, &c);
        let longest = (b - a)
            .norm_squared()
            .max((c - b).norm_squared())
            .max((a - c).norm_squared());
        let area = 0.5 * twice;
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || twice.abs() <= REL_TOL * longest {
            return Err(MeshError::ZeroAreaTriangle {
                triangle: t,
                vertices: *tri,
                area,
            });
        }
        if twice < 0.0 {
            return Err(MeshError::InvertedTriangle {
                triangle: t,
                vertices: *tri,
                area,
            });
        }
    }
    // Unreferenced vertices.
    let mut used = vec![false; n];
    for tri in triangles {
        for &v in tri {
            used[v] = true;
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return Err(MeshError::UnreferencedVertex {
            vertex: v,
            x: vertices[v].x,
            y: vertices[v].y,
        });
    }
    // Coincident vertices, by hashing into cells of the tolerance size.
    let (lo, hi) = bbox(vertices);
    let diag = (hi - lo).norm().max(f64::MIN_POSITIVE);
    let tol = REL_TOL * diag;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::with_capacity(n);
    for (i, p) in vertices.iter().enumerate() {
        let cx = ((p.x - lo.x) / tol).floor() as i64;
        let cy = ((p.y - lo.y) / tol).floor() as i64;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(list) = grid.get(&(cx + dx, cy + dy)) {
                    for &j in list {
                        if (vertices[j] - p).norm() <= tol {
                            return Err(MeshError::DuplicateVertex {
                                first: j,
                                second: i,
                                x: p.x,
                                y: p.y,
                            });
                        }
                    }
                }
            }
        }
        grid.entry((cx, cy)).or_default().push(i);
    }
    // Edge manifoldness: sort the undirected edges and count.
    let mut edges: Vec<(usize, usize, bool, usize)> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), a < b, t));
        }
    }
    edges.sort_unstable();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        let count = j - i;
        if count > 2 || (count == 2 && edges[i].2 == edges[i + 1].2) {
            return Err(MeshError::NonManifoldEdge {
                a: edges[i].0,
                b: edges[i].1,
                count,
                first_triangle: edges[i].3,
            });
        }
        i = j;
    }
    // Connectivity through shared vertices (union-find).
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for tri in triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, tri[0]), find(&mut parent, tri[k]));
            if a != b {
                parent[a] = b;
            }
        }
    }
    let components = (0..n).filter(|&v| find(&mut parent, v) == v).count();
    if components > 1 {
        return Err(MeshError::Disconnected { components });
    }
    Ok(())
}

fn boundary_loops(
    vertices: &[Point2<f64>],
    triangles: &[[usize; 3]],
) -> Result<Vec<BoundaryLoop>, MeshError> {
    // Directed edges used once are boundary edges; with CCW triangles they run with the object
    // on their left.
    let mut directed: Vec<(usize, usize)> = Vec::with_capacity(3 * triangles.len());
    for tri in triangles {
        for k in 0..3 {
            directed.push((tri[k], tri[(k + 1) % 3]));
        }
    }
    let mut keyed: Vec<(usize, usize, usize, usize)> = directed
        .iter()
        .map(|&(a, b)| (a.min(b), a.max(b), a, b))
        .collect();
    keyed.sort_unstable();
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut i = 0;
    while i < keyed.len() {
        let mut j = i + 1;
        while j < keyed.len() && keyed[j].0 == keyed[i].0 && keyed[j].1 == keyed[i].1 {
            j += 1;
        }
        if j - i == 1 {
            let (_, _, a, b) = keyed[i];
            if next.insert(a, b).is_some() {
                return Err(MeshError::NonManifoldVertex {
                    vertex: a,
                    x: vertices[a].x,
                    y: vertices[a].y,
                });
            }
        }
        i = j;
    }
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut visited: HashMap<usize, bool> = HashMap::with_capacity(next.len());
    let mut loops = Vec::new();
    for &s in &starts {
        if visited.contains_key(&s) {
            continue;
        }
        let mut nodes = vec![s];
        visited.insert(s, true);
        let mut cur = next[&s];
        while cur != s {
            if visited.contains_key(&cur) {
                return Err(MeshError::NonManifoldVertex {
                    vertex: cur,
                    x: vertices[cur].x,
                    y: vertices[cur].y,
                });
            }
            visited.insert(cur, true);
            nodes.push(cur);
            cur = match next.get(&cur) {
                Some(&c) => c,
                None => {
                    return Err(MeshError::NonManifoldVertex {
                        vertex: cur,
                        x: vertices[cur].x,
                        y: vertices[cur].y,
                    });
                }
            };
        }
        let pts: Vec<Point2<f64>> = nodes.iter().map(|&v| vertices[v]).collect();
        let signed_area = polygon_signed_area(&pts);
        let mut arc_length = Vec::with_capacity(nodes.len());
        let mut acc = 0.0;
        for k in 0..nodes.len() {
            arc_length.push(acc);
            acc += (pts[(k + 1) % pts.len()] - pts[k]).norm();
        }
        loops.push(BoundaryLoop {
            nodes,
            arc_length,
            length: acc,
            signed_area,
        });
    }
    let outer = loops.iter().filter(|l| l.signed_area > 0.0).count();
    if outer != 1 {
        return Err(MeshError::MultipleOuterLoops { count: outer });
    }
    // Outer loop first, then holes by decreasing enclosed area.
    loops.sort_by(|a, b| {
        (b.signed_area > 0.0)
            .cmp(&(a.signed_area > 0.0))
            .then(b.signed_area.abs().total_cmp(&a.signed_area.abs()))
    });
    let pts: Vec<Vec<Point2<f64>>> = loops
        .iter()
        .map(|l| l.nodes.iter().map(|&v| vertices[v]).collect())
        .collect();
    let refs: Vec<&[Point2<f64>]> = pts.iter().map(|p| p.as_slice()).collect();
    ensure_no_crossing(&refs)?;
    Ok(loops)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    fn unit_square() -> (Vec<Point2<f64>>, Vec<[usize; 3]>) {
        (
            vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn square_boundary_is_one_ccw_loop() {
        let (v, t) = unit_square();
        let m = TriMesh2d::new(v, t).unwrap();
        assert_eq!(m.loops().len(), 1);
        let l = &m.loops()[0];
        assert!(l.is_ccw());
        assert_eq!(l.nodes, vec![0, 1, 2, 3]);
        assert!((l.length - 4.0).abs() < 1e-14);
        assert_eq!(l.arc_length, vec![0.0, 1.0, 2.0, 3.0]);
        assert!((m.area() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn from_raw_flips_all_clockwise_and_drops_unused() {
        let v = vec![p(0., 0.), p(9., 9.), p(1., 0.), p(1., 1.), p(0., 1.)];
        let t = vec![[0, 3, 2], [0, 4, 3]];
        let m = TriMesh2d::from_raw(v, t).unwrap();
        assert_eq!(m.num_vertices(), 4);
        assert!(m.triangle_area(0) > 0.0 && m.triangle_area(1) > 0.0);
    }
}
