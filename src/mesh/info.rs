//! Summary statistics of a mesh, as `softgrasp info` prints them and the workbench shows them.

use serde::Serialize;

use super::{TetMesh3d, TriMesh2d};

/// One boundary loop in `info` output.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LoopInfo {
    /// Number of vertices on the loop.
    pub nodes: usize,
    /// Length of the loop (m).
    pub length: f64,
    /// Counter-clockwise (the outer loop) or clockwise (a hole).
    pub ccw: bool,
}

/// The statistics `softgrasp info --json` prints for a planar mesh.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MeshInfo {
    /// Spatial dimension of the mesh: 2.
    pub dimension: usize,
    /// Vertices used by triangles.
    pub nodes: usize,
    pub triangles: usize,
    /// Area (m²).
    pub area: f64,
    /// Smallest interior angle of any triangle (degrees).
    pub min_angle_deg: f64,
    /// Boundary loops, outer first.
    pub loops: Vec<LoopInfo>,
    /// Largest interior angle of any triangle (degrees).
    pub max_angle_deg: f64,
    /// Total number of boundary vertices.
    pub boundary_nodes: usize,
    /// Axis-aligned bounds [[xmin, ymin], [xmax, ymax]] (m).
    pub bounding_box: [[f64; 2]; 2],
}

impl MeshInfo {
    /// Statistics of a mesh.
    pub fn of(mesh: &TriMesh2d) -> Self {
        let q = mesh.quality();
        let (lo, hi) = mesh.bounding_box();
        Self {
            dimension: 2,
            nodes: mesh.num_vertices(),
            triangles: mesh.num_triangles(),
            area: mesh.area(),
            min_angle_deg: q.min_angle_deg,
            loops: mesh
                .loops()
                .iter()
                .map(|l| LoopInfo {
                    nodes: l.len(),
                    length: l.length,
                    ccw: l.is_ccw(),
                })
                .collect(),
            max_angle_deg: q.max_angle_deg,
            boundary_nodes: mesh.num_boundary_vertices(),
            bounding_box: [[lo.x, lo.y], [hi.x, hi.y]],
        }
    }

    /// Human-readable summary.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} nodes, {} triangles, area {:.6e} m², angles {:.1}°–{:.1}°\n",
            self.nodes, self.triangles, self.area, self.min_angle_deg, self.max_angle_deg
        );
        for (i, l) in self.loops.iter().enumerate() {
            s.push_str(&format!(
                "loop {i}: {} nodes, length {:.6} m, {}\n",
                l.nodes,
                l.length,
                if l.ccw { "outer (ccw)" } else { "hole (cw)" }
            ));
        }
        s
    }
}

/// The statistics `softgrasp info --json` prints for a tetrahedral mesh.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SolidInfo {
    /// Spatial dimension of the mesh: 3.
    pub dimension: usize,
    /// Vertices used by tetrahedra.
    pub nodes: usize,
    pub tetrahedra: usize,
    /// Triangles of the boundary surface.
    pub surface_triangles: usize,
    /// Vertices on the boundary surface.
    pub surface_nodes: usize,
    /// Volume (m³).
    pub volume: f64,
    /// Area of the boundary surface (m²).
    pub surface_area: f64,
    /// Smallest dihedral angle of any tetrahedron (degrees).
    pub min_dihedral_deg: f64,
    /// Largest dihedral angle of any tetrahedron (degrees).
    pub max_dihedral_deg: f64,
    /// Smallest radius ratio 3 r_in / r_circ of any tetrahedron (1 for a regular one).
    pub min_radius_ratio: f64,
    /// Volume centroid [x, y, z] (m).
    pub centroid: [f64; 3],
    /// Axis-aligned bounds [[xmin, ymin, zmin], [xmax, ymax, zmax]] (m).
    pub bbox: [[f64; 3]; 2],
    /// Index of the lowest surface triangle (for `restore --fix-facet`).
    pub lowest_facet: usize,
}

impl SolidInfo {
    /// Statistics of a tetrahedral mesh.
    pub fn of(mesh: &TetMesh3d) -> Self {
        let q = mesh.quality();
        let (lo, hi) = mesh.bounding_box();
        let c = mesh.centroid();
        Self {
            dimension: 3,
            nodes: mesh.num_vertices(),
            tetrahedra: mesh.num_tets(),
            surface_triangles: mesh.surface_triangles().len(),
            surface_nodes: mesh.surface_nodes().len(),
            volume: mesh.volume(),
            surface_area: mesh.surface_area(),
            min_dihedral_deg: q.min_dihedral_deg,
            max_dihedral_deg: q.max_dihedral_deg,
            min_radius_ratio: q.min_radius_ratio,
            centroid: [c.x, c.y, c.z],
            bbox: [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]],
            lowest_facet: mesh.lowest_surface_triangle(),
        }
    }

    /// Human-readable summary.
    pub fn text(&self) -> String {
        let [lo, hi] = self.bbox;
        format!(
            "{} nodes, {} tetrahedra, volume {:.6e} m³, dihedral angles {:.1}°–{:.1}°, min radius ratio {:.3}\n\
             surface: {} triangles, {} nodes, area {:.6e} m²\n\
             bounding box [{:.6}, {:.6}, {:.6}] – [{:.6}, {:.6}, {:.6}] m\n",
            self.nodes,
            self.tetrahedra,
            self.volume,
            self.min_dihedral_deg,
            self.max_dihedral_deg,
            self.min_radius_ratio,
            self.surface_triangles,
            self.surface_nodes,
            self.surface_area,
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2]
        )
    }
}
