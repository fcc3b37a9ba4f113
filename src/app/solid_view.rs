//! Drawing the 3D object: the lit surface of the deformed solid coloured by |δ| or by the
//! strain-energy density (flat-shaded triangles, one per surface facet), cut open by an
//! optional clipping plane (the tetrahedra behind it, cut faces coloured by the same field),
//! its surface edges, the undeformed shape as a ghost wireframe, the table plane, the fixed
//! nodes and the picked points.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::PrimitiveTopology;
use bevy::prelude::*;

use super::modes::DrawnSolid;
use super::solid_bench::SolidBench;
use super::solid_meshes::SolidDrawSystems;
pub use super::solid_meshes::{
    FIXED, PICKS, SolidColors, SolidEdges, SolidGhost, SolidSurface, TablePlane, face_edge_mesh,
    pick_marker_radius, surface_edge_mesh, surface_mesh, table_mesh,
};
use super::state::Workbench;
use super::view::{Legend, OrbitCamera, ViewSystems};
use crate::draw::{ramp, solid_geometry, solid_size};
use crate::mesh::TetMesh3d;
use crate::scene::{ClipPlane, ColorMode};

impl OrbitCamera {
    /// The opening view of a solid: its bounding box framed from the front, above and a little
    /// to the side (z is up).
    pub fn framing_solid(mesh: &TetMesh3d) -> Self {
        let (lo, hi) = mesh.bounding_box();
        let c = nalgebra::center(&lo, &hi);
        Self {
            target: Vec3::new(c.x as f32, c.y as f32, c.z as f32),
            yaw: 0.5,
            pitch: 1.1,
            distance: 2.0 * solid_size(mesh),
        }
    }
}

/// Colours by `mode` and the legend's range (plain colour before the solve): |δ| per node
/// from 0 to its maximum, or the strain-energy density per tetrahedron on a log scale.
pub fn solid_colors(solid: &SolidBench, mode: ColorMode) -> (SolidColors<'_>, Option<(f64, f64)>) {
    let Some(run) = &solid.sag else {
        return (SolidColors::Plain, None);
    };
    match mode {
        ColorMode::Plain => (SolidColors::Plain, None),
        ColorMode::Displacement => {
            let f = solid.displacement_magnitude();
            let hi = f.iter().copied().fold(0.0, f64::max);
            let span = hi.max(f64::MIN_POSITIVE);
            (
                SolidColors::Nodes(f.iter().map(|x| ramp(x / span)).collect()),
                Some((0.0, hi)),
            )
        }
        ColorMode::StrainEnergy => (SolidColors::Tets(&run.energy_colors), Some(run.energy_range)),
    }
}

/// The solid as drawn for `clip` and the colour `mode` at exaggeration `x`: the surface mesh,
/// the edges of the drawn triangles, the legend's range, and the geometry (for picking).
pub fn drawn_solid(
    solid: &SolidBench,
    clip: Option<&ClipPlane>,
    mode: ColorMode,
    x: f64,
) -> (Mesh, Mesh, Option<(f64, f64)>) {
    let pts = solid.drawn_points(x);
    let faces = solid.drawn_faces(clip, &pts);
    let (colors, range) = solid_colors(solid, mode);
    let edges = match clip {
        None => surface_edge_mesh(&solid.mesh, &pts),
        Some(_) => face_edge_mesh(&faces, &pts),
    };
    (surface_mesh(solid_geometry(&faces, &pts), &colors), edges, range)
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let empty = || Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default());
    let lines = || Mesh::new(PrimitiveTopology::LineList, RenderAssetUsages::default());
    commands.spawn((
        Mesh3d(meshes.add(empty())),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.6,
            ..default()
        })),
        Visibility::Hidden,
        SolidSurface,
    ));
    commands.spawn((
        Mesh3d(meshes.add(lines())),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.05, 0.04, 0.03, 0.45),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        SolidEdges,
    ));
    commands.spawn((
        Mesh3d(meshes.add(lines())),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.85, 0.88, 0.95, 0.35),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        SolidGhost,
    ));
    commands.spawn((
        Mesh3d(meshes.add(empty())),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.42, 0.44, 0.47),
            perceptual_roughness: 0.95,
            ..default()
        })),
        Visibility::Hidden,
        TablePlane,
    ));
}

type SurfaceQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (
        With<SolidSurface>,
        Without<SolidEdges>,
        Without<SolidGhost>,
        Without<TablePlane>,
    ),
>;
type EdgesQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (
        With<SolidEdges>,
        Without<SolidSurface>,
        Without<SolidGhost>,
        Without<TablePlane>,
    ),
>;
type GhostQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (
        With<SolidGhost>,
        Without<SolidSurface>,
        Without<SolidEdges>,
        Without<TablePlane>,
    ),
