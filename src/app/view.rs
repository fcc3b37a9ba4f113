//! The 3D view: the object drawn as a thin plate (deformed, coloured by a field), mesh edges,
//! fingers, friction cones, contact forces, independent segments; an orbit camera; clicking
//! and dragging fingers on the boundary.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use nalgebra::Point2;

use super::state::Workbench;
use crate::draw::{PLAIN, PlateEdges, linear_colors, log_colors, overlay_z, plate_geometry, plate_size};
use crate::mesh::TriMesh2d;

/// Marks the plate entity.
#[derive(Component)]
pub struct PlateMesh;

/// Marks the edge-line entity.
#[derive(Component)]
pub struct EdgeLines;

/// Orbit camera parameters (the camera looks at `target` from `distance` along yaw/pitch).
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

impl OrbitCamera {
    /// A view that frames `mesh` from slightly above its plane.
    pub fn framing(mesh: &TriMesh2d) -> Self {
        let (lo, hi) = mesh.bounding_box();
        Self::framing_box(lo, hi)
    }

    /// A view that frames the box [lo, hi] of the plane.
    pub fn framing_box(lo: Point2<f64>, hi: Point2<f64>) -> Self {
        let c = nalgebra::center(&lo, &hi);
        let size = (hi - lo).norm() as f32;
        Self {
            target: Vec3::new(c.x as f32, c.y as f32, 0.0),
            yaw: 0.0,
            pitch: 0.3,
            distance: 1.5 * size,
        }
    }

    /// The camera's transform: yaw about the plate normal z, then pitch away from looking
    /// straight down it. Built from the rotation directly (not `looking_at` with z up), so it is
    /// also defined at pitch 0, where the view's up stays +y turned by the yaw.
    pub fn transform(&self) -> Transform {
        let rotation = Quat::from_rotation_z(self.yaw) * Quat::from_rotation_x(self.pitch);
        Transform {
            translation: self.target + rotation * Vec3::Z * self.distance,
            rotation,
            ..default()
        }
    }
}

/// The 3D view's camera (the one that draws the object and is used for picking).
#[derive(Component, Debug, Clone, Copy)]
pub struct WorkbenchCamera;

/// The opening view of the current object: *Reset view* returns to exactly this.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct HomeView(pub OrbitCamera);

/// Radius of a finger marker (a circle around the finger's node).
pub fn finger_marker_radius(mesh: &TriMesh2d) -> f32 {
    0.015 * plate_size(mesh)
}

/// Builds the plate mesh at vertex positions `pts`, coloured per node.
pub fn plate_mesh(mesh: &TriMesh2d, pts: &[Point2<f64>], colors: &[[f32; 4]]) -> Mesh {
    let g = plate_geometry(mesh, pts);
    let col: Vec<[f32; 4]> = g.nodes.iter().map(|&i| colors[i]).collect();
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, g.positions)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, g.normals)
        .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, col)
        .with_inserted_indices(Indices::U32(g.indices))
}

/// The mesh edges at positions `pts` as a line list just above the top face.
pub fn edge_mesh(edges: &PlateEdges, pts: &[Point2<f64>]) -> Mesh {
    Mesh::new(PrimitiveTopology::LineList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, edges.lines(pts))
}

/// Vertex positions as drawn: p + scale · Δ.
pub fn drawn_points(bench: &Workbench) -> Vec<Point2<f64>> {
    let v = bench.mesh.vertices();
    if bench.displacement.len() == 2 * v.len() {
        bench
            .mesh
            .displaced_vertices(&bench.displacement, bench.scene.view.deformation_scale)
    } else {
        v.to_vec()
    }
}

/// Vertex colours and the field's range for the legend.
pub fn vertex_colors(bench: &Workbench) -> (Vec<[f32; 4]>, Option<(f64, f64)>) {
    let n = bench.mesh.num_vertices();
    match bench.vertex_field() {
        None => (vec![PLAIN; n], None),
        Some(f) => {
            if bench.scene.view.color == crate::scene::ColorMode::StrainEnergy {
                // Energy density spans decades near point contacts: colour by its logarithm
                // over six decades below the maximum.
                let (colors, range) = log_colors(&f);
                return (colors, Some(range));
            }
            let (colors, range) = linear_colors(&f);
            (colors, Some(range))
        }
    }
}

