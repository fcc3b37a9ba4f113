//! Typed errors for building and validating 2D meshes and outlines.

/// Why a mesh or an outline was rejected. Every variant carries the offending data so the
/// message can name it; none of them is ever a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// Generating the mesh would exceed the memory budget.
    #[error(transparent)]
    Budget(#[from] crate::budget::BudgetError),

    /// The mesh has no vertices or no triangles.
    #[error("mesh is empty: it has {vertices} vertices and {triangles} triangles")]
    Empty { vertices: usize, triangles: usize },

    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y})")]
    NonFiniteCoordinate { vertex: usize, x: f64, y: f64 },

    /// A triangle refers to a vertex index that does not exist.
    #[error("triangle {triangle} refers to vertex {vertex}, but the mesh has only {count} vertices")]
    IndexOutOfRange {
        triangle: usize,
        vertex: usize,
        count: usize,
    },

    /// A vertex is used by no triangle (loaders drop such vertices; a mesh built directly must not have them).
    #[error("vertex {vertex} at ({x}, {y}) is not used by any triangle")]
    UnreferencedVertex { vertex: usize, x: f64, y: f64 },

    /// Two distinct vertices sit at the same place (within a relative tolerance of 1e-10 of the mesh size).
    #[error("vertices {first} and {second} coincide at ({x}, {y})")]
    DuplicateVertex {
        first: usize,
        second: usize,
        x: f64,
        y: f64,
    },

    /// A triangle has (numerically) zero area: a repeated vertex or three collinear vertices.
    #[error("triangle {triangle} {vertices:?} has zero area ({area:e})")]
    ZeroAreaTriangle {
        triangle: usize,
        vertices: [usize; 3],
        area: f64,
    },

    /// A triangle is clockwise while the mesh is counter-clockwise (a fold or a flipped element).
    #[error("triangle {triangle} {vertices:?} is inverted (clockwise, signed area {area:e})")]
    InvertedTriangle {
        triangle: usize,
        vertices: [usize; 3],
        area: f64,
    },

    /// An edge borders more than two triangles, or two triangles traverse it in the same direction.
    #[error(
        "edge ({a}, {b}) is shared by {count} triangles (first {first_triangle}); an edge of a 2D mesh borders at most two, with opposite orientations"
    )]
    NonManifoldEdge {
        a: usize,
        b: usize,
        count: usize,
        first_triangle: usize,
    },

    /// Two boundary loops touch at one vertex (a bow-tie), so the boundary order is ambiguous.
    #[error("boundary vertex {vertex} at ({x}, {y}) is where boundary loops touch (a bow-tie vertex)")]
    NonManifoldVertex { vertex: usize, x: f64, y: f64 },

    /// The mesh falls apart into several pieces.
    #[error("mesh has {components} separate pieces; an object must be one connected piece")]
    Disconnected { components: usize },

    /// The boundary has more than one counter-clockwise (outer) loop: the mesh overlaps itself.
    #[error("mesh has {count} outer (counter-clockwise) boundary loops; it overlaps itself")]
    MultipleOuterLoops { count: usize },

    /// Two boundary or outline segments cross.
    #[error(
        "outline is self-intersecting: segment {seg_a} of loop {loop_a} crosses segment {seg_b} of loop {loop_b} near ({x}, {y})"
    )]
    SelfIntersecting {
        loop_a: usize,
        seg_a: usize,
        loop_b: usize,
        seg_b: usize,
        x: f64,
        y: f64,
    },

    /// An outline loop has fewer than three distinct points.
    #[error("outline loop {loop_index} has {points} distinct points; at least 3 are needed")]
    OutlineTooShort { loop_index: usize, points: usize },

    /// An outline loop encloses no area.
    #[error("outline loop {loop_index} encloses zero area")]
    OutlineZeroArea { loop_index: usize },

    /// A hole outline is not inside the outer outline.
    #[error("hole {hole} (outline loop {loop_index}) is not inside the outer outline")]
    HoleOutside { hole: usize, loop_index: usize },

    /// A hole outline lies inside another hole (islands inside holes are not supported).
    #[error("hole {hole} lies inside hole {outer_hole}; islands inside holes are not supported")]
    NestedHole { hole: usize, outer_hole: usize },

    /// A meshing or shape parameter is out of range.
    #[error("invalid parameter {name} = {value}: {why}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },

    /// The constrained Delaunay triangulation itself failed.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
}
