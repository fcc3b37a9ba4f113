//! The pick-up mode's view: the table, the object in the shown state, the fingertips as
//! translucent spheres, the contact nodes coloured by their state, their friction cones and
//! the contact forces.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::PrimitiveTopology;
use bevy::prelude::*;
use nalgebra::{Point3, Vector3};

use super::panel::{PickupLayout, entry, publish, store_layout};
use super::{PickupCommand, PickupMode, PickupSystems};
use crate::app::mode_panel::ModePanels;
use crate::app::solid_meshes::{
    PICKS, SolidDrawSystems, SolidEdges, SolidGhost, SolidSurface, TablePlane, node_colored_surface_mesh,
    surface_edge_mesh, table_mesh,
};
use crate::app::state::Workbench;
use crate::app::view::{HomeView, OrbitCamera};
use crate::draw::solid_size;
use crate::pickup::{Body, Status};

/// The mode's entities: the object's surface and edges, the table and the two fingertips.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub enum PickupPart {
    Surface,
    Edges,
    Table,
    /// Fingertip 0 (F1) or 1 (F2).
    Finger(usize),
}

/// Gizmos of the contacts, cones and forces: drawn in front, since they sit where the object
/// meets the fingertips and the table.
#[derive(Default, Reflect, GizmoConfigGroup)]
pub struct PickupGizmos;

/// Colour of the object's surface.
const OBJECT: [f32; 4] = [0.80, 0.72, 0.86, 1.0];
/// Colours of sticking and sliding contact nodes.
pub const STICK: Color = Color::srgb(0.2, 0.85, 0.35);
pub const SLIP: Color = Color::srgb(0.95, 0.25, 0.2);
/// Colour of the force arrows.
const FORCE: Color = Color::srgb(0.95, 0.9, 0.2);

fn setup_view(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let empty = |t| Mesh::new(t, RenderAssetUsages::default());
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::TriangleList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::WHITE,
            perceptual_roughness: 0.6,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Surface,
    ));
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::LineList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgba(0.05, 0.04, 0.08, 0.3),
            unlit: true,
            alpha_mode: AlphaMode::Blend,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Edges,
    ));
    commands.spawn((
        Mesh3d(meshes.add(empty(PrimitiveTopology::TriangleList))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.42, 0.44, 0.47),
            perceptual_roughness: 0.95,
            ..default()
        })),
        Visibility::Hidden,
        PickupPart::Table,
    ));
    let sphere = meshes.add(Sphere::new(1.0).mesh().uv(48, 24));
    for (k, color) in PICKS.iter().enumerate() {
        commands.spawn((
            Mesh3d(sphere.clone()),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: color.with_alpha(0.3),
                alpha_mode: AlphaMode::Blend,
                perceptual_roughness: 0.3,
                ..default()
            })),
            Transform::default(),
            Visibility::Hidden,
            PickupPart::Finger(k),
        ));
    }
}

type SolidPartsQuery<'w, 's> = Query<
    'w,
    's,
    &'static mut Visibility,
    (
        Or<(
            With<SolidSurface>,
            With<SolidEdges>,
            With<SolidGhost>,
            With<TablePlane>,
        )>,
        Without<PickupPart>,
    ),
>;

/// The camera's opening view of the pick-up: the object in its resting pose and where the
/// lift takes it, from the front, above and a little to the side (as
/// [`OrbitCamera::framing_solid`]).
fn framing_posed(mode: &PickupMode, lift: f64) -> OrbitCamera {
    let (lo, mut hi) = crate::mesh::bounding_box_3d(&mode.posed);
    hi.z += lift;
    let c = nalgebra::center(&lo, &hi);
    OrbitCamera {
        target: Vec3::new(c.x as f32, c.y as f32, c.z as f32),
        yaw: 0.5,
        pitch: 1.1,
        distance: 2.0 * (hi - lo).norm() as f32,
    }
}

