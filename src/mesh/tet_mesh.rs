//! [`TetMesh3d`]: a validated mesh of 4-node tetrahedra ("Tet4") with its boundary surface.

use std::collections::HashMap;

/// A fast, deterministic hasher for the validation's integer keys (foldhash, fixed seed).
type FastMap<K, V> = HashMap<K, V, foldhash::fast::FixedState>;

use nalgebra::{Isometry3, Point3, Vector3};

use super::tet_error::TetMeshError;

/// Relative tolerance used to decide that two vertices coincide or a tetrahedron is flat.
const REL_TOL: f64 = 1e-10;

/// The local vertex triples of the four faces of a positively oriented tetrahedron
/// `[p0, p1, p2, p3]`, each counter-clockwise seen from outside (outward normal).
pub const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Six times the signed volume of the tetrahedron `a b c d`: det[b − a, c − a, d − a],
/// positive when `d` lies on the side of the triangle `a b c` its counter-clockwise normal
/// points to.
pub fn orient3d(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, d: &Point3<f64>) -> f64 {
    (b - a).cross(&(c - a)).dot(&(d - a))
}

/// A connected mesh of 4-node tetrahedra that passed validation: finite coordinates, every
/// vertex used, no coincident vertices, tetrahedra of non-zero volume stored positively
/// oriented (det[p1 − p0, p2 − p0, p3 − p0] > 0), every face shared by at most two
/// tetrahedra lying on opposite sides of it, and a boundary surface that is a closed
/// 2-manifold (every surface edge borders exactly two surface triangles, the triangles at
/// every surface vertex form one fan).
///
/// The boundary surface is stored as outward-oriented triangles (counter-clockwise seen
/// from outside), with its vertices and edges for drawing.
#[derive(Debug, Clone)]
pub struct TetMesh3d {
    vertices: Vec<Point3<f64>>,
    tets: Vec<[usize; 4]>,
    surface_triangles: Vec<[usize; 3]>,
    surface_tet: Vec<usize>,
    surface_nodes: Vec<usize>,
    surface_edges: Vec<[usize; 2]>,
    is_surface: Vec<bool>,
}

impl TetMesh3d {
    /// Builds and validates a mesh. Tetrahedra of negative orientation are re-ordered (their
    /// last two vertices swapped) so that every stored tetrahedron is positively oriented.
    pub fn new(vertices: Vec<Point3<f64>>, tets: Vec<[usize; 4]>) -> Result<Self, TetMeshError> {
        let mut tets = tets;
        validate_elements(&vertices, &mut tets)?;
        let surface = extract_surface(&tets)?;
        let surface_triangles: Vec<[usize; 3]> = surface.iter().map(|s| s.0).collect();
        let surface_tet: Vec<usize> = surface.iter().map(|s| s.1).collect();
        check_closed_manifold(&vertices, &surface_triangles)?;
        check_connected(vertices.len(), &tets)?;
        let mut is_surface = vec![false; vertices.len()];
        for t in &surface_triangles {
            for &v in t {
                is_surface[v] = true;
            }
        }
        let surface_nodes = (0..vertices.len()).filter(|&v| is_surface[v]).collect();
        let mut surface_edges: Vec<[usize; 2]> = surface_triangles
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
            .filter(|(a, b)| a < b)
            .map(|(a, b)| [a, b])
            .collect();
        surface_edges.sort_unstable();
        Ok(Self {
            vertices,
            tets,
            surface_triangles,
            surface_tet,
            surface_nodes,
            surface_edges,
            is_surface,
        })
    }

