//! Captured and stored images as RGB: a window capture, a PNG read back, and whether an image
//! is blank. Shared by the screenshots and the recorder; imports no other file of the
//! workbench.

use std::path::Path;

use bevy::prelude::*;

use crate::report::raster::RgbImage;

/// Reads a PNG (a reference image, say) as RGB.
pub fn load_png(path: &Path) -> Result<RgbImage, String> {
    use bevy::asset::RenderAssetUsages;
    use bevy::image::{CompressedImageFormats, ImageSampler, ImageType};
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let image = Image::from_buffer(
        &bytes,
        ImageType::Extension("png"),
        CompressedImageFormats::NONE,
        true,
        ImageSampler::Default,
        RenderAssetUsages::MAIN_WORLD,
    )
    .map_err(|e| format!("{}: not a PNG image: {e}", path.display()))?;
    captured_rgb(&image)
}

/// The RGB pixels of a captured window image.
pub fn captured_rgb(image: &Image) -> Result<RgbImage, String> {
    let rgb = image
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("cannot convert the captured image: {e}"))?
        .to_rgb8();
    let (w, h) = (rgb.width(), rgb.height());
    RgbImage::new(w, h, rgb.into_raw()).map_err(|e| e.to_string())
}

/// Standard deviation of the RGB channels, in 0–255 units: near zero for a blank image.
pub fn rgb_spread(rgb: &[u8]) -> f64 {
    if rgb.is_empty() {
        return 0.0;
    }
    let n = rgb.len() as f64;
    let mean = rgb.iter().map(|&v| v as f64).sum::<f64>() / n;
    (rgb.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt()
}