/// The colour legend's range, shared with the UI.
#[derive(Resource, Debug, Clone, Default)]
pub struct Legend(pub Option<(f64, f64)>);

fn setup(
    mut commands: Commands,
    bench: Res<Workbench>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut egui_settings: ResMut<bevy_egui::EguiGlobalSettings>,
) {
    let orbit = opening_view(&bench);
    commands.insert_resource(orbit);
    commands.insert_resource(HomeView(orbit));
    commands.spawn((Camera3d::default(), WorkbenchCamera, orbit.transform()));
    // egui gets its own camera over the whole window, so the 3D camera's viewport can leave
    // room for the panels.
    egui_settings.auto_create_primary_context = false;
    commands.spawn((
        bevy_egui::PrimaryEguiContext,
        Camera2d,
        bevy::camera::visibility::RenderLayers::none(),
        Camera {
            order: 1,
            output_mode: bevy::camera::CameraOutputMode::Write {
                blend_state: Some(bevy::render::render_resource::BlendState::ALPHA_BLENDING),
                clear_color: ClearColorConfig::None,
            },
            clear_color: ClearColorConfig::Custom(Color::NONE),
            ..default()
        },
    ));
    commands.spawn((
        DirectionalLight {
            illuminance: 6_000.0,
            ..default()
        },
        Transform::from_xyz(0.3, -0.5, 1.0).looking_at(Vec3::ZERO, Vec3::Z),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 900.0,
        ..default()
    });
    let pts = drawn_points(&bench);
    let (colors, _) = vertex_colors(&bench);
    commands.spawn((
        Mesh3d(meshes.add(plate_mesh(&bench.mesh, &pts, &colors))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.85,
            ..default()
        })),
        PlateMesh,
    ));
    commands.spawn((
        Mesh3d(meshes.add(edge_mesh(&PlateEdges::new(&bench.mesh), &pts))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.1, 0.07, 0.04, 0.6),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        EdgeLines,
    ));
}

/// The view a scene opens with: the object framed from slightly above its plane (the §8.4
/// ring's box when planning the ring lift).
pub fn opening_view(bench: &Workbench) -> OrbitCamera {
    if let Some(solid) = &bench.solid {
        return OrbitCamera::framing_solid(&solid.mesh);
    }
    let ring = bench
        .planning
        .as_ref()
        .is_some_and(|p| p.settings.target == crate::scene::PlanTarget::Ring);
    if ring {
        OrbitCamera::framing_box(Point2::new(-0.11, -0.085), Point2::new(0.11, 0.085))
    } else {
        OrbitCamera::framing(&bench.mesh)
    }
}

/// The plate's mesh handle and visibility.
type PlateQuery<'w, 's> =
    Query<'w, 's, (&'static Mesh3d, &'static mut Visibility), (With<PlateMesh>, Without<EdgeLines>)>;

/// Rebuilds the geometry when the mesh or the deformation changes; applies the edge toggle.
#[allow(clippy::too_many_arguments)]
fn sync_geometry(
    bench: Res<Workbench>,
    mut last: Local<(u64, u64, bool)>,
    mut mesh_edges: Local<Option<((u64, usize), PlateEdges)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut plate: PlateQuery,
    mut edges: Query<(&Mesh3d, &mut Visibility), With<EdgeLines>>,
    mut orbit: ResMut<OrbitCamera>,
    mut home: ResMut<HomeView>,
    mut legend: ResMut<Legend>,
) {
    // Planning a ring: the plate (the scene's solid) is hidden and the ring framed instead.
    let ring = bench
        .planning
        .as_ref()
        .is_some_and(|p| p.settings.target == crate::scene::PlanTarget::Ring);
    let key = (bench.revision, bench.shape_revision, ring);
    if key != *last {
        if key.0 != last.0 || key.2 != last.2 {
            *orbit = opening_view(&bench);
            home.0 = *orbit;
        }
        *last = key;
        let pts = drawn_points(&bench);
        let (colors, range) = vertex_colors(&bench);
        legend.0 = range;
        for (h, _) in &plate {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = plate_mesh(&bench.mesh, &pts, &colors);
            }
        }
        // The edge list once per mesh (its revision and allocation), the positions every
        // change.
        let which = (bench.revision, std::sync::Arc::as_ptr(&bench.mesh) as usize);
        if mesh_edges.as_ref().is_none_or(|(k, _)| *k != which) {
            *mesh_edges = Some((which, PlateEdges::new(&bench.mesh)));
        }
        if let Some((_, e)) = mesh_edges.as_ref() {
            for (h, _) in &edges {
                if let Some(mut m) = meshes.get_mut(&h.0) {
                    *m = edge_mesh(e, &pts);
                }
            }
        }
    }
    let solid = bench.solid.is_some();
    for (_, mut vis) in &mut plate {
        *vis = if ring || solid {
            Visibility::Hidden
        } else {
            Visibility::Visible
        };
    }
    for (_, mut vis) in &mut edges {
        *vis = if bench.scene.view.show_edges && !ring && !solid {
            Visibility::Visible
        } else {
            Visibility::Hidden
        };
    }
}

