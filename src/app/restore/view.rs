//! The restoration mode's view: the restored shape at the morph position, shaded and
//! coloured by |Δ|, the observed shape as a ghost outline in front, and the two flipped
//! predictions beside it.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::PrimitiveTopology;
use bevy::prelude::*;
use nalgebra::Point3;

use super::panel::{RestoreLayout, entry, publish, store_layout};
use super::{RestoreMode, RestoreSystems};
use crate::app::mode_panel::ModePanels;
use crate::app::solid_meshes::{
    FIXED, SolidDrawSystems, SolidEdges, SolidGhost, SolidSurface, node_colored_surface_mesh,
    surface_edge_mesh,
};
use crate::app::state::Workbench;
use crate::app::view::OrbitCamera;
use crate::draw::{PLAIN, ramp};
use crate::mesh::TetMesh3d;
use crate::restore::FlippedShape;

/// Marks the restored shape's surface.
#[derive(Component)]
pub struct RestoredSurface;

/// Marks the restored shape's surface edges.
#[derive(Component)]
pub struct RestoredEdges;

/// Gizmos of the observed shape's ghost outline and the fixed nodes: drawn in front of the
/// restored shape (which mostly contains the observed one).
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct GhostGizmos;

/// At most this many fixed nodes are marked in front of the restored shape.
const MAX_FRONT_MARKERS: usize = 12;

/// Colour of the surface before the first run.
/// Colour of the observed shape's ghost outline.
const GHOST: Color = Color::srgba(0.92, 0.96, 1.0, 0.95);

fn setup_view(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Mesh3d(meshes.add(Mesh::new(
            PrimitiveTopology::TriangleList,
            RenderAssetUsages::default(),
        ))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.6,
            ..default()
        })),
        Visibility::Hidden,
        RestoredSurface,
    ));
    commands.spawn((
        Mesh3d(meshes.add(Mesh::new(
            PrimitiveTopology::LineList,
            RenderAssetUsages::default(),
        ))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.05, 0.04, 0.03, 0.35),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        RestoredEdges,
    ));
    for which in 0..2 {
        commands.spawn((
            Mesh3d(meshes.add(Mesh::new(
                PrimitiveTopology::TriangleList,
                RenderAssetUsages::default(),
            ))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: Color::WHITE,
                perceptual_roughness: 0.7,
                ..default()
            })),
            Visibility::Hidden,
            FlippedSolid(which),
        ));
    }
}

/// Marks the two small flipped predictions drawn beside the restored shape (0: from the
/// observed, 1: from the restored mesh).
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlippedSolid(pub usize);

/// Scale of the flipped predictions drawn beside the solid.
pub const FLIPPED_SCALE: f64 = 0.3;

/// Colours of the flipped predictions: from the observed (blue), from the restored (green).
const FLIPPED_COLORS: [[f32; 4]; 2] = [[0.50, 0.62, 0.92, 1.0], [0.45, 0.82, 0.50, 1.0]];

/// Where flipped prediction `which` is drawn: `shape` (at true scale) scaled by
/// [`FLIPPED_SCALE`] about its bottom centre and set on the table beside the observed solid,
/// along the opening view's left–right direction (0 on the left: from the observed mesh; 1 on
/// the right: from the restored mesh).
pub fn flipped_drawn_points(observed: &TetMesh3d, shape: &[Point3<f64>], which: usize) -> Vec<Point3<f64>> {
    let (lo, hi) = observed.bounding_box();
    let (flo, fhi) = crate::mesh::bounding_box_3d(shape);
    let s = FLIPPED_SCALE;
    let ext = (hi.x - lo.x).max(hi.y - lo.y);
    let fext = (fhi.x - flo.x).max(fhi.y - flo.y);
    let side = if which == 0 { -1.0 } else { 1.0 };
    // The opening view (OrbitCamera::framing_solid, yaw 0.5) has screen-right along this.
    let right = nalgebra::Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0);
    let c = nalgebra::center(&lo, &hi);
    let anchor = Point3::new(c.x, c.y, lo.z) + right * (side * (0.5 * ext + 0.5 * s * fext + 0.06 * ext));
    let base = Point3::new(0.5 * (flo.x + fhi.x), 0.5 * (flo.y + fhi.y), flo.z);
    shape.iter().map(|p| anchor + (p - base) * s).collect()
}

