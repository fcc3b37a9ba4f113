//! Pointer input in the 3D view: a left click on the boundary places the next finger (on a
//! solid: picks the surface node under it, by a ray cast on the drawn deformed surface), a
//! left-drag that starts on a finger moves it along the boundary, any other left-drag orbits,
//! a right- or middle-drag pans, the wheel zooms.
//!
//! Everything is read from the window's events (cursor moves, buttons, wheel, in their order)
//! and mapped through the camera that draws the frame ([`PickRay::through_cursor`]); the ray is cast against the
//! plate as drawn (deformed and exaggerated, [`crate::draw::plate_geometry`]). The pointer
//! belongs to the 3D view only inside that camera's viewport and when no egui window or popup
//! is under it and no egui widget holds it.

use bevy::input::ButtonState;
use bevy::input::mouse::MouseScrollUnit;
use bevy::prelude::*;
use bevy::window::{PrimaryWindow, WindowEvent};
use bevy_egui::{EguiContexts, egui};
use nalgebra::Point3;

use super::modes::DrawnSolid;
use super::picking::{self, PickPoints, PickRay, PickSurface, PickTolerance};
use super::state::{Workbench, WorkbenchCommand};
use super::view::{self, OrbitCamera, WorkbenchCamera};

/// Movement (logical pixels) after which a press becomes a drag.
pub const DRAG_THRESHOLD: f32 = 4.0;
/// Orbit speed, radians per logical pixel.
pub const ORBIT_SPEED: f32 = 0.008;
/// A press this close to a finger marker (logical pixels, beyond the marker's radius) grabs it.
pub const GRAB_PIXELS: f64 = 8.0;
/// A click this close to the boundary (logical pixels, when it misses the plate) places a finger.
pub const PICK_PIXELS: f64 = 12.0;

/// What the pointer is doing in the 3D view.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Gesture {
    #[default]
    Idle,
    /// The left button went down in the view and has not moved yet; `finger` is the finger
    /// (0 still, 1 moving) whose marker is under the press.
    Pressed {
        at: Vec2,
        finger: Option<usize>,
    },
    /// Moving finger 0 or 1 along the boundary.
    DragFinger(usize),
    /// Moving a solid's picked point (index into its picks) along the drawn surface.
    DragPick(usize),
    Orbit,
    Pan,
}

/// The pointer's gesture and its last position (logical window pixels).
#[derive(Resource, Debug, Default)]
pub struct PointerState {
    pub gesture: Gesture,
    last: Option<Vec2>,
    /// Where and when (real seconds) the last click on the view was released.
    last_click: Option<(Vec2, f64)>,
}

/// Two clicks within this time (s) and distance (logical pixels) make a double-click.
const DOUBLE_CLICK: (f64, f32) = (0.45, 6.0);

/// The drawn plate as a picking surface, and the boundary nodes where they are drawn, rebuilt
/// when the mesh or its drawn shape changes.
#[derive(Default)]
pub struct PickCache {
    key: Option<(u64, u64)>,
    surface: Option<PickSurface>,
    boundary: PickPoints,
}

impl PickCache {
    fn refresh(&mut self, bench: &Workbench) {
        let key = (bench.revision, bench.shape_revision);
        if self.key == Some(key) {
            return;
        }
        let pts = view::drawn_points(bench);
        let g = crate::draw::plate_geometry(&bench.mesh, &pts);
        self.surface = PickSurface::new(&g.positions, &g.indices);
        let z = f64::from(crate::draw::plate_half_thickness(&bench.mesh));
        self.boundary = PickPoints::new(
            bench
                .mesh
                .loops()
                .iter()
                .flat_map(|l| l.nodes.iter().copied())
                .map(|k| (Point3::new(pts[k].x, pts[k].y, z), k))
                .collect(),
        );
        self.key = Some(key);
    }

    /// The boundary node the ray designates, if any.
    pub fn boundary_node(&mut self, bench: &Workbench, ray: &PickRay) -> Option<usize> {
        self.refresh(bench);
        let tol = PickTolerance {
            world: 0.05 * f64::from(crate::draw::plate_size(&bench.mesh)),
            pixels: PICK_PIXELS,
        };
        picking::pick(self.surface.as_ref(), &self.boundary, ray, tol).map(|p| p.id)
    }
}