const GREEN: Color = Color::srgb(0.15, 0.8, 0.3);
const RED: Color = Color::srgb(0.95, 0.2, 0.15);
const STILL: Color = Color::srgb(0.2, 0.45, 1.0);
const MOVING: Color = Color::srgb(1.0, 0.55, 0.1);

/// Fingers, contact segment, friction cones (green when they contain the segment, red when
/// not), contact forces, the independent segments and the hovered map placement.
fn draw_overlays(bench: Res<Workbench>, mut gizmos: Gizmos) {
    if bench.solid.is_some() {
        // The solid draws its own overlays (super::solid_view).
        return;
    }
    let size = plate_size(&bench.mesh);
    let z = overlay_z(&bench.mesh);
    let pts = drawn_points(&bench);
    let at = |p: Point2<f64>| Vec3::new(p.x as f32, p.y as f32, z);
    if let Some(planning) = &bench.planning {
        draw_planning(&planning.overlay(&pts), &mut gizmos, z);
        return;
    }
    // Independent segments, while the map is shown.
    if let (true, Some(map), Some(s)) = (bench.scene.view.show_map, &bench.map, &bench.segments) {
        for (start, len, color) in [
            (s.a.0, s.a_len, Color::srgb(0.1, 0.6, 0.25)),
            (s.b.0, s.b_len, Color::srgb(0.85, 0.45, 0.0)),
        ] {
            for k in 0..len.saturating_sub(1) {
                let (a, b) = (
                    map.nodes[(start + k) % map.len()],
                    map.nodes[(start + k + 1) % map.len()],
                );
                for dz in [0.0, 0.002 * size, 0.004 * size] {
                    gizmos.line(at(pts[a]) + Vec3::Z * dz, at(pts[b]) + Vec3::Z * dz, color);
                }
            }
        }
    }
    if let (true, Some(map), Some((i, j))) = (bench.scene.view.show_map, &bench.map, bench.hover) {
        for (k, c) in [(i, STILL), (j, MOVING)] {
            gizmos.circle(
                Isometry3d::from_translation(at(pts[map.nodes[k]])),
                0.02 * size,
                c,
            );
        }
        gizmos.line(
            at(pts[map.nodes[i]]),
            at(pts[map.nodes[j]]),
            Color::srgb(0.6, 0.6, 0.6),
        );
    }
    if bench.scene.contact == crate::scene::FingerContact::Area {
        draw_area(&bench, &mut gizmos, &at, size);
        return;
    }
    let Some(f) = bench.scene.fingers else {
        return;
    };
    for (k, c) in [(f[0], STILL), (f[1], MOVING)] {
        if k < pts.len() {
            gizmos.circle(
                Isometry3d::from_translation(at(pts[k])),
                finger_marker_radius(&bench.mesh),
                c,
            );
        }
    }
    let Some(test) = &bench.current else {
        return;
    };
    let sq = &test.squeeze;
    // Boundary elements: the collocation nodes and the hat tractions F/(h L) at the contacts.
    if let Some(model) = bench.solver.as_ref().and_then(|s| s.bem_model()) {
        for &k in &model.mesh_nodes {
            gizmos.circle(
                Isometry3d::from_translation(at(pts[k])),
                0.004 * size,
                Color::WHITE,
            );
        }
        let lengths = model.node_lengths();
        let tmax = [sq.still, sq.moving]
            .iter()
            .zip([sq.force_still(), sq.force_moving()])
            .map(|(&k, f)| f.norm() / (model.thickness * lengths[model.local[k]]))
            .fold(1e-300, f64::max);
        for (k, f) in [(sq.still, sq.force_still()), (sq.moving, sq.force_moving())] {
            let t = f / (model.thickness * lengths[model.local[k]]);
            let d = Vec3::new(t.x as f32, t.y as f32, 0.0) * (0.1 * size / tmax as f32);
            gizmos.arrow(at(pts[k]) - d, at(pts[k]), RED);
        }
    }
    let (ps, pm) = (at(pts[sq.still]), at(pts[sq.moving]));
    gizmos.line(ps, pm, Color::srgb(0.85, 0.85, 0.85));
    // Cones: the axis is the inward normal of the drawn shape; drawn with the true-scale
    // deformation the verdict is computed on.
    let mesh = &bench.mesh;
    let half = test.half_angle as f32;
    let cone_len = 0.22 * size;
    for (k, (contact, angle)) in [(sq.still, test.after[0]), (sq.moving, test.after[1])]
        .into_iter()
        .enumerate()
    {
        let pos = mesh
            .boundary_position(contact)
            .expect("fingers are on the boundary");
        let (prev, next) = mesh.loops()[pos.loop_index].neighbours(pos.position);
        let t = (pts[next] - pts[prev]).normalize();
        let axis = Vec2::new(-t.y as f32, t.x as f32);
        let color = if angle <= test.half_angle + 1e-12 {
            GREEN
        } else {
            RED
        };
        let apex = if k == 0 { ps } else { pm };
        draw_cone(&mut gizmos, apex, axis, half, cone_len, color);
    }
    // Forces the fingers apply (direction; the magnitude is in the panel).
    if sq.f.abs() > 0.0 {
        let len = 0.15 * size;
        for (apex, force) in [(ps, sq.force_still()), (pm, sq.force_moving())] {
            let d = Vec3::new(force.x as f32, force.y as f32, 0.0).normalize_or_zero();
            gizmos.arrow(apex - d * len, apex, Color::srgb(0.9, 0.9, 0.2));
        }
    }
}