>;
type TableQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (
        With<TablePlane>,
        Without<SolidSurface>,
        Without<SolidEdges>,
        Without<SolidGhost>,
    ),
>;

fn set_mesh(meshes: &mut Assets<Mesh>, h: &Mesh3d, m: Mesh) {
    if let Some(mut slot) = meshes.get_mut(&h.0) {
        *slot = m;
    }
}

/// Rebuilds the solid's meshes when the solid, its sag or the exaggeration change; shows them
/// only while a solid is on the bench.
#[allow(clippy::too_many_arguments)]
pub fn sync_solid(
    bench: Res<Workbench>,
    mut last: Local<Option<(u64, u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut surface: SurfaceQuery,
    mut edges: EdgesQuery,
    mut ghost: GhostQuery,
    mut table: TableQuery,
    mut legend: ResMut<Legend>,
) {
    let (Some(solid), Some(settings)) = (&bench.solid, &bench.scene.solid) else {
        *last = None;
        for (_, mut v) in surface.iter_mut() {
            *v = Visibility::Hidden;
        }
        for (_, mut v) in edges.iter_mut().chain(ghost.iter_mut()).chain(table.iter_mut()) {
            *v = Visibility::Hidden;
        }
        return;
    };
    let key = (
        bench.revision,
        solid.shape_revision,
        settings.exaggeration.to_bits(),
    );
    if *last != Some(key) {
        let rebuilt_solid = last.is_none_or(|l| l.0 != key.0);
        *last = Some(key);
        let (surface_m, edge_m, range) = drawn_solid(
            solid,
            settings.clip.as_ref(),
            bench.scene.view.color,
            settings.exaggeration,
        );
        legend.0 = range;
        for (h, _) in &surface {
            set_mesh(&mut meshes, h, surface_m.clone());
        }
        for (h, _) in &edges {
            set_mesh(&mut meshes, h, edge_m.clone());
        }
        if rebuilt_solid {
            for (h, _) in &ghost {
                set_mesh(
                    &mut meshes,
                    h,
                    surface_edge_mesh(&solid.mesh, solid.mesh.vertices()),
                );
            }
            let (lo, hi) = solid.mesh.bounding_box();
            let c = nalgebra::center(&lo, &hi);
            // Just below the lowest point, so the base does not flicker against the table.
            let z = lo.z as f32 - 1e-4 * solid_size(&solid.mesh);
            for (h, _) in &table {
                set_mesh(
                    &mut meshes,
                    h,
                    table_mesh(c.x as f32, c.y as f32, 1.5 * solid_size(&solid.mesh), z),
                );
            }
        }
    }
    let show = |on: bool| {
        if on {
            Visibility::Visible
        } else {
            Visibility::Hidden
        }
    };
    for (_, mut v) in &mut surface {
        *v = Visibility::Visible;
    }
    for (_, mut v) in &mut table {
        *v = Visibility::Visible;
    }
    for (_, mut v) in &mut edges {
        *v = show(bench.scene.view.show_edges);
    }
    // The ghost shows the rest shape once there is a sag to compare it with.
    for (_, mut v) in &mut ghost {
        *v = show(solid.sag.is_some());
    }
}

/// Fixed nodes (small red spheres) and picked points (blue, orange) on the drawn surface.
fn draw_solid_overlays(bench: Res<Workbench>, drawn: Res<DrawnSolid>, mut gizmos: Gizmos) {
    let (Some(solid), Some(settings)) = (&bench.solid, &bench.scene.solid) else {
        return;
    };
    if drawn.drawn.is_some() {
        // A mode draws the object itself (the pick-up: in its own pose with the fingertips).
        return;
    }
    let pts = solid.drawn_points(settings.exaggeration);
    let at = |k: usize| Vec3::new(pts[k].x as f32, pts[k].y as f32, pts[k].z as f32);
    let size = solid_size(&solid.mesh);
    for &k in &solid.fixed {
        gizmos.sphere(Isometry3d::from_translation(at(k)), 0.006 * size, FIXED);
    }
    for (i, &k) in solid.picked.iter().enumerate() {
        let c = PICKS[i.min(1)];
        gizmos.sphere(
            Isometry3d::from_translation(at(k)),
            pick_marker_radius(&solid.mesh),
            c,
        );
    }
}

/// The 3D object's entities and overlays ([`sync_solid`] runs in the view's chain, after
/// the 2D geometry sync and before the pointer input).
pub fn plugin(app: &mut App) {
    app.add_systems(Startup, setup).add_systems(
        Update,
        (
            sync_solid.in_set(ViewSystems::Solid).in_set(SolidDrawSystems),
            draw_solid_overlays,
        ),
    );
}