/// The drawn surface of the solid as a picking surface and its surface nodes where they are
/// drawn, rebuilt when the solid or its drawn shape changes.
#[derive(Default)]
pub struct SolidPickCache {
    key: Option<(u64, u64, u64, Option<u64>)>,
    surface: Option<PickSurface>,
    nodes: PickPoints,
}

impl SolidPickCache {
    fn refresh(&mut self, bench: &Workbench, drawn: &DrawnSolid) {
        let (Some(solid), Some(settings)) = (&bench.solid, &bench.scene.solid) else {
            self.key = None;
            self.surface = None;
            self.nodes = PickPoints::default();
            return;
        };
        let key = (
            bench.revision,
            solid.shape_revision,
            settings.exaggeration.to_bits(),
            drawn.drawn.as_ref().map(|(k, _)| *k),
        );
        if self.key == Some(key) {
            return;
        }
        let pts = drawn_solid_points(drawn, solid, settings);
        // A mode that draws the solid itself draws the whole surface (no clipping plane).
        let clip = settings.clip.as_ref().filter(|_| drawn.drawn.is_none());
        let faces = solid.drawn_faces(clip, &pts);
        let g = crate::draw::solid_geometry(&faces, &pts);
        self.surface = PickSurface::new(&g.positions, &g.indices);
        // The surface nodes that are drawn (a clipping plane hides some; cut faces are inside).
        let mut drawn = vec![false; pts.len()];
        for &k in &g.nodes {
            drawn[k] = true;
        }
        self.nodes = PickPoints::new(
            solid
                .mesh
                .surface_nodes()
                .iter()
                .filter(|&&k| drawn[k])
                .map(|&k| (pts[k], k))
                .collect(),
        );
        self.key = Some(key);
    }

    /// Where the ray meets the drawn (deformed, clipped) surface of the solid.
    pub fn surface_point(
        &mut self,
        bench: &Workbench,
        drawn: &DrawnSolid,
        ray: &PickRay,
    ) -> Option<Point3<f64>> {
        self.refresh(bench, drawn);
        self.surface.as_ref()?.cast(ray).map(|h| h.point)
    }

    /// The surface node the ray designates: the node nearest to where the ray meets the drawn
    /// surface (never one hidden behind it), or beside the surface the node nearest on screen.
    pub fn surface_node(&mut self, bench: &Workbench, drawn: &DrawnSolid, ray: &PickRay) -> Option<usize> {
        self.refresh(bench, drawn);
        let size = f64::from(crate::draw::solid_size(&bench.solid.as_ref()?.mesh));
        let tol = PickTolerance {
            world: 0.1 * size,
            pixels: PICK_PIXELS,
        };
        picking::pick(self.surface.as_ref(), &self.nodes, ray, tol).map(|p| p.id)
    }
}

/// Where the solid's nodes are drawn: by the active mode when it draws the solid itself (the
/// pick-up), else deformed by the exaggerated sag.
fn drawn_solid_points(
    drawn: &DrawnSolid,
    solid: &super::solid_bench::SolidBench,
    settings: &crate::scene::SolidScene,
) -> Vec<Point3<f64>> {
    match &drawn.drawn {
        Some((_, p)) => p.to_vec(),
        None => solid.drawn_points(settings.exaggeration),
    }
}

/// The solid's picked point (index into its picks) whose marker is under the ray and not
/// hidden behind the drawn surface.
pub fn pick_under(
    bench: &Workbench,
    drawn: &DrawnSolid,
    cache: &mut SolidPickCache,
    ray: &PickRay,
) -> Option<usize> {
    let (solid, settings) = (bench.solid.as_ref()?, bench.scene.solid.as_ref()?);
    let pts = drawn_solid_points(drawn, solid, settings);
    let r = f64::from(super::solid_meshes::pick_marker_radius(&solid.mesh));
    let markers = PickPoints::new(
        solid
            .picked
            .iter()
            .enumerate()
            .filter(|(_, k)| **k < pts.len())
            .map(|(i, &k)| (pts[k], i))
            .collect(),
    );
    let (i, p, px) = markers.nearest_to_ray(ray)?;
    let (t, _) = ray.nearest_to(&p);
    let visible = cache
        .surface_point(bench, drawn, ray)
        .is_none_or(|hit| (hit - p).norm() <= 3.0 * r || (hit - ray.origin).norm() >= t - r);
    (visible && px <= r / ray.pixel_size(t) + GRAB_PIXELS).then_some(i)
}

