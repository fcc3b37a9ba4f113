//! The drawn arrays of the workbench, without the GUI: the plate of a 2D object (faces, side
//! walls, edges), the surface of a solid, and the colours of fields. The workbench's view
//! wraps them in its meshes; `softgrasp bench finger-move` and `bench view` time the same
//! functions, so what they measure is what a frame runs.

use nalgebra::{Point2, Point3};

use crate::mesh::{TetMesh3d, TriMesh2d};

/// Visual thickness of the plate as a fraction of the object's size.
pub const PLATE_THICKNESS: f32 = 0.04;
/// The colour of an object drawn without a field.
pub const PLAIN: [f32; 4] = [0.93, 0.62, 0.28, 1.0];

/// The object's size: the diagonal of its bounding box. Drawn sizes are fractions of it.
pub fn plate_size(mesh: &TriMesh2d) -> f32 {
    let (lo, hi) = mesh.bounding_box();
    (hi - lo).norm() as f32
}

/// Height of the overlays (fingers, cones, forces) above the plane: just above the top face.
pub fn overlay_z(mesh: &TriMesh2d) -> f32 {
    (0.5 * PLATE_THICKNESS + 0.004) * plate_size(mesh)
}

/// A perceptually ordered colour ramp (dark blue → teal → yellow) for t in [0, 1].
pub fn ramp(t: f64) -> [f32; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [0.27, 0.00, 0.33],
        [0.23, 0.32, 0.55],
        [0.13, 0.57, 0.55],
        [0.37, 0.79, 0.38],
        [0.99, 0.91, 0.15],
    ];
    let t = t.clamp(0.0, 1.0) as f32 * 4.0;
    let i = (t.floor() as usize).min(3);
    let w = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
        1.0,
    ]
}

/// The plate as drawn: vertex positions, normals, the model node each vertex shows, and a
/// triangle list. The view's mesh and the picking surface are both built from this.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlateGeometry {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub nodes: Vec<usize>,
    pub indices: Vec<u32>,
}

/// Half the drawn plate thickness for `mesh`: the top face is at z = +this.
pub fn plate_half_thickness(mesh: &TriMesh2d) -> f32 {
    0.5 * PLATE_THICKNESS * plate_size(mesh)
}

/// The plate at vertex positions `pts`: top and bottom faces and the side walls.
pub fn plate_geometry(mesh: &TriMesh2d, pts: &[Point2<f64>]) -> PlateGeometry {
    let half = plate_half_thickness(mesh);
    let n = pts.len() as u32;
    let mut g = PlateGeometry {
        positions: Vec::with_capacity(2 * pts.len()),
        normals: Vec::with_capacity(2 * pts.len()),
        nodes: Vec::with_capacity(2 * pts.len()),
        indices: Vec::with_capacity(6 * mesh.num_triangles()),
    };
    for z in [half, -half] {
        for (i, p) in pts.iter().enumerate() {
            g.positions.push([p.x as f32, p.y as f32, z]);
            g.normals.push([0.0, 0.0, z.signum()]);
            g.nodes.push(i);
        }
    }
    for t in mesh.triangles() {
        g.indices.extend([t[0] as u32, t[1] as u32, t[2] as u32]);
        g.indices
            .extend([n + t[0] as u32, n + t[2] as u32, n + t[1] as u32]);
    }
    for l in mesh.loops() {
        for i in 0..l.len() {
            let (ia, ib) = (l.nodes[i], l.nodes[(i + 1) % l.len()]);
            let (a, b) = (pts[ia], pts[ib]);
            let d = b - a;
            let len = (d.norm() as f32).max(f32::MIN_POSITIVE);
            let out = [d.y as f32 / len, -d.x as f32 / len, 0.0];
            let base = g.positions.len() as u32;
            for (p, z, c) in [(a, half, ia), (b, half, ib), (b, -half, ib), (a, -half, ia)] {
                g.positions.push([p.x as f32, p.y as f32, z]);
                g.normals.push(out);
                g.nodes.push(c);
            }
            g.indices
                .extend([base, base + 3, base + 2, base, base + 2, base + 1]);
        }
    }
    g
}

/// Colours of a positive field that spans decades (strain-energy density near contacts):
/// by its logarithm over at most six decades below the maximum. Returns the colours and the
/// range (lo, hi) they span.
pub fn log_colors(f: &[f64]) -> (Vec<[f32; 4]>, (f64, f64)) {
    let (lo, hi) = value_range(f);
    let lo = lo.max(hi * 1e-6).max(f64::MIN_POSITIVE);
    let (l0, l1) = (lo.ln(), hi.max(lo * (1.0 + 1e-12)).ln());
    let colors = f
        .iter()
        .map(|x| ramp((x.max(lo).ln() - l0) / (l1 - l0)))
        .collect();
    (colors, (lo, hi))
}