    /// Builds a mesh from raw data as files store it: drops the vertices no tetrahedron uses
    /// (keeping the others in their order), then validates with [`TetMesh3d::new`].
    pub fn from_raw(vertices: Vec<Point3<f64>>, tets: Vec<[usize; 4]>) -> Result<Self, TetMeshError> {
        if vertices.is_empty() || tets.is_empty() {
            return Err(TetMeshError::Empty {
                vertices: vertices.len(),
                elements: tets.len(),
            });
        }
        check_indices(vertices.len(), tets.iter().map(|t| t.as_slice()))?;
        let mut new_index = vec![usize::MAX; vertices.len()];
        for t in &tets {
            for &v in t {
                new_index[v] = 0;
            }
        }
        let mut kept = Vec::with_capacity(vertices.len());
        for (v, slot) in new_index.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = kept.len();
                kept.push(vertices[v]);
            }
        }
        let tets = tets.into_iter().map(|t| t.map(|v| new_index[v])).collect();
        Self::new(kept, tets)
    }

    /// Vertex positions.
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// Tetrahedra as positively oriented vertex index quadruples.
    pub fn tets(&self) -> &[[usize; 4]] {
        &self.tets
    }

    /// Number of vertices `n` (the 3D stiffness matrix is 3n × 3n).
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of tetrahedra.
    pub fn num_tets(&self) -> usize {
        self.tets.len()
    }

    /// The four corners of tetrahedron `t`.
    pub fn tet_points(&self, t: usize) -> [Point3<f64>; 4] {
        self.tets[t].map(|v| self.vertices[v])
    }

    /// Volume of tetrahedron `t` (positive: all tetrahedra are positively oriented).
    pub fn tet_volume(&self, t: usize) -> f64 {
        let [a, b, c, d] = self.tet_points(t);
        orient3d(&a, &b, &c, &d) / 6.0
    }

    /// Total volume of the mesh.
    pub fn volume(&self) -> f64 {
        (0..self.tets.len()).map(|t| self.tet_volume(t)).sum()
    }

    /// Volume centroid of the mesh (the centre of mass of a homogeneous body).
    pub fn centroid(&self) -> Point3<f64> {
        let mut c = Vector3::zeros();
        let mut v_sum = 0.0;
        for t in 0..self.tets.len() {
            let p = self.tet_points(t);
            let v = self.tet_volume(t);
            c += (p[0].coords + p[1].coords + p[2].coords + p[3].coords) * (v / 4.0);
            v_sum += v;
        }
        Point3::from(c / v_sum)
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bounding_box(&self) -> (Point3<f64>, Point3<f64>) {
        bounding_box(&self.vertices)
    }

    /// The boundary surface: triangles counter-clockwise seen from outside (outward normals),
    /// each a face of exactly one tetrahedron.
    pub fn surface_triangles(&self) -> &[[usize; 3]] {
        &self.surface_triangles
    }

    /// The tetrahedron each surface triangle belongs to (parallel to
    /// [`TetMesh3d::surface_triangles`]).
    pub fn surface_triangle_tets(&self) -> &[usize] {
        &self.surface_tet
    }

    /// The surface triangle whose vertices are lowest on average (smallest mean z; ties to the
    /// lower index): the facet a solid like the Chapter 7 sphere rests on.
    pub fn lowest_surface_triangle(&self) -> usize {
        let z = |t: &[usize; 3]| t.iter().map(|&k| self.vertices[k].z).sum::<f64>();
        self.surface_triangles
            .iter()
            .enumerate()
            .min_by(|a, b| z(a.1).total_cmp(&z(b.1)).then(a.0.cmp(&b.0)))
            .map(|(i, _)| i)
            .unwrap_or(0)
    }

    /// The vertices on the boundary surface, sorted.
    pub fn surface_nodes(&self) -> &[usize] {
        &self.surface_nodes
    }

    /// Whether vertex `v` lies on the boundary surface.
    pub fn is_surface_node(&self, v: usize) -> bool {
        self.is_surface.get(v).copied().unwrap_or(false)
    }

    /// The edges of the boundary surface, each once as `[a, b]` with `a < b`, sorted (for
    /// drawing the wireframe).
    pub fn surface_edges(&self) -> &[[usize; 2]] {
        &self.surface_edges
    }

    /// Total area of the boundary surface.
    pub fn surface_area(&self) -> f64 {
        self.surface_triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| self.vertices[v]);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// The same mesh moved by `offset` (topology and orientation unchanged).
    pub fn translated(&self, offset: &Vector3<f64>) -> Self {
        let mut m = self.clone();
        for p in &mut m.vertices {
            *p += offset;
        }
        m
    }

    /// The same mesh moved rigidly by `iso` (a rotation and translation keep the orientation
    /// of every tetrahedron and the outward surface).
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Self {
        let mut m = self.clone();
        for p in &mut m.vertices {
            *p = iso * *p;
        }
        m
    }

    /// The same mesh under the similarity `sim` (a positive scaling, a rotation and a
    /// translation keep the orientation of every tetrahedron and the outward surface): how a
    /// file's coordinates become metres on the table ([`super::placement::Placement`]).
    pub fn similar(&self, sim: &nalgebra::Similarity3<f64>) -> Self {
        let mut m = self.clone();
        for p in &mut m.vertices {
            *p = sim * *p;
        }
        m
    }

    /// The vertex positions moved by `displacement` (3 entries per vertex) times `scale`:
    /// unvalidated geometry for drawing a deformed shape.
    ///
    /// # Panics
    /// If `displacement` has fewer than 3n entries.
    pub fn displaced_vertices(&self, displacement: &[f64], scale: f64) -> Vec<Point3<f64>> {
        self.vertices
            .iter()
            .enumerate()
            .map(|(i, p)| {
                p + scale
                    * Vector3::new(
                        displacement[3 * i],
                        displacement[3 * i + 1],
                        displacement[3 * i + 2],
                    )
            })
            .collect()
    }
}