/// The finger (0 still, 1 moving) whose marker is under the ray.
pub fn finger_under(bench: &Workbench, ray: &PickRay) -> Option<usize> {
    let f = bench.scene.fingers?;
    let pts = view::drawn_points(bench);
    let z = f64::from(crate::draw::overlay_z(&bench.mesh));
    let r = f64::from(view::finger_marker_radius(&bench.mesh));
    let markers = PickPoints::new(
        f.iter()
            .enumerate()
            .filter(|(_, k)| **k < pts.len())
            .map(|(which, &k)| (Point3::new(pts[k].x, pts[k].y, z), which))
            .collect(),
    );
    let (which, p, px) = markers.nearest_to_ray(ray)?;
    let (t, _) = ray.nearest_to(&p);
    (px <= r / ray.pixel_size(t) + GRAB_PIXELS).then_some(which)
}

/// True when the pointer at `cursor` (logical window pixels) belongs to the 3D view.
/// `to_points` converts logical pixels to egui points.
pub fn over_view(ctx: &egui::Context, camera: &Camera, cursor: Vec2, to_points: f32) -> bool {
    let in_viewport = camera.logical_viewport_rect().is_some_and(|r| r.contains(cursor));
    // Panels live on egui's background layer, beside the viewport; windows and popups (the
    // file browser, combo boxes) float over it on other layers.
    let p = egui::pos2(cursor.x * to_points, cursor.y * to_points);
    let floating = ctx
        .layer_id_at(p)
        .is_some_and(|l| l.order != egui::Order::Background);
    in_viewport && !floating && !ctx.egui_is_using_pointer()
}

