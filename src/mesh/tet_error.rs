//! Typed errors for building, validating and generating tetrahedral meshes.

/// Why a tetrahedral mesh, a closed surface or a meshing request was rejected. Every variant
/// carries the offending data so the message can name it; none of them is ever a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TetMeshError {
    /// The mesh has no vertices or no tetrahedra (a surface: no triangles).
    #[error("mesh is empty: it has {vertices} vertices and {elements} elements")]
    Empty { vertices: usize, elements: usize },

    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFiniteCoordinate { vertex: usize, x: f64, y: f64, z: f64 },

    /// An element (tetrahedron or surface triangle) refers to a vertex index that does not exist.
    #[error("element {element} refers to vertex {vertex}, but the mesh has only {count} vertices")]
    IndexOutOfRange {
        element: usize,
        vertex: usize,
        count: usize,
    },

    /// A vertex is used by no tetrahedron (loaders drop such vertices; a mesh built directly
    /// must not have them).
    #[error("vertex {vertex} at ({x}, {y}, {z}) is not used by any tetrahedron")]
    UnreferencedVertex { vertex: usize, x: f64, y: f64, z: f64 },

    /// Two distinct vertices sit at the same place (within a relative tolerance of 1e-10 of
    /// the bounding-box diagonal).
    #[error("vertices {first} and {second} coincide at ({x}, {y}, {z})")]
    DuplicateVertex {
        first: usize,
        second: usize,
        x: f64,
        y: f64,
        z: f64,
    },

    /// A tetrahedron has (numerically) zero volume: a repeated vertex or four coplanar
    /// vertices (|6V| ≤ 1e-10 × the cube of its longest edge).
    #[error("tetrahedron {tet} {vertices:?} has zero volume ({volume:e})")]
    ZeroVolumeTet {
        tet: usize,
        vertices: [usize; 4],
        volume: f64,
    },

    /// A triangle of a closed surface has (numerically) zero area.
    #[error("surface triangle {triangle} {vertices:?} has zero area ({area:e})")]
    ZeroAreaTriangle {
        triangle: usize,
        vertices: [usize; 3],
        area: f64,
    },

    /// A face is shared by more than two tetrahedra, or two tetrahedra on the same side of it
    /// (they overlap).
    #[error(
        "face {face:?} is shared by {count} tetrahedra (first {first_tet}); a face borders at most two, one on each side"
    )]
    NonManifoldFace {
        face: [usize; 3],
        count: usize,
        first_tet: usize,
    },

    /// A surface edge borders only one triangle: the surface has a hole there.
    #[error("the surface is not closed: edge ({a}, {b}) borders only one triangle")]
    SurfaceNotClosed { a: usize, b: usize },

    /// A surface edge borders more than two triangles (two pieces meet along it), or two
    /// triangles that traverse it in the same direction (the orientation flips across it).
    #[error(
        "surface edge ({a}, {b}) borders {count} triangles with inconsistent orientation; a closed manifold surface has exactly two, traversing it in opposite directions"
    )]
    NonManifoldEdge { a: usize, b: usize, count: usize },

    /// The surface triangles around a vertex form more than one fan (two pieces touch there).
    #[error("surface vertex {vertex} at ({x}, {y}, {z}) is where {fans} separate surface sheets touch")]
    NonManifoldVertex {
        vertex: usize,
        fans: usize,
        x: f64,
        y: f64,
        z: f64,
    },

    /// The mesh (or surface) falls apart into several pieces.
    #[error("mesh has {components} separate pieces; an object must be one connected piece")]
    Disconnected { components: usize },

    /// A meshed surface fell apart because a wall is thinner than the smallest element the
    /// mesher was allowed to use there: where, how thin, and the `--min-size` that would
    /// resolve it.
    #[error(
        "the wall at ({x:.6}, {y:.6}, {z:.6}) m is {thickness:.3e} m thick, thinner than the smallest element size {min_size:.3e} m allows ({}); use --min-size {suggested:.3e} (in metres) or smaller", broken(*components)
    )]
    WallTooThin {
        x: f64,
        y: f64,
        z: f64,
        thickness: f64,
        min_size: f64,
        suggested: f64,
        components: usize,
    },

    /// A uniform mesh fell apart because its lattice is too coarse for a thin wall of a
    /// connected surface: where, how thin, and the size that would resolve it.
    #[error(
        "the element size {size:.3e} m is too coarse for the wall at ({x:.6}, {y:.6}, {z:.6}) m, {thickness:.3e} m thick ({}); use --size {suggested:.3e} (in metres) or smaller, or --mesher graded", broken(*components)
    )]
    SizeTooCoarse {
        x: f64,
        y: f64,
        z: f64,
        thickness: f64,
        size: f64,
        suggested: f64,
        components: usize,
    },

    /// A closed surface cannot be oriented consistently (a Möbius-like sheet), or encloses
    /// no volume.
    #[error("the closed surface {why}")]
    BadSurface { why: &'static str },

    /// A meshing or shape parameter is out of range.
    #[error("invalid parameter {name} = {value}: {why}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },

    /// The 2D cross-section of an extruded solid could not be meshed.
    #[error("cross-section: {0}")]
    Section(#[from] super::MeshError),

    /// The request would make an absurdly large mesh; refused before allocating it.
    #[error("{what}: about {count} elements exceed the limit of {limit}; use a larger --size")]
    TooLarge {
        what: &'static str,
        count: u64,
        limit: u64,
    },
}

/// How a stuffed mesh went wrong at a thin wall: `components` pieces, or (1) a wall lost.
fn broken(components: usize) -> String {
    if components == 0 {
        "no element of the lattice fell inside the solid".to_string()
    } else if components > 1 {
        format!("the mesh fell apart into {components} pieces")
    } else {
        "the mesh lost the wall or pinched it".to_string()
    }
}