/// A friction cone with its apex at `apex` around the unit `axis`, closed by an arc.
fn draw_cone(gizmos: &mut Gizmos, apex: Vec3, axis: Vec2, half: f32, len: f32, color: Color) {
    for s in [-1.0f32, 1.0] {
        let d = Vec2::from_angle(s * half).rotate(axis);
        gizmos.line(apex, apex + Vec3::new(d.x, d.y, 0.0) * len, color);
    }
    let steps = 12;
    for i in 0..steps {
        let a0 = -half + 2.0 * half * i as f32 / steps as f32;
        let a1 = -half + 2.0 * half * (i + 1) as f32 / steps as f32;
        let (d0, d1) = (
            Vec2::from_angle(a0).rotate(axis),
            Vec2::from_angle(a1).rotate(axis),
        );
        gizmos.line(
            apex + Vec3::new(d0.x, d0.y, 0.0) * len,
            apex + Vec3::new(d1.x, d1.y, 0.0) * len,
            color,
        );
    }
}

/// The planning mode: the ring (or the plate's table and contacts), cones, finger and support
/// forces, the trees and the raw (red) and shortened (blue) paths of both fingers.
fn draw_planning(o: &crate::app::planning::PlanOverlay, gizmos: &mut Gizmos, z: f32) {
    let at = |p: Point2<f64>| Vec3::new(p.x as f32, p.y as f32, z);
    let v3 = |d: nalgebra::Vector2<f64>| Vec3::new(d.x as f32, d.y as f32, 0.0);
    let size = o.table.map_or(0.2, |(_, lo, hi)| ((hi - lo) / 1.4) as f32);
    if o.outline.len() > 2 {
        let ring = Color::srgb(0.93, 0.62, 0.28);
        for dz in [0.0, 0.0015, 0.003] {
            gizmos.linestrip(
                o.outline
                    .iter()
                    .chain(o.outline.first())
                    .map(|p| at(*p) + Vec3::Z * dz * size),
                ring,
            );
        }
    }
    if let Some((y, lo, hi)) = o.table {
        gizmos.line(
            at(Point2::new(lo, y)),
            at(Point2::new(hi, y)),
            Color::srgb(0.7, 0.7, 0.7),
        );
    }
    for e in &o.tree_edges {
        gizmos.line(at(e[0]), at(e[1]), Color::srgba(0.75, 0.75, 0.75, 0.7));
    }
    for (paths, color) in [(&o.raw_path, RED), (&o.path, Color::srgb(0.3, 0.55, 1.0))] {
        for p in paths.iter() {
            if p.len() >= 2 {
                gizmos.linestrip(p.iter().map(|q| at(*q) + Vec3::Z * 0.002 * size), color);
            }
        }
    }
    for (k, c) in [(0, STILL), (1, MOVING)] {
        gizmos.circle(Isometry3d::from_translation(at(o.fingers[k])), 0.012 * size, c);
    }
    for (apex, axis, half, ok) in &o.cones {
        let color = if *ok { GREEN } else { RED };
        let axis = Vec2::new(axis.x as f32, axis.y as f32);
        draw_cone(gizmos, at(*apex), axis, *half as f32, 0.18 * size, color);
    }
    for (p, f) in &o.forces {
        let d = v3(*f) * o.force_scale as f32;
        gizmos.arrow(at(*p) - d, at(*p), Color::srgb(0.9, 0.9, 0.2));
    }
    for (p, f) in &o.supports {
        let d = Vec3::Y * (*f * o.force_scale) as f32;
        gizmos.arrow(at(*p) - d, at(*p), Color::srgb(0.4, 0.9, 0.9));
    }
}