/// Marks "no tetrahedron across this face" in [`TetMesh3d::face_neighbours`].
pub const NO_NEIGHBOUR: usize = usize::MAX;

impl TetMesh3d {
    /// For every tetrahedron and each of its local faces (in [`TET_FACES`] order), the
    /// tetrahedron across that face, or [`NO_NEIGHBOUR`] on the boundary surface. One sort of
    /// the 4 m faces (O(m log m)); compute it once per mesh and reuse it.
    pub fn face_neighbours(&self) -> Vec<[usize; 4]> {
        let mut faces: Vec<([usize; 3], usize, u8)> = Vec::with_capacity(4 * self.tets.len());
        for (t, tet) in self.tets.iter().enumerate() {
            for (f, local) in TET_FACES.iter().enumerate() {
                let mut key = local.map(|k| tet[k]);
                key.sort_unstable();
                faces.push((key, t, f as u8));
            }
        }
        faces.sort_unstable();
        let mut out = vec![[NO_NEIGHBOUR; 4]; self.tets.len()];
        // A validated mesh shares a face between at most two tetrahedra.
        for w in faces.windows(2) {
            if w[0].0 == w[1].0 {
                out[w[0].1][usize::from(w[0].2)] = w[1].1;
                out[w[1].1][usize::from(w[1].2)] = w[0].1;
            }
        }
        out
    }

    /// The boundary of the tetrahedra `t` with `keep[t]`: every face of a kept tetrahedron
    /// whose neighbour (from [`TetMesh3d::face_neighbours`]) is not kept or absent, oriented
    /// outward from the kept part (counter-clockwise seen from outside), with the kept
    /// tetrahedron it belongs to. With every tetrahedron kept this is the boundary surface
    /// (as a set; [`TetMesh3d::surface_triangles`] is in the same order). This is how the
    /// workbench's clipping plane shows the inside: the tetrahedra behind the plane, their cut
    /// faces drawn like the surface.
    ///
    /// # Panics
    /// If `keep` or `neighbours` are not one entry per tetrahedron.
    pub fn boundary_of(&self, keep: &[bool], neighbours: &[[usize; 4]]) -> Vec<([usize; 3], usize)> {
        assert_eq!(keep.len(), self.tets.len(), "one keep flag per tetrahedron");
        assert_eq!(
            neighbours.len(),
            self.tets.len(),
            "one neighbour row per tetrahedron"
        );
        let mut out = Vec::new();
        for (t, tet) in self.tets.iter().enumerate() {
            if !keep[t] {
                continue;
            }
            for (f, local) in TET_FACES.iter().enumerate() {
                let o = neighbours[t][f];
                if o == NO_NEIGHBOUR || !keep[o] {
                    out.push((local.map(|k| tet[k]), t));
                }
            }
        }
        out
    }
}

