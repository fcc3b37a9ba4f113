//! The 3D view: the object drawn as a thin plate, mesh edges, lights and an orbit camera.

use bevy::asset::RenderAssetUsages;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy_egui::EguiContexts;

use super::state::Workbench;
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
        let c = nalgebra::center(&lo, &hi);
        let size = (hi - lo).norm() as f32;
        Self {
            target: Vec3::new(c.x as f32, c.y as f32, 0.0),
            yaw: 0.0,
            pitch: 0.35,
            distance: 1.6 * size,
        }
    }

    fn transform(&self) -> Transform {
        // z is the plate normal; pitch tilts the view away from straight down the normal.
        let dir = Vec3::new(
            self.yaw.sin() * self.pitch.sin(),
            -self.yaw.cos() * self.pitch.sin(),
            self.pitch.cos(),
        );
        Transform::from_translation(self.target + dir * self.distance).looking_at(self.target, Vec3::Z)
    }
}

/// Visual thickness of the plate as a fraction of the object's size.
const PLATE_THICKNESS: f32 = 0.04;

/// Builds the plate: top and bottom faces and the side walls along every boundary loop.
pub fn plate_mesh(mesh: &TriMesh2d) -> Mesh {
    let (lo, hi) = mesh.bounding_box();
    let half = 0.5 * PLATE_THICKNESS * (hi - lo).norm() as f32;
    let v = mesh.vertices();
    let n = v.len() as u32;
    let mut pos: Vec<[f32; 3]> = Vec::with_capacity(2 * v.len());
    let mut nrm: Vec<[f32; 3]> = Vec::with_capacity(2 * v.len());
    for z in [half, -half] {
        for p in v {
            pos.push([p.x as f32, p.y as f32, z]);
            nrm.push([0.0, 0.0, z.signum()]);
        }
    }
    let mut idx: Vec<u32> = Vec::with_capacity(6 * mesh.num_triangles());
    for t in mesh.triangles() {
        idx.extend([t[0] as u32, t[1] as u32, t[2] as u32]);
        idx.extend([n + t[0] as u32, n + t[2] as u32, n + t[1] as u32]);
    }
    for l in mesh.loops() {
        for i in 0..l.len() {
            let (a, b) = (v[l.nodes[i]], v[l.nodes[(i + 1) % l.len()]]);
            let d = b - a;
            let out = [d.y as f32, -d.x as f32, 0.0];
            let len = (out[0] * out[0] + out[1] * out[1]).sqrt().max(f32::MIN_POSITIVE);
            let out = [out[0] / len, out[1] / len, 0.0];
            let base = pos.len() as u32;
            for (p, z) in [(a, half), (b, half), (b, -half), (a, -half)] {
                pos.push([p.x as f32, p.y as f32, z]);
                nrm.push(out);
            }
            idx.extend([base, base + 3, base + 2, base, base + 2, base + 1]);
        }
    }
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, nrm)
        .with_inserted_indices(Indices::U32(idx))
}

/// The mesh edges as a line list just above the top face.
pub fn edge_mesh(mesh: &TriMesh2d) -> Mesh {
    let (lo, hi) = mesh.bounding_box();
    let z = (0.5 * PLATE_THICKNESS + 0.002) * (hi - lo).norm() as f32;
    let mut edges: Vec<(usize, usize)> = mesh
        .triangles()
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let v = mesh.vertices();
    let pos: Vec<[f32; 3]> = edges
        .iter()
        .flat_map(|&(a, b)| {
            [
                [v[a].x as f32, v[a].y as f32, z],
                [v[b].x as f32, v[b].y as f32, z],
            ]
        })
        .collect();
    Mesh::new(PrimitiveTopology::LineList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
}

fn setup(
    mut commands: Commands,
    bench: Res<Workbench>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut egui_settings: ResMut<bevy_egui::EguiGlobalSettings>,
) {
    let orbit = OrbitCamera::framing(&bench.mesh);
    commands.insert_resource(orbit);
    commands.spawn((Camera3d::default(), orbit.transform()));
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
            illuminance: 8_000.0,
            ..default()
        },
        Transform::from_xyz(0.3, -0.5, 1.0).looking_at(Vec3::ZERO, Vec3::Z),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 600.0,
        ..default()
    });
    commands.spawn((
        Mesh3d(meshes.add(plate_mesh(&bench.mesh))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.93, 0.62, 0.28),
            perceptual_roughness: 0.8,
            ..default()
        })),
        PlateMesh,
    ));
    commands.spawn((
        Mesh3d(meshes.add(edge_mesh(&bench.mesh))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.15, 0.1, 0.05),
            unlit: true,
            ..default()
        })),
        EdgeLines,
    ));
}

/// Rebuilds the geometry when the mesh changes and applies the edge toggle.
fn sync_geometry(
    bench: Res<Workbench>,
    mut last: Local<u64>,
    mut meshes: ResMut<Assets<Mesh>>,
    plate: Query<&Mesh3d, With<PlateMesh>>,
    mut edges: Query<(&Mesh3d, &mut Visibility), With<EdgeLines>>,
    mut orbit: ResMut<OrbitCamera>,
) {
    if bench.revision != *last {
        *last = bench.revision;
        for h in &plate {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = plate_mesh(&bench.mesh);
            }
        }
        for (h, _) in &edges {
            if let Some(mut m) = meshes.get_mut(&h.0) {
                *m = edge_mesh(&bench.mesh);
            }
        }
        *orbit = OrbitCamera::framing(&bench.mesh);
    }
    for (_, mut vis) in &mut edges {
        *vis = if bench.show_edges {
            Visibility::Visible
        } else {
            Visibility::Hidden
        };
    }
}

/// Left-drag orbits, right-drag pans, the wheel zooms (unless the pointer is over the UI).
fn orbit_input(
    mut contexts: EguiContexts,
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut orbit: ResMut<OrbitCamera>,
) -> Result {
    if contexts.ctx_mut()?.egui_wants_pointer_input() {
        return Ok(());
    }
    let d = motion.delta;
    if buttons.pressed(MouseButton::Left) {
        orbit.yaw -= 0.008 * d.x;
        orbit.pitch = (orbit.pitch - 0.008 * d.y).clamp(0.0, 1.5);
    }
    if buttons.pressed(MouseButton::Right) || buttons.pressed(MouseButton::Middle) {
        let k = 0.0015 * orbit.distance;
        let (s, c) = orbit.yaw.sin_cos();
        let right = Vec3::new(c, s, 0.0);
        let up = Vec3::new(-s, c, 0.0);
        orbit.target += (-d.x * right + d.y * up) * k;
    }
    if scroll.delta.y != 0.0 {
        orbit.distance *= (1.0 - 0.1 * scroll.delta.y.clamp(-3.0, 3.0)).max(0.2);
    }
    Ok(())
}

fn apply_orbit(orbit: Res<OrbitCamera>, mut cams: Query<&mut Transform, With<Camera3d>>) {
    if orbit.is_changed() {
        for mut t in &mut cams {
            *t = orbit.transform();
        }
    }
}

/// The 3D view (needs the render plugins).
pub fn plugin(app: &mut App) {
    app.insert_resource(ClearColor(Color::srgb(0.12, 0.13, 0.15)))
        .add_systems(Startup, setup)
        .add_systems(Update, (sync_geometry, orbit_input, apply_orbit).chain());
}