/// Draws the object in the shown state, the table and the fingertips while the mode is on
/// (and hides the solid view's sag, edges, ghost and table, which the solid view
/// ([`SolidDrawSystems`]) shows). Entering the mode frames the object in its resting pose and
/// its lift.
#[allow(clippy::too_many_arguments)]
fn sync_view(
    bench: Res<Workbench>,
    mode: Option<Res<PickupMode>>,
    mut last: Local<Option<(u64, u64, u64)>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut parts: Query<(&PickupPart, &Mesh3d, &mut Visibility, &mut Transform)>,
    mut solid: SolidPartsQuery,
    mut orbit: ResMut<OrbitCamera>,
    mut home: ResMut<HomeView>,
) {
    let (Some(mode), Some(settings)) = (mode.as_deref(), bench.scene.pickup) else {
        *last = None;
        for (_, _, mut v, _) in &mut parts {
            v.set_if_neq(Visibility::Hidden);
        }
        return;
    };
    for mut v in &mut solid {
        v.set_if_neq(Visibility::Hidden);
    }
    let key = (bench.revision, mode.revision, settings.radius.to_bits());
    if *last != Some(key) {
        let entered = last.is_none_or(|l| l.0 != key.0);
        *last = Some(key);
        if entered {
            *orbit = framing_posed(mode, settings.lift);
            home.0 = *orbit;
        }
        let pts = &mode.points;
        let size = solid_size(&mode.mesh);
        for (part, h, _, _) in &parts {
            let m = match part {
                PickupPart::Surface => {
                    let colors = vec![OBJECT; pts.len()];
                    node_colored_surface_mesh(&mode.mesh, pts, &colors)
                }
                PickupPart::Edges => surface_edge_mesh(&mode.mesh, pts),
                PickupPart::Table => {
                    let (lo, hi) = crate::mesh::bounding_box_3d(&mode.posed);
                    let c = nalgebra::center(&lo, &hi);
                    // Just below z = 0, so the base does not flicker against the table.
                    table_mesh(c.x as f32, c.y as f32, 1.5 * size, -1e-4 * size)
                }
                PickupPart::Finger(_) => continue,
            };
            if let Some(mut slot) = meshes.get_mut(&h.0) {
                *slot = m;
            }
        }
    }
    let centres = mode.finger_centres(settings.shown, settings.radius);
    let radius = mode.run.as_ref().map_or(settings.radius, |r| r.result.radius) as f32;
    for (part, _, mut v, mut t) in &mut parts {
        let show = match part {
            PickupPart::Edges => bench.scene.view.show_edges,
            PickupPart::Finger(k) => match centres {
                Some(c) => {
                    let p = c[*k];
                    let next = Transform::from_xyz(p.x as f32, p.y as f32, p.z as f32)
                        .with_scale(Vec3::splat(radius));
                    if *t != next {
                        *t = next;
                    }
                    true
                }
                None => false,
            },
            _ => true,
        };
        v.set_if_neq(if show {
            Visibility::Visible
        } else {
            Visibility::Hidden
        });
    }
}

/// How a contact of the shown state is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMark {
    pub node: usize,
    pub body: Body,
    pub status: Status,
    /// [`STICK`] or [`SLIP`].
    pub color: Color,
    /// Where it is drawn: the node in the shown state.
    pub at: Point3<f64>,
    /// The body's unit normal at the node, pointing into the body: the axis of the drawn cone
    /// (the force on the object lies in the cone about the opposite direction).
    pub axis: Vector3<f64>,
    /// Half-angle of the friction cone, atan μ of the body.
    pub half_angle: f64,
    /// The force the body exerts on the node (N).
    pub force: Vector3<f64>,
}

/// The contacts of the shown state as drawn (empty before a run).
pub fn contact_marks(mode: &PickupMode, shown: Option<usize>) -> Vec<ContactMark> {
    let (Some(run), Some(i)) = (&mode.run, mode.shown_index(shown)) else {
        return Vec::new();
    };
    let centres = run.finger_centres(i);
    let s = &run.inputs.settings;
    run.state(i)
        .contacts
        .active()
        .map(|p| {
            let at = mode.points[p.node];
            let (axis, mu) = match p.body.finger() {
                Some(f) => (
                    (centres[f] - at).try_normalize(0.0).unwrap_or(-Vector3::z()),
                    s.mu_finger,
                ),
                None => (-Vector3::z(), s.mu_table),
            };
            ContactMark {
                node: p.node,
                body: p.body,
                status: p.status,
                color: if p.status == Status::Slip { SLIP } else { STICK },
                at,
                axis,
                half_angle: mu.atan(),
                force: p.force,
            }
        })
        .collect()
}