/// Area contact: fingertip discs, contact nodes by state (stick green, slip orange) and the
/// nodal forces.
fn draw_area(bench: &Workbench, gizmos: &mut Gizmos, at: &dyn Fn(Point2<f64>) -> Vec3, size: f32) {
    let Some(run) = &bench.area else {
        if let Some(f) = bench.scene.fingers {
            let pts = drawn_points(bench);
            for (k, c) in [(f[0], STILL), (f[1], MOVING)] {
                if k < pts.len() {
                    gizmos.circle(
                        Isometry3d::from_translation(at(pts[k])),
                        finger_marker_radius(&bench.mesh),
                        c,
                    );
                }
            }
        }
        return;
    };
    let d = bench.scene.depth * run.target;
    let state = &run.result.states[run.index_at(d)];
    for (f, c) in [(1u8, STILL), (2u8, MOVING)] {
        let o = run.centre(f, state.depth);
        gizmos.circle(Isometry3d::from_translation(at(o)), run.radius as f32, c);
    }
    let fmax = state
        .forces
        .iter()
        .map(|f| f.norm())
        .fold(0.0, f64::max)
        .max(1e-300);
    let pts = drawn_points(bench);
    for (i, c) in state.contacts.iter().enumerate() {
        let color = match c.mode {
            crate::contact2d::Mode::Stick { .. } => GREEN,
            crate::contact2d::Mode::Slip { .. } => Color::srgb(1.0, 0.6, 0.1),
        };
        let p = at(pts[c.node]);
        gizmos.circle(Isometry3d::from_translation(p), 0.006 * size, color);
        let f = state.forces[i] / fmax;
        let tail = p - Vec3::new(f.x as f32, f.y as f32, 0.0) * 0.12 * size;
        gizmos.arrow(tail, p, Color::srgb(0.9, 0.9, 0.2));
    }
}

fn apply_orbit(orbit: Res<OrbitCamera>, mut cams: Query<&mut Transform, With<WorkbenchCamera>>) {
    if orbit.is_changed() {
        for mut t in &mut cams {
            *t = orbit.transform();
        }
    }
}

/// The order of the view's work in a frame: the 2D object's geometry, the solid's, the
/// pointer (which picks on what was just drawn), then the camera and the overlays. The solid
/// view and the pointer input put their systems in their sets.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ViewSystems {
    Geometry,
    Solid,
    Input,
    Camera,
}

