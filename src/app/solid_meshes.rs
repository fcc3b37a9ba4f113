//! Bevy meshes of a solid and what the solid's views share: the marker components of the
//! solid view's entities, the colours of its markers, and the set its drawing runs in. The
//! arrays come from [`crate::draw`]; this file only wraps them. Imports no other file of the
//! workbench, so every mode draws with it without naming another.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use nalgebra::Point3;

use crate::draw::{PLAIN, SolidGeometry, face_edges, line_positions, solid_size};
use crate::mesh::TetMesh3d;

/// The solid view's drawing of the sag ([`super::solid_view::sync_solid`]); a mode that draws
/// the solid itself runs after it and hides what it draws.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct SolidDrawSystems;

/// Marks the solid's surface entity.
#[derive(Component)]
pub struct SolidSurface;

/// Marks the solid's (deformed) surface edges.
#[derive(Component)]
pub struct SolidEdges;

/// Marks the undeformed ghost wireframe.
#[derive(Component)]
pub struct SolidGhost;

/// Marks the table plane.
#[derive(Component)]
pub struct TablePlane;

/// Colours of the drawn solid: one, per node (interpolated across each triangle) or per
/// tetrahedron (each triangle in the colour of its tetrahedron).
#[derive(Debug, Clone, PartialEq)]
pub enum SolidColors<'a> {
    Plain,
    Nodes(Vec<[f32; 4]>),
    Tets(&'a [[f32; 4]]),
}

/// The lit surface mesh of `g`, coloured by `colors`.
pub fn surface_mesh(g: SolidGeometry, colors: &SolidColors<'_>) -> Mesh {
    let col: Vec<[f32; 4]> = match colors {
        SolidColors::Plain => vec![PLAIN; g.nodes.len()],
        SolidColors::Nodes(c) => g.nodes.iter().map(|&i| c[i]).collect(),
        SolidColors::Tets(c) => g.tets.iter().map(|&t| c[t]).collect(),
    };
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, g.positions)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, g.normals)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, col)
        .with_inserted_indices(Indices::U32(g.indices))
}

/// The surface edges of `mesh` at positions `pts`, as a line list.
pub fn surface_edge_mesh(mesh: &TetMesh3d, pts: &[Point3<f64>]) -> Mesh {
    line_mesh(mesh.surface_edges(), pts)
}

/// The edges of the drawn triangles `faces` at positions `pts`, as a line list (an edge
/// shared by two drawn triangles is listed twice: cheaper than sorting them every frame while
/// the clipping plane moves, and drawn the same).
pub fn face_edge_mesh(faces: &[([usize; 3], usize)], pts: &[Point3<f64>]) -> Mesh {
    line_mesh(&face_edges(faces), pts)
}

fn line_mesh(edges: &[[usize; 2]], pts: &[Point3<f64>]) -> Mesh {
    Mesh::new(PrimitiveTopology::LineList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, line_positions(edges, pts))
}

/// A square of half-width `half` in the plane z = `z` around (cx, cy), facing up.
pub fn table_mesh(cx: f32, cy: f32, half: f32, z: f32) -> Mesh {
    let pos = vec![
        [cx - half, cy - half, z],
        [cx + half, cy - half, z],
        [cx + half, cy + half, z],
        [cx - half, cy + half, z],
    ];
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, vec![[0.0, 0.0, 1.0]; 4])
        .with_inserted_indices(Indices::U32(vec![0, 1, 2, 0, 2, 3]))
}

/// Colour of the fixed nodes' markers.
pub const FIXED: Color = Color::srgb(0.95, 0.25, 0.2);
/// Colours of the first and the second picked point.
pub const PICKS: [Color; 2] = [Color::srgb(0.2, 0.45, 1.0), Color::srgb(1.0, 0.55, 0.1)];

/// Radius of a picked point's marker.
pub fn pick_marker_radius(mesh: &TetMesh3d) -> f32 {
    0.02 * solid_size(mesh)
}

/// The lit, flat-shaded surface of `mesh` at `pts`, coloured per node.
pub fn node_colored_surface_mesh(mesh: &TetMesh3d, pts: &[Point3<f64>], colors: &[[f32; 4]]) -> Mesh {
    let tris = mesh.surface_triangles();
    let (mut pos, mut nrm, mut col) = (
        Vec::with_capacity(3 * tris.len()),
        Vec::with_capacity(3 * tris.len()),
        Vec::with_capacity(3 * tris.len()),
    );
    for t in tris {
        let [a, b, c] = [pts[t[0]], pts[t[1]], pts[t[2]]];
        let n = (b - a).cross(&(c - a));
        let n = n / n.norm().max(f64::MIN_POSITIVE);
        for &k in t {
            pos.push([pts[k].x as f32, pts[k].y as f32, pts[k].z as f32]);
            nrm.push([n.x as f32, n.y as f32, n.z as f32]);
            col.push(colors[k]);
        }
    }
    let idx: Vec<u32> = (0..pos.len() as u32).collect();
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, nrm)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, col)
        .with_inserted_indices(Indices::U32(idx))
}