/// A friction cone: apex `p`, unit `axis`, half-angle `half`, generators of length `len`.
fn draw_cone(gizmos: &mut Gizmos<PickupGizmos>, p: Vec3, axis: Vec3, half: f32, len: f32, color: Color) {
    let rot = Quat::from_rotation_arc(Vec3::Z, axis);
    let (c, s) = (half.cos(), half.sin());
    for k in 0..8 {
        let phi = k as f32 * std::f32::consts::TAU / 8.0;
        let d = rot * Vec3::new(s * phi.cos(), s * phi.sin(), c);
        gizmos.line(p, p + d * len, color);
    }
    gizmos
        .circle(Isometry3d::new(p + axis * (len * c), rot), len * s, color)
        .resolution(24);
}

/// The contacts of the shown state (stick / slip), their friction cones and forces; before
/// a run, the two placed points.
fn draw_contacts(bench: Res<Workbench>, mode: Option<Res<PickupMode>>, mut gizmos: Gizmos<PickupGizmos>) {
    let (Some(mode), Some(settings)) = (mode.as_deref(), bench.scene.pickup) else {
        return;
    };
    let size = solid_size(&mode.mesh);
    let v3 = |p: Vector3<f64>| Vec3::new(p.x as f32, p.y as f32, p.z as f32);
    let Some(run) = &mode.run else {
        if let Some(nodes) = mode.placement {
            for (k, node) in nodes.iter().enumerate() {
                let at = v3(mode.points[*node].coords);
                gizmos
                    .sphere(Isometry3d::from_translation(at), 0.012 * size, PICKS[k])
                    .resolution(12);
            }
        }
        return;
    };
    let arrow = 0.15 * size / run.max_force.max(f64::MIN_POSITIVE) as f32;
    for m in contact_marks(mode, settings.shown) {
        let x = v3(m.at.coords);
        let (dot, cone) = if m.body == Body::Table {
            (0.004, 0.035)
        } else {
            (0.007, 0.09)
        };
        gizmos
            .sphere(Isometry3d::from_translation(x), dot * size, m.color)
            .resolution(8);
        draw_cone(
            &mut gizmos,
            x,
            v3(m.axis),
            m.half_angle as f32,
            cone * size,
            m.color.with_alpha(0.55),
        );
        let f = v3(m.force) * arrow;
        if f.length() > 1e-4 * size {
            gizmos.arrow(x - f, x, FORCE);
        }
    }
}

/// ← and → step through the recorded states, Home and End jump to the first and the last
/// (not while a text field has the keyboard).
fn step_keys(
    keys: Res<ButtonInput<KeyCode>>,
    bench: Res<Workbench>,
    mode: Res<PickupMode>,
    mut contexts: bevy_egui::EguiContexts,
    mut out: MessageWriter<PickupCommand>,
) -> Result {
    if contexts.ctx_mut()?.egui_wants_keyboard_input() {
        return Ok(());
    }
    let (Some(run), Some(shown)) = (
        &mode.run,
        mode.shown_index(bench.scene.pickup.and_then(|p| p.shown)),
    ) else {
        return Ok(());
    };
    let last = run.result.states.len().saturating_sub(1);
    let target = if keys.just_pressed(KeyCode::ArrowRight) {
        (shown + 1).min(last)
    } else if keys.just_pressed(KeyCode::ArrowLeft) {
        shown.saturating_sub(1)
    } else if keys.just_pressed(KeyCode::Home) {
        0
    } else if keys.just_pressed(KeyCode::End) {
        last
    } else {
        return Ok(());
    };
    if target != shown {
        out.write(PickupCommand::SetShown(target));
    }
    Ok(())
}

/// The mode's view (the object in the shown state, the table, the fingertips, the contacts),
/// its panels and their layout record; needs the render and egui plugins.
pub fn view_plugin(app: &mut App) {
    app.init_resource::<ModePanels>();
    app.world_mut().resource_mut::<ModePanels>().add_entry(entry);
    app.insert_gizmo_config(
        PickupGizmos,
        GizmoConfig {
            depth_bias: -1.0,
            line: GizmoLineConfig {
                width: 1.5,
                ..default()
            },
            ..default()
        },
    )
    .init_resource::<PickupLayout>()
    .add_systems(Startup, setup_view)
    .add_systems(
        Update,
        (
            (sync_view, draw_contacts)
                .after(SolidDrawSystems)
                .after(PickupSystems),
            publish.run_if(resource_exists::<PickupMode>).after(PickupSystems),
            step_keys.run_if(resource_exists::<PickupMode>),
        ),
    )
    .add_systems(bevy_egui::EguiPrimaryContextPass, store_layout);
}