/// Clicks, finger drags, orbit, pan and zoom (see the module documentation). The window's
/// events are taken in the order they happened — a press is handled where the pointer was when
/// the button went down, even when a slow frame brings the press, the moves and the release
/// together — and not from the per-frame button and cursor state.
#[allow(clippy::too_many_arguments)]
pub fn pointer_input(
    mut contexts: EguiContexts,
    mut events: MessageReader<WindowEvent>,
    window: Single<(Entity, &Window), With<PrimaryWindow>>,
    camera: Single<(&Camera, &GlobalTransform), With<WorkbenchCamera>>,
    bench: Res<Workbench>,
    drawn: Res<DrawnSolid>,
    recorder: Res<super::record::Recorder>,
    mut orbit: ResMut<OrbitCamera>,
    mut state: ResMut<PointerState>,
    mut cache: Local<PickCache>,
    mut solid_cache: Local<SolidPickCache>,
    time: Res<Time<Real>>,
    mut out: MessageWriter<WorkbenchCommand>,
) -> Result {
    let now = time.elapsed_secs_f64();
    let ctx = contexts.ctx_mut()?;
    let (window_id, win) = *window;
    let (cam, gt) = *camera;
    let to_points = win.scale_factor() / ctx.pixels_per_point();
    if recorder.is_active() {
        events.clear();
        state.gesture = Gesture::Idle;
        return Ok(());
    }
    if state.last.is_none() {
        state.last = win.cursor_position();
    }
    // Fingers are placed and moved on the object, not in the planning mode.
    let editable = bench.planning.is_none() && bench.solid.is_none();
    let ray_at = |c: Vec2| PickRay::through_cursor(cam, gt, c);
    for event in events.read() {
        match event {
            WindowEvent::CursorMoved(m) if m.window == window_id => {
                let c = m.position;
                let delta = state.last.map_or(Vec2::ZERO, |l| c - l);
                state.last = Some(c);
                let mut step = delta;
                if let Gesture::Pressed { at, finger } = state.gesture
                    && (c - at).length() > DRAG_THRESHOLD
                {
                    state.gesture = match finger {
                        None => Gesture::Orbit,
                        Some(i) if bench.solid.is_some() => Gesture::DragPick(i),
                        Some(i) => Gesture::DragFinger(i),
                    };
                    step = c - at;
                }
                match state.gesture {
                    Gesture::DragFinger(which) => {
                        if let Some(node) = ray_at(c).and_then(|r| cache.boundary_node(&bench, &r))
                            && bench.scene.fingers.is_some_and(|f| f[which] != node)
                        {
                            out.write(WorkbenchCommand::SetFinger { which, node });
                        }
                    }
                    Gesture::DragPick(index) => {
                        if let Some(node) =
                            ray_at(c).and_then(|r| solid_cache.surface_node(&bench, &drawn, &r))
                            && bench
                                .solid
                                .as_ref()
                                .is_some_and(|s| s.picked.get(index).is_some_and(|&k| k != node))
                        {
                            out.write(WorkbenchCommand::MoveSolidPick { index, node });
                        }
                    }
                    Gesture::Orbit => {
                        orbit.yaw -= ORBIT_SPEED * step.x;
                        orbit.pitch =
                            (orbit.pitch - ORBIT_SPEED * step.y).clamp(0.0, std::f32::consts::FRAC_PI_2);
                    }
                    Gesture::Pan => {
                        if let Some(r) = ray_at(c) {
                            // Drag the scene with the pointer: one pixel at the target's depth.
                            let px = r.pixel_size(f64::from(orbit.distance)) as f32;
                            orbit.target += (-step.x * *gt.right() + step.y * *gt.up()) * px;
                        }
                    }
                    Gesture::Idle | Gesture::Pressed { .. } => {}
                }
            }
            WindowEvent::CursorLeft(m) if m.window == window_id => state.last = None,
            WindowEvent::MouseButtonInput(b) if b.window == window_id => {
                let at = state.last.filter(|&c| over_view(ctx, cam, c, to_points));
                match (b.button, b.state) {
                    (MouseButton::Left, ButtonState::Pressed) => {
                        state.gesture = at.map_or(Gesture::Idle, |at| Gesture::Pressed {
                            at,
                            finger: ray_at(at).and_then(|r| {
                                if editable {
                                    finger_under(&bench, &r)
                                } else {
                                    pick_under(&bench, &drawn, &mut solid_cache, &r)
                                }
                            }),
                        });
                    }
                    (MouseButton::Left, ButtonState::Released) => {
                        // A click (no drag) on a solid picks what is under it, marker or not.
                        if let Gesture::Pressed { at, finger } = state.gesture
                            && (finger.is_none() || bench.solid.is_some())
                        {
                            if editable
                                && let Some(node) = ray_at(at).and_then(|r| cache.boundary_node(&bench, &r))
                            {
                                out.write(WorkbenchCommand::PlaceNode(node));
                            }
                            if bench.solid.is_some()
                                && let Some(node) =
                                    ray_at(at).and_then(|r| solid_cache.surface_node(&bench, &drawn, &r))
                            {
                                out.write(WorkbenchCommand::PickSolidNode(node));
                            }
                            // A double-click on the solid turns the view about the point clicked.
                            let double = state.last_click.is_some_and(|(p, t)| {
                                now - t <= DOUBLE_CLICK.0 && (p - at).length() <= DOUBLE_CLICK.1
                            });
                            if double
                                && bench.solid.is_some()
                                && let Some(p) =
                                    ray_at(at).and_then(|r| solid_cache.surface_point(&bench, &drawn, &r))
                            {
                                orbit.target = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
                            }
                            state.last_click = (!double).then_some((at, now));
                        }
                        if state.gesture != Gesture::Pan {
                            state.gesture = Gesture::Idle;
                        }
                    }
                    (MouseButton::Right | MouseButton::Middle, ButtonState::Pressed)
                        if at.is_some() && state.gesture == Gesture::Idle =>
                    {
                        state.gesture = Gesture::Pan;
                    }
                    (MouseButton::Right | MouseButton::Middle, ButtonState::Released)
                        if state.gesture == Gesture::Pan =>
                    {
                        state.gesture = Gesture::Idle;
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseWheel(w)
                if w.window == window_id && state.last.is_some_and(|c| over_view(ctx, cam, c, to_points)) =>
            {
                let steps = match w.unit {
                    MouseScrollUnit::Line => w.y,
                    MouseScrollUnit::Pixel => w.y / 40.0,
                };
                orbit.distance *= (1.0 - 0.1 * steps.clamp(-3.0, 3.0)).max(0.2);
            }
            _ => {}
        }
    }
    Ok(())
}

/// Clicks, drags and the wheel in the 3D view (needs the view and egui plugins).
pub fn plugin(app: &mut App) {
    app.init_resource::<PointerState>()
        .add_systems(Update, pointer_input.in_set(view::ViewSystems::Input));
}