/// Height of the drawn mesh edges: just above the plate's top face.
pub fn edge_z(mesh: &TriMesh2d) -> f32 {
    (0.5 * PLATE_THICKNESS + 0.002) * plate_size(mesh)
}

/// The edges of `mesh`, each once as a (low, high) vertex pair, sorted.
pub fn mesh_edges(mesh: &TriMesh2d) -> Vec<(usize, usize)> {
    let mut edges: Vec<(usize, usize)> = mesh
        .triangles()
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// The edges of a plate, listed once per mesh (they do not change as it deforms), drawn per
/// frame at the deformed positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlateEdges {
    edges: Vec<(usize, usize)>,
    z: f32,
}

impl PlateEdges {
    /// The edges of `mesh`, at the height [`edge_z`].
    pub fn new(mesh: &TriMesh2d) -> Self {
        Self {
            edges: mesh_edges(mesh),
            z: edge_z(mesh),
        }
    }

    /// The edges at positions `pts`: two positions per edge (a line list).
    pub fn lines(&self, pts: &[Point2<f64>]) -> Vec<[f32; 3]> {
        let z = self.z;
        self.edges
            .iter()
            .flat_map(|&(a, b)| {
                [
                    [pts[a].x as f32, pts[a].y as f32, z],
                    [pts[b].x as f32, pts[b].y as f32, z],
                ]
            })
            .collect()
    }
}

/// Colours of a field by a linear ramp over its range, and the range (for the legend).
pub fn linear_colors(f: &[f64]) -> (Vec<[f32; 4]>, (f64, f64)) {
    let (lo, hi) = value_range(f);
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    (f.iter().map(|x| ramp((x - lo) / span)).collect(), (lo, hi))
}

/// The smallest and largest value of `f` (±∞ when it is empty).
fn value_range(f: &[f64]) -> (f64, f64) {
    f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    })
}

/// The segments `edges` at positions `pts`: two positions per edge (a line list).
pub fn line_positions(edges: &[[usize; 2]], pts: &[Point3<f64>]) -> Vec<[f32; 3]> {
    edges
        .iter()
        .flat_map(|e| e.map(|k| [pts[k].x as f32, pts[k].y as f32, pts[k].z as f32]))
        .collect()
}

/// The edges of the drawn triangles `faces` (an edge shared by two drawn triangles is listed
/// twice: cheaper than sorting them every frame while the clipping plane moves, and drawn the
/// same).
pub fn face_edges(faces: &[([usize; 3], usize)]) -> Vec<[usize; 2]> {
    faces
        .iter()
        .flat_map(|(t, _)| (0..3).map(move |k| [t[k], t[(k + 1) % 3]]))
        .collect()
}

/// The solid's surface as drawn: three vertices per drawn triangle (flat shading), the
/// model node and the tetrahedron each vertex shows, and a triangle list. The view's mesh and
/// the picking surface are both built from this.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolidGeometry {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub nodes: Vec<usize>,
    pub tets: Vec<usize>,
    pub indices: Vec<u32>,
}

/// The drawn triangles `faces` (outward, with their tetrahedron; see
/// `SolidBench::drawn_faces` in the workbench) at vertex positions `pts`.
pub fn solid_geometry(faces: &[([usize; 3], usize)], pts: &[Point3<f64>]) -> SolidGeometry {
    let mut g = SolidGeometry {
        positions: Vec::with_capacity(3 * faces.len()),
        normals: Vec::with_capacity(3 * faces.len()),
        nodes: Vec::with_capacity(3 * faces.len()),
        tets: Vec::with_capacity(3 * faces.len()),
        indices: Vec::with_capacity(3 * faces.len()),
    };
    for (t, tet) in faces {
        let [a, b, c] = [pts[t[0]], pts[t[1]], pts[t[2]]];
        let n = (b - a).cross(&(c - a));
        let n = n / n.norm().max(f64::MIN_POSITIVE);
        let normal = [n.x as f32, n.y as f32, n.z as f32];
        for &k in t {
            let base = g.positions.len() as u32;
            g.positions
                .push([pts[k].x as f32, pts[k].y as f32, pts[k].z as f32]);
            g.normals.push(normal);
            g.nodes.push(k);
            g.tets.push(*tet);
            g.indices.push(base);
        }
    }
    g
}

/// The size of a solid: the diagonal of its bounding box.
pub fn solid_size(mesh: &TetMesh3d) -> f32 {
    let (lo, hi) = mesh.bounding_box();
    (hi - lo).norm() as f32
}