/// The 3D view (needs the render plugins).
pub fn plugin(app: &mut App) {
    app.insert_resource(ClearColor(Color::srgb(0.12, 0.13, 0.15)))
        .init_resource::<Legend>()
        .add_systems(Startup, setup)
        .configure_sets(
            Update,
            (
                ViewSystems::Geometry,
                ViewSystems::Solid,
                ViewSystems::Input,
                ViewSystems::Camera,
            )
                .chain(),
        )
        .add_systems(
            Update,
            (
                sync_geometry.in_set(ViewSystems::Geometry),
                (apply_orbit, draw_overlays).chain().in_set(ViewSystems::Camera),
            ),
        )
        .add_systems(
            PostUpdate,
            fill_empty_meshes.before(bevy::asset::AssetEventSystems),
        );
}

/// Gives every mesh without vertices (the placeholders spawned before their data exists, and
/// meshes left with nothing to draw, e.g. a clipping plane past the solid) one degenerate
/// primitive, which rasterises to no fragment. Bevy 0.19.1's mesh allocator skips allocating a
/// mesh whose vertex buffer is empty but still copies its data, logging "Use-after-free:
/// attempted to copy element data for an unallocated key" for each one (11 at every start).
fn fill_empty_meshes(mut meshes: ResMut<Assets<Mesh>>) {
    let empty: Vec<AssetId<Mesh>> = meshes
        .iter()
        .filter(|(_, m)| m.count_vertices() == 0)
        .map(|(id, _)| id)
        .collect();
    for id in empty {
        if let Some(mut mesh) = meshes.get_mut(id) {
            *mesh = degenerate_like(&mesh);
        }
    }
}

/// A mesh of `mesh`'s topology and float attributes holding one degenerate primitive (all its
/// vertices at the origin: a zero-area triangle, a zero-length line), without indices.
fn degenerate_like(mesh: &Mesh) -> Mesh {
    use bevy::mesh::VertexAttributeValues as V;
    let topology = mesh.primitive_topology();
    let n = match topology {
        PrimitiveTopology::TriangleList | PrimitiveTopology::TriangleStrip => 3,
        PrimitiveTopology::LineList | PrimitiveTopology::LineStrip => 2,
        PrimitiveTopology::PointList => 1,
    };
    let mut out = Mesh::new(topology, mesh.asset_usage);
    let mut has_position = false;
    for (attribute, values) in mesh.attributes() {
        let values = match values {
            V::Float32(_) => V::Float32(vec![0.0; n]),
            V::Float32x2(_) => V::Float32x2(vec![[0.0; 2]; n]),
            V::Float32x3(_) => V::Float32x3(vec![[0.0; 3]; n]),
            V::Float32x4(_) => V::Float32x4(vec![[0.0; 4]; n]),
            _ => continue,
        };
        has_position |= attribute.id == Mesh::ATTRIBUTE_POSITION.id;
        out.insert_attribute(*attribute, values);
    }
    if !has_position {
        out.insert_attribute(Mesh::ATTRIBUTE_POSITION, vec![[0.0f32; 3]; n]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_mesh_becomes_one_degenerate_primitive_with_its_attributes() {
        let lines = Mesh::new(PrimitiveTopology::LineList, RenderAssetUsages::default());
        let d = degenerate_like(&lines);
        assert_eq!(
            (d.primitive_topology(), d.count_vertices()),
            (PrimitiveTopology::LineList, 2)
        );
        let surface = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, Vec::<[f32; 3]>::new())
            .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, Vec::<[f32; 3]>::new())
            .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, Vec::<[f32; 4]>::new())
            .with_inserted_indices(Indices::U32(Vec::new()));
        let d = degenerate_like(&surface);
        assert_eq!(d.count_vertices(), 3);
        assert!(d.indices().is_none());
        for a in [
            Mesh::ATTRIBUTE_POSITION,
            Mesh::ATTRIBUTE_NORMAL,
            Mesh::ATTRIBUTE_COLOR,
        ] {
            assert_eq!(d.attribute(a).map(|v| v.len()), Some(3));
        }
        // Every position the same point: a zero-area triangle, nothing rasterised.
        let Some(bevy::mesh::VertexAttributeValues::Float32x3(p)) = d.attribute(Mesh::ATTRIBUTE_POSITION)
        else {
            panic!("positions")
        };
        assert!(p.iter().all(|q| *q == p[0]));
    }
}