/// Axis-aligned bounding box (min, max) of a point set (infinite bounds for an empty set).
pub fn bounding_box(points: &[Point3<f64>]) -> (Point3<f64>, Point3<f64>) {
    let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

pub(crate) fn check_finite(vertices: &[Point3<f64>]) -> Result<(), TetMeshError> {
    for (i, p) in vertices.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(TetMeshError::NonFiniteCoordinate {
                vertex: i,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
    }
    Ok(())
}

pub(crate) fn check_indices<'a>(
    n: usize,
    elements: impl Iterator<Item = &'a [usize]>,
) -> Result<(), TetMeshError> {
    for (e, el) in elements.enumerate() {
        if let Some(&v) = el.iter().find(|&&v| v >= n) {
            return Err(TetMeshError::IndexOutOfRange {
                element: e,
                vertex: v,
                count: n,
            });
        }
    }
    Ok(())
}

/// Coincident vertices, by hashing into cells of the tolerance size.
pub(crate) fn check_duplicates(vertices: &[Point3<f64>]) -> Result<(), TetMeshError> {
    let (lo, hi) = bounding_box(vertices);
    let diag = (hi - lo).norm().max(f64::MIN_POSITIVE);
    let tol = REL_TOL * diag;
    let mut grid: FastMap<[i64; 3], Vec<usize>> =
        FastMap::with_capacity_and_hasher(vertices.len(), Default::default());
    for (i, p) in vertices.iter().enumerate() {
        let cell = [0, 1, 2].map(|k| ((p[k] - lo[k]) / tol).floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    if let Some(&j) = grid
                        .get(&key)
                        .and_then(|list| list.iter().find(|&&j| (vertices[j] - p).norm() <= tol))
                    {
                        return Err(TetMeshError::DuplicateVertex {
                            first: j,
                            second: i,
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        });
                    }
                }
            }
        }
        grid.entry(cell).or_default().push(i);
    }
    Ok(())
}

/// Emptiness, finite coordinates, index range, non-zero volume (re-orienting negative
/// tetrahedra), unreferenced and coincident vertices.
fn validate_elements(vertices: &[Point3<f64>], tets: &mut [[usize; 4]]) -> Result<(), TetMeshError> {
    if vertices.is_empty() || tets.is_empty() {
        return Err(TetMeshError::Empty {
            vertices: vertices.len(),
            elements: tets.len(),
        });
    }
    check_finite(vertices)?;
    let n = vertices.len();
    check_indices(n, tets.iter().map(|t| t.as_slice()))?;
    for (t, tet) in tets.iter_mut().enumerate() {
        let p = tet.map(|v| vertices[v]);
        let det = orient3d(&p[0], &p[1], &p[2], &p[3]);
        let mut longest: f64 = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                longest = longest.max((p[j] - p[i]).norm());
            }
        }
        let repeated = (0..4).any(|i| (i + 1..4).any(|j| tet[i] == tet[j]));
        if repeated || det.abs() <= REL_TOL * longest.powi(3) {
            return Err(TetMeshError::ZeroVolumeTet {
                tet: t,
                vertices: *tet,
                volume: det / 6.0,
            });
        }
        if det < 0.0 {
            tet.swap(2, 3);
        }
    }
    let mut used = vec![false; n];
    for tet in tets.iter() {
        for &v in tet {
            used[v] = true;
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        let p = vertices[v];
        return Err(TetMeshError::UnreferencedVertex {
            vertex: v,
            x: p.x,
            y: p.y,
            z: p.z,
        });
    }
    check_duplicates(vertices)
}

