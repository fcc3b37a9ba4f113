//! What the panels share: where controls were drawn ([`UiLayout`]), the standard views,
//! colours, rectangles in logical pixels, number formats, the colour bar. Imports no other file
//! of the workbench.

use bevy::prelude::*;
use bevy_egui::egui;

use crate::draw::ramp;

/// Where some controls were drawn last frame, in logical window pixels (for scripted input
/// and the pointer tests), and the 3D view's rectangle.
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct UiLayout {
    pub open: Option<Rect>,
    pub save_scene: Option<Rect>,
    pub reset_view: Option<Rect>,
    pub record: Option<Rect>,
    /// The 3D view between the panels.
    pub view: Option<Rect>,
    /// A solid's clipping-plane checkbox.
    pub clip: Option<Rect>,
    /// A solid's standard views, in the order of [`STANDARD_VIEWS`].
    pub standard_views: Vec<Rect>,
    /// The error banner's Dismiss button.
    pub dismiss_error: Option<Rect>,
    /// The banner's "Mesh it graded" button.
    pub open_graded: Option<Rect>,
    /// A solid file's rows of unit and up-axis buttons, and the button that takes the
    /// suggested unit.
    pub solid_unit: Option<Rect>,
    pub solid_up: Option<Rect>,
    pub suggested_unit: Option<Rect>,
}

/// The standard views of a solid (z up): name, yaw and pitch of the [`OrbitCamera`].
pub const STANDARD_VIEWS: [(&str, f32, f32); 4] = [
    ("top", 0.0, 0.0),
    ("front", 0.0, std::f32::consts::FRAC_PI_2),
    ("side", std::f32::consts::FRAC_PI_2, std::f32::consts::FRAC_PI_2),
    // Looking down the diagonal of a cube: pitch atan √2.
    ("iso", std::f32::consts::FRAC_PI_4, 0.955_316_6),
];

pub fn color32(c: [f32; 4]) -> egui::Color32 {
    egui::Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8)
}

/// An egui rectangle (points) in logical window pixels.
pub fn logical(r: egui::Rect, points_to_logical: f32) -> Rect {
    Rect::new(
        r.min.x * points_to_logical,
        r.min.y * points_to_logical,
        r.max.x * points_to_logical,
        r.max.y * points_to_logical,
    )
}

/// `v` with `decimals` places, without the sign of a value that rounds to zero ("0.0000", not
/// "-0.0000" for a round-off −1e-17).
pub fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The lower end of a range of magnitudes (|δ| over the nodes): "0" where it is round-off
/// against the upper end (a fixed or pinned node shows 1e-18 m otherwise), else 3 digits.
pub fn magnitude_floor(lo: f64, hi: f64) -> String {
    if lo.abs() <= 1e-12 * hi.abs() {
        "0".to_string()
    } else {
        format!("{lo:.3e}")
    }
}

/// The colour ramp of the fields as a bar (low values left).
pub fn color_bar(ui: &mut egui::Ui) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(220.0, 12.0), egui::Sense::hover());
    let steps = 40;
    for k in 0..steps {
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        ui.painter().rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            color32(ramp(k as f64 / (steps - 1) as f64)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_off_shows_as_zero() {
        assert_eq!(fixed(-1e-17, 4), "0.0000");
        assert_eq!(fixed(-0.0, 2), "0.00");
        assert_eq!(fixed(-0.00004, 4), "0.0000");
        assert_eq!(fixed(-0.00006, 4), "-0.0001");
        assert_eq!(fixed(1.23456, 4), "1.2346");
        assert_eq!(magnitude_floor(2.2e-18, 5.994e-3), "0");
        assert_eq!(magnitude_floor(0.0, 0.0), "0");
        assert_eq!(magnitude_floor(1.5e-6, 5.994e-3), "1.500e-6");
    }
}