/// The flipped predictions of the last converged run, if both were made.
fn flipped_pair(mode: &RestoreMode) -> Option<[&FlippedShape; 2]> {
    let run = mode.run.as_ref().filter(|r| r.result.converged)?;
    let t = run.table.as_ref().ok()?;
    match (&t.flipped_from_observed, &t.flipped_from_restored) {
        (Ok(a), Ok(b)) => Some([a, b]),
        _ => None,
    }
}

/// Draws the two flipped predictions beside the restored shape while the mode shows a
/// converged run that has both.
fn sync_flipped(
    bench: Res<Workbench>,
    mode: Option<Res<RestoreMode>>,
    mut last: Local<Option<(u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut solids: Query<(&FlippedSolid, &Mesh3d, &mut Visibility)>,
) {
    let pair = mode.as_deref().and_then(|m| flipped_pair(m).map(|p| (m, p)));
    let Some((mode, pair)) = pair else {
        *last = None;
        for (_, _, mut v) in &mut solids {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    let key = (bench.revision, mode.revision);
    if *last != Some(key) {
        *last = Some(key);
        for (which, h, _) in &solids {
            let Some(shape) = pair.get(which.0) else {
                continue;
            };
            let pts = flipped_drawn_points(&mode.mesh, &shape.vertices, which.0);
            let colors = vec![FLIPPED_COLORS[which.0.min(1)]; pts.len()];
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = node_colored_surface_mesh(&mode.mesh, &pts, &colors);
            }
        }
    }
    for (_, _, mut v) in &mut solids {
        v.set_if_neq(Visibility::Visible);
    }
}

/// Colours of the restored shape at morph position `t`: |Δ(t)| over the run's largest |Δ|.
pub fn restored_colors(mode: &RestoreMode, t: f64) -> Vec<[f32; 4]> {
    match &mode.run {
        None => vec![PLAIN; mode.mesh.num_vertices()],
        Some(run) => {
            let span = run.max_delta.max(f64::MIN_POSITIVE);
            mode.delta_magnitude(t).iter().map(|x| ramp(x / span)).collect()
        }
    }
}

type RestoredSurfaceQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (With<RestoredSurface>, Without<RestoredEdges>),
>;
type RestoredEdgesQuery<'w, 's> = Query<
    'w,
    's,
    (&'static Mesh3d, &'static mut Visibility),
    (With<RestoredEdges>, Without<RestoredSurface>),
>;
type SolidEntitiesQuery<'w, 's> = Query<
    'w,
    's,
    &'static mut Visibility,
    (
        Or<(With<SolidSurface>, With<SolidEdges>, With<SolidGhost>)>,
        Without<RestoredSurface>,
        Without<RestoredEdges>,
    ),
>;

/// Draws the restored shape at the morph position while the mode is on (and hides the solid
/// view's sag surface, edges and ghost, which the solid view ([`SolidDrawSystems`]) shows).
fn sync_restored(
    bench: Res<Workbench>,
    mode: Option<Res<RestoreMode>>,
    mut last: Local<Option<(u64, u64, u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut surface: RestoredSurfaceQuery,
    mut edges: RestoredEdgesQuery,
    mut solid: SolidEntitiesQuery,
) {
    let (Some(mode), Some(settings), Some(solid_scene)) =
        (mode.as_deref(), bench.scene.restoration, &bench.scene.solid)
    else {
        *last = None;
        for (_, mut v) in surface.iter_mut() {
            v.set_if_neq(Visibility::Hidden);
        }
        for (_, mut v) in edges.iter_mut() {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    for mut v in &mut solid {
        v.set_if_neq(Visibility::Hidden);
    }
    let key = (
        bench.revision,
        mode.revision,
        settings.shown.to_bits(),
        solid_scene.exaggeration.to_bits(),
    );
    if *last != Some(key) {
        *last = Some(key);
        let pts = mode.morph_points(settings.shown, solid_scene.exaggeration);
        let colors = restored_colors(mode, settings.shown);
        for (h, _) in &surface {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = node_colored_surface_mesh(&mode.mesh, &pts, &colors);
            }
        }
        for (h, _) in &edges {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = surface_edge_mesh(&mode.mesh, &pts);
            }
        }
    }
    for (_, mut v) in &mut surface {
        v.set_if_neq(Visibility::Visible);
    }
    let show_edges = if bench.scene.view.show_edges {
        Visibility::Visible
    } else {
        Visibility::Hidden
    };
    for (_, mut v) in &mut edges {
        v.set_if_neq(show_edges);
    }
}

/// The observed shape's surface edges with their two faces, the faces' outward normals and
/// centres (for the ghost outline), cached per mesh.
#[derive(Default)]
struct GhostCache {
    key: Option<(u64, usize)>,
    edges: Vec<([usize; 2], [usize; 2])>,
    normals: Vec<Vec3>,
    centres: Vec<Vec3>,
    pts: Vec<Vec3>,
}

impl GhostCache {
    fn build(mesh: &TetMesh3d) -> Self {
        let v: Vec<Vec3> = mesh
            .vertices()
            .iter()
            .map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let tris = mesh.surface_triangles();
        let mut normals = Vec::with_capacity(tris.len());
        let mut centres = Vec::with_capacity(tris.len());
        let mut by_edge: std::collections::HashMap<[usize; 2], Vec<usize>> = Default::default();
        for (f, t) in tris.iter().enumerate() {
            let [a, b, c] = [v[t[0]], v[t[1]], v[t[2]]];
            normals.push((b - a).cross(c - a).normalize_or_zero());
            centres.push((a + b + c) / 3.0);
            for k in 0..3 {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                by_edge.entry([p.min(q), p.max(q)]).or_default().push(f);
            }
        }
        let mut edges: Vec<([usize; 2], [usize; 2])> = by_edge
            .into_iter()
            .map(|(e, fs)| (e, [fs[0], *fs.get(1).unwrap_or(&fs[0])]))
            .collect();
        edges.sort_unstable_by_key(|e| e.0);
        Self {
            key: None,
            edges,
            normals,
            centres,
            pts: v,
        }
    }
}

/// The ghost: the observed shape's silhouette (seen from the camera) and its sharp edges
/// (faces meeting at more than 35°), and the fixed nodes, in front of everything.
fn draw_ghost(
    bench: Res<Workbench>,
    mode: Option<Res<RestoreMode>>,
    orbit: Option<Res<OrbitCamera>>,
    mut cache: Local<GhostCache>,
    mut gizmos: Gizmos<GhostGizmos>,
) {
    let (Some(mode), Some(orbit)) = (mode.as_deref(), orbit) else {
        return;
    };
    let key = (bench.revision, mode.mesh.num_vertices());
    if cache.key != Some(key) {
        *cache = GhostCache::build(&mode.mesh);
        cache.key = Some(key);
    }
    let eye = orbit.transform().translation;
    let front: Vec<bool> = cache
        .normals
        .iter()
        .zip(&cache.centres)
        .map(|(n, c)| n.dot(eye - *c) > 0.0)
        .collect();
    let sharp = 35f32.to_radians().cos();
    for (e, [f, g]) in &cache.edges {
        let silhouette = front[*f] != front[*g];
        let crease = cache.normals[*f].dot(cache.normals[*g]) < sharp && (front[*f] || front[*g]);
        if silhouette || crease {
            gizmos.line(cache.pts[e[0]], cache.pts[e[1]], GHOST);
        }
    }
    let (lo, hi) = mode.mesh.bounding_box();
    let size = (hi - lo).norm() as f32;
    // A few fixed nodes (a ball on its facet, hidden under it) are marked in front; a fixed
    // base of many nodes keeps the solid view's small depth-tested dots.
    if mode.fixed.len() <= MAX_FRONT_MARKERS {
        for &k in &mode.fixed {
            if let Some(p) = cache.pts.get(k) {
                gizmos.sphere(Isometry3d::from_translation(*p), 0.012 * size, FIXED);
            }
        }
    }
}

/// The mode's view (the restored surface, the ghost), its panels and their layout record;
/// needs the render and egui plugins.
pub fn view_plugin(app: &mut App) {
    app.init_resource::<ModePanels>();
    app.world_mut().resource_mut::<ModePanels>().add_entry(entry);
    app.insert_gizmo_config(
        GhostGizmos,
        GizmoConfig {
            depth_bias: -1.0,
            line: GizmoLineConfig {
                width: 2.0,
                ..default()
            },
            ..default()
        },
    )
    .init_resource::<RestoreLayout>()
    .add_systems(Startup, setup_view)
    .add_systems(
        Update,
        (
            (sync_restored, sync_flipped, draw_ghost)
                .after(SolidDrawSystems)
                .after(RestoreSystems),
            publish
                .run_if(resource_exists::<RestoreMode>)
                .after(RestoreSystems),
        ),
    )
    .add_systems(bevy_egui::EguiPrimaryContextPass, store_layout);
}