/// Whether the triangles `a` and `b` (the same vertex set) have the same cyclic order.
fn same_orientation(a: &[usize; 3], b: &[usize; 3]) -> bool {
    (0..3).any(|r| a[0] == b[r] && a[1] == b[(r + 1) % 3] && a[2] == b[(r + 2) % 3])
}

/// The boundary faces (outward) with their tetrahedron; errors on faces shared by more than
/// two tetrahedra or by two on the same side.
fn extract_surface(tets: &[[usize; 4]]) -> Result<Vec<([usize; 3], usize)>, TetMeshError> {
    let fits = |x: usize| u32::try_from(x).is_ok();
    let max_vertex = tets.iter().flatten().copied().max().unwrap_or(0);
    if !(fits(max_vertex) && tets.len().checked_mul(4).is_some_and(fits)) {
        return extract_surface_wide(tets);
    }
    // One u128 per face: the sorted vertex triple in the high 96 bits, 4 t + f in the low 32,
    // so that sorting plain integers groups the copies of each face.
    let mut faces: Vec<u128> = Vec::with_capacity(4 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        for (f, local) in TET_FACES.iter().enumerate() {
            let mut key = local.map(|k| tet[k] as u128);
            key.sort_unstable();
            faces.push((key[0] << 96) | (key[1] << 64) | (key[2] << 32) | (4 * t + f) as u128);
        }
    }
    faces.sort_unstable();
    let face_of = |code: u128| {
        let id = (code & 0xffff_ffff) as usize;
        let (t, f) = (id / 4, id % 4);
        (TET_FACES[f].map(|k| tets[t][k]), t)
    };
    let mut surface = Vec::new();
    let mut i = 0;
    while i < faces.len() {
        let key = faces[i] >> 32;
        let mut j = i + 1;
        while j < faces.len() && faces[j] >> 32 == key {
            j += 1;
        }
        let (first, first_tet) = face_of(faces[i]);
        match j - i {
            1 => surface.push((first, first_tet)),
            2 if !same_orientation(&first, &face_of(faces[i + 1]).0) => {}
            count => {
                let mut sorted = first;
                sorted.sort_unstable();
                return Err(TetMeshError::NonManifoldFace {
                    face: sorted,
                    count,
                    first_tet,
                });
            }
        }
        i = j;
    }
    // Surface triangles in the order of their tetrahedra (ties in face order, as sorted).
    surface.sort_by_key(|s| s.1);
    Ok(surface)
}

/// [`extract_surface`] for meshes whose indices do not fit in 32 bits.
fn extract_surface_wide(tets: &[[usize; 4]]) -> Result<Vec<([usize; 3], usize)>, TetMeshError> {
    let mut faces: Vec<([usize; 3], usize, usize)> = Vec::with_capacity(4 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        for (f, local) in TET_FACES.iter().enumerate() {
            let mut key = local.map(|k| tet[k]);
            key.sort_unstable();
            faces.push((key, t, f));
        }
    }
    faces.sort_unstable();
    let mut surface = Vec::new();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        let oriented = |k: usize| TET_FACES[faces[k].2].map(|l| tets[faces[k].1][l]);
        match j - i {
            1 => surface.push((oriented(i), faces[i].1)),
            2 if !same_orientation(&oriented(i), &oriented(i + 1)) => {}
            count => {
                return Err(TetMeshError::NonManifoldFace {
                    face: faces[i].0,
                    count,
                    first_tet: faces[i].1,
                });
            }
        }
        i = j;
    }
    surface.sort_by_key(|s| s.1);
    Ok(surface)
}

/// Checks that oriented triangles form a closed 2-manifold: every edge is traversed exactly
/// once in each direction, and the triangles around every vertex form a single fan.
pub(crate) fn check_closed_manifold(
    vertices: &[Point3<f64>],
    triangles: &[[usize; 3]],
) -> Result<(), TetMeshError> {
    let mut edges: Vec<(usize, usize, bool)> = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), a < b));
        }
    }
    edges.sort_unstable();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        let (a, b) = (edges[i].0, edges[i].1);
        match j - i {
            1 => return Err(TetMeshError::SurfaceNotClosed { a, b }),
            2 if edges[i].2 != edges[i + 1].2 => {}
            count => return Err(TetMeshError::NonManifoldEdge { a, b, count }),
        }
        i = j;
    }
    // Vertex fans: around v, each triangle (v, b, c) contributes the link edge b → c. With
    // manifold edges every link vertex has one successor; count the link cycles. The links
    // are gathered per vertex in one array (vertex order, as the check reports the first).
    let n = triangles.iter().flatten().copied().max().map_or(0, |m| m + 1);
    let mut start = vec![0usize; n + 1];
    for t in triangles {
        for &v in t {
            start[v + 1] += 1;
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut link = vec![(0usize, 0usize); start[n]];
    for t in triangles {
        for k in 0..3 {
            let v = t[k];
            link[fill[v]] = (t[(k + 1) % 3], t[(k + 2) % 3]);
            fill[v] += 1;
        }
    }
    let mut seen: Vec<usize> = Vec::new();
    for v in 0..n {
        let edges = &link[start[v]..start[v + 1]];
        if edges.is_empty() {
            continue;
        }
        seen.clear();
        let mut fans = 0;
        for &(first, _) in edges {
            if seen.contains(&first) {
                continue;
            }
            fans += 1;
            let mut cur = first;
            while !seen.contains(&cur) {
                seen.push(cur);
                match edges.iter().find(|e| e.0 == cur) {
                    Some(&(_, next)) => cur = next,
                    None => break,
                }
            }
        }
        if fans > 1 {
            let p = vertices[v];
            return Err(TetMeshError::NonManifoldVertex {
                vertex: v,
                fans,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
    }
    Ok(())
}

/// Connected components of elements sharing vertices (union-find).
pub(crate) fn count_components<const K: usize>(n: usize, elements: &[[usize; K]]) -> usize {
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut parent: Vec<usize> = (0..n).collect();
    let mut used = vec![false; n];
    for el in elements {
        used[el[0]] = true;
        for k in 1..K {
            used[el[k]] = true;
            let (a, b) = (find(&mut parent, el[0]), find(&mut parent, el[k]));
            if a != b {
                parent[a] = b;
            }
        }
    }
    (0..n).filter(|&v| used[v] && find(&mut parent, v) == v).count()
}

fn check_connected(n: usize, tets: &[[usize; 4]]) -> Result<(), TetMeshError> {
    let components = count_components(n, tets);
    if components > 1 {
        return Err(TetMeshError::Disconnected { components });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn single_tet_has_four_outward_faces() {
        let m = TetMesh3d::new(
            vec![p(0., 0., 0.), p(1., 0., 0.), p(0., 1., 0.), p(0., 0., 1.)],
            vec![[0, 2, 1, 3]],
        )
        .unwrap();
        assert_eq!(m.tets()[0], [0, 2, 3, 1]);
        assert!((m.volume() - 1.0 / 6.0).abs() < 1e-15);
        assert_eq!(m.surface_triangles().len(), 4);
        assert_eq!(m.surface_edges().len(), 6);
        let c = m.centroid();
        for t in m.surface_triangles() {
            let [a, b, d] = t.map(|v| m.vertices()[v]);
            let n = (b - a).cross(&(d - a));
            assert!(n.dot(&(a - c)) > 0.0, "triangle {t:?} points inwards");
        }
    }
}
