//! Raster images for snapshot tests and animations: an RGB buffer, the snapshot metric
//! (fraction of pixels whose colour differs by more than a threshold) and an animated-GIF
//! writer that stores only what changes between frames.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Errors of image comparison and animation writing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    /// The buffer does not hold `width × height × 3` bytes.
    #[error("an image of {width} × {height} pixels needs {expected} bytes of RGB, got {got}")]
    BufferSize {
        width: u32,
        height: u32,
        expected: usize,
        got: usize,
    },
    /// Two images to compare (or two frames of one animation) differ in size.
    /// How to fix: render the reference at the same window size (see `screenshots/make.sh`).
    #[error("image sizes differ: {a:?} against {b:?}")]
    SizeMismatch { a: (u32, u32), b: (u32, u32) },
    /// GIF frames are limited to 65,535 pixels a side, and must not be empty.
    #[error("a GIF frame cannot be {width} × {height} pixels")]
    GifFrameSize { width: u32, height: u32 },
    /// The animation has no frames.
    #[error("an animation needs at least one frame")]
    NoFrames,
    /// Frames per second must be positive and finite.
    #[error("invalid frame rate {0} (frames per second must be positive)")]
    FrameRate(f64),
    /// The file could not be created or written, or the encoder failed.
    #[error("cannot write {}: {message}", path.display())]
    Write { path: PathBuf, message: String },
}

/// An 8-bit sRGB image, rows top to bottom, three bytes a pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl RgbImage {
    /// An image over `data` (`width × height × 3` bytes).
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, ImageError> {
        let expected = width as usize * height as usize * 3;
        if data.len() != expected {
            return Err(ImageError::BufferSize {
                width,
                height,
                expected,
                got: data.len(),
            });
        }
        Ok(Self { width, height, data })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB bytes, rows top to bottom.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// The colour at (x, y) (x to the right, y down).
    ///
    /// # Panics
    /// If (x, y) is outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside the image"
        );
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// The image shrunk by an integer `factor` (each output pixel is the mean of a
    /// `factor × factor` block; a partial block at the right or bottom edge is dropped).
    /// A factor of 0 or 1 returns a copy.
    pub fn downscale(&self, factor: u32) -> Self {
        if factor <= 1 {
            return self.clone();
        }
        let (w, h) = ((self.width / factor).max(1), (self.height / factor).max(1));
        let f = factor.min(self.width).min(self.height).max(1) as usize;
        let mut data = Vec::with_capacity(w as usize * h as usize * 3);
        for y in 0..h as usize {
            for x in 0..w as usize {
                let mut acc = [0u32; 3];
                for dy in 0..f {
                    let row = (y * f + dy) * self.width as usize;
                    for dx in 0..f {
                        let i = 3 * (row + x * f + dx);
                        for (a, &v) in acc.iter_mut().zip(&self.data[i..i + 3]) {
                            *a += u32::from(v);
                        }
                    }
                }
                let n = (f * f) as u32;
                data.extend(acc.map(|a| ((a + n / 2) / n) as u8));
            }
        }
        Self {
            width: w,
            height: h,
            data,
        }
    }
}

/// How two images differ under the snapshot metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageDiff {
    /// Pixels whose largest channel difference exceeds the threshold.
    pub changed: usize,
    /// All pixels.
    pub total: usize,
    /// `changed / total`: the snapshot metric.
    pub fraction: f64,
    /// The largest channel difference anywhere (0–255).
    pub max_delta: u8,
    /// The box `[x0, y0, x1, y1]` (inclusive) around the changed pixels, if any.
    pub bbox: Option<[u32; 4]>,
}

/// Default per-pixel threshold of the snapshot metric: a pixel counts as changed when one of
/// its channels differs by more than this (out of 255), which ignores rounding and dithering.
pub const DEFAULT_PIXEL_THRESHOLD: u8 = 24;

/// The snapshot metric: the fraction of pixels where `max(|Δr|, |Δg|, |Δb|) > threshold`.
pub fn compare(a: &RgbImage, b: &RgbImage, threshold: u8) -> Result<ImageDiff, ImageError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(ImageError::SizeMismatch {
            a: (a.width, a.height),
            b: (b.width, b.height),
        });
    }
    let mut changed = 0;
    let mut max_delta = 0u8;
    let mut bbox: Option<[u32; 4]> = None;
    let w = a.width as usize;
    for (i, (p, q)) in a.data.chunks_exact(3).zip(b.data.chunks_exact(3)).enumerate() {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
        max_delta = max_delta.max(d);
        if d > threshold {
            changed += 1;
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            bbox = Some(match bbox {
                None => [x, y, x, y],
                Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
            });
        }
    }
    let total = w * a.height as usize;
    Ok(ImageDiff {
        changed,
        total,
        fraction: if total == 0 {
            0.0
        } else {
            changed as f64 / total as f64
        },
        max_delta,
        bbox,
    })
}

/// Writes an animated GIF frame by frame (looping forever). Each frame after the first stores
/// only the box of pixels that changed, with unchanged pixels inside it transparent, so a
/// mostly still window compresses to little; each stored box gets its own 256-colour palette.
pub struct GifWriter {
    path: PathBuf,
    encoder: gif::Encoder<BufWriter<File>>,
    size: (u32, u32),
    delay_cs: u16,
    previous: Option<RgbImage>,
    frames: usize,
}

impl std::fmt::Debug for GifWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifWriter")
            .field("path", &self.path)
            .field("size", &self.size)
            .field("frames", &self.frames)
            .finish()
    }
}

impl GifWriter {
    /// Creates `path` for frames of `width × height` shown at `fps` frames per second (GIF
    /// delays are whole centiseconds: 100/fps rounded, at least 1).
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, ImageError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ImageError::FrameRate(fps));
        }
        let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(ImageError::GifFrameSize { width, height });
        };
        if w == 0 || h == 0 {
            return Err(ImageError::GifFrameSize { width, height });
        }
        let err = |e: String| ImageError::Write {
            path: path.to_path_buf(),
            message: e,
        };
        let file = File::create(path).map_err(|e| err(e.to_string()))?;
        let mut encoder =
            gif::Encoder::new(BufWriter::new(file), w, h, &[]).map_err(|e| err(e.to_string()))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| err(e.to_string()))?;
        let delay_cs = (100.0 / fps).round().clamp(1.0, f64::from(u16::MAX)) as u16;
        Ok(Self {
            path: path.to_path_buf(),
            encoder,
            size: (width, height),
            delay_cs,
            previous: None,
            frames: 0,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Appends a frame (it must have the size given to [`Self::create`]).
    pub fn push(&mut self, frame: &RgbImage) -> Result<(), ImageError> {
        if (frame.width, frame.height) != self.size {
            return Err(ImageError::SizeMismatch {
                a: self.size,
                b: (frame.width, frame.height),
            });
        }
        let (w, h) = self.size;
        // The box that changed; an unchanged frame still gets a 1-pixel entry for its delay.
        let bbox = match &self.previous {
            None => Some([0, 0, w - 1, h - 1]),
            Some(prev) => compare(prev, frame, 0)?.bbox,
        };
        let [x0, y0, x1, y1] = bbox.unwrap_or([0, 0, 0, 0]);
        let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut rgba = Vec::with_capacity(bw as usize * bh as usize * 4);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = frame.pixel(x, y);
                let same = self.previous.as_ref().is_some_and(|prev| prev.pixel(x, y) == p);
                rgba.extend([p[0], p[1], p[2], if same { 0 } else { 255 }]);
            }
        }
        // Both fit in u16: the writer was created with u16 sizes.
        let mut f = gif::Frame::from_rgba_speed(bw as u16, bh as u16, &mut rgba, 10);
        f.left = x0 as u16;
        f.top = y0 as u16;
        f.delay = self.delay_cs;
        f.dispose = gif::DisposalMethod::Keep;
        self.encoder.write_frame(&f).map_err(|e| ImageError::Write {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        self.previous = Some(frame.clone());
        self.frames += 1;
        Ok(())
    }

    /// Finishes the file (the trailer is written when the encoder is dropped; this flushes it
    /// and reports errors).
    pub fn finish(self) -> Result<PathBuf, ImageError> {
        let path = self.path.clone();
        if self.frames == 0 {
            return Err(ImageError::NoFrames);
        }
        let writer = self.encoder.into_inner().map_err(|e| ImageError::Write {
            path: path.clone(),
            message: e.to_string(),
        })?;
        writer.into_inner().map_err(|e| ImageError::Write {
            path: path.clone(),
            message: e.error().to_string(),
        })?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(w: u32, h: u32, c: [u8; 3]) -> RgbImage {
        RgbImage::new(w, h, c.repeat((w * h) as usize)).unwrap()
    }

    #[test]
    fn the_metric_counts_pixels_beyond_the_threshold_and_boxes_them() {
        let a = solid(10, 8, [100, 100, 100]);
        let mut data = a.as_raw().to_vec();
        // (2, 1) changes by 30 in red, (7, 5) by 10 in blue (below the threshold of 24).
        data[3 * (10 + 2)] = 130;
        data[3 * (5 * 10 + 7) + 2] = 110;
        let b = RgbImage::new(10, 8, data).unwrap();
        let d = compare(&a, &b, DEFAULT_PIXEL_THRESHOLD).unwrap();
        assert_eq!(d.changed, 1);
        assert_eq!(d.total, 80);
        assert!((d.fraction - 1.0 / 80.0).abs() < 1e-15);
        assert_eq!(d.max_delta, 30);
        assert_eq!(d.bbox, Some([2, 1, 2, 1]));
        let d0 = compare(&a, &b, 0).unwrap();
        assert_eq!((d0.changed, d0.bbox), (2, Some([2, 1, 7, 5])));
        assert_eq!(compare(&a, &a, 0).unwrap().bbox, None);
        assert!(matches!(
            compare(&a, &solid(8, 10, [0; 3]), 0),
            Err(ImageError::SizeMismatch { .. })
        ));
        assert!(matches!(
            RgbImage::new(2, 2, vec![0; 11]),
            Err(ImageError::BufferSize { expected: 12, .. })
        ));
    }

    #[test]
    fn downscaling_averages_blocks() {
        let mut data = Vec::new();
        for y in 0..4u8 {
            for x in 0..4u8 {
                data.extend([x * 10, y * 10, 0]);
            }
        }
        let img = RgbImage::new(4, 4, data).unwrap();
        let s = img.downscale(2);
        assert_eq!((s.width(), s.height()), (2, 2));
        assert_eq!(s.pixel(0, 0), [5, 5, 0]);
        assert_eq!(s.pixel(1, 1), [25, 25, 0]);
        assert_eq!(img.downscale(1), img);
    }

    #[test]
    fn gif_frames_round_trip_through_a_decoder() {
        let dir = std::env::temp_dir().join(format!("softgrasp-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("anim.gif");
        let mut frames = Vec::new();
        for k in 0..3u32 {
            let mut data = [20u8, 30, 40].repeat(32 * 16);
            // A white 4 × 4 square moving right by 5 pixels a frame.
            for y in 4..8 {
                for x in 5 * k..5 * k + 4 {
                    let i = 3 * (y * 32 + x) as usize;
                    data[i..i + 3].copy_from_slice(&[255, 255, 255]);
                }
            }
            frames.push(RgbImage::new(32, 16, data).unwrap());
        }
        let mut w = GifWriter::create(&path, 32, 16, 20.0).unwrap();
        for f in &frames {
            w.push(f).unwrap();
        }
        assert!(matches!(
            w.push(&solid(4, 4, [0; 3])),
            Err(ImageError::SizeMismatch { .. })
        ));
        w.finish().unwrap();

        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = opts.read_info(File::open(&path).unwrap()).unwrap();
        let mut canvas = vec![0u8; 32 * 16 * 4];
        let mut n = 0;
        while let Some(f) = dec.read_next_frame().unwrap() {
            assert_eq!(f.delay, 5);
            // Compose the stored box over the canvas (transparent pixels keep the canvas).
            for y in 0..f.height as usize {
                for x in 0..f.width as usize {
                    let s = 4 * (y * f.width as usize + x);
                    if f.buffer[s + 3] == 0 {
                        continue;
                    }
                    let d = 4 * ((y + f.top as usize) * 32 + x + f.left as usize);
                    canvas[d..d + 4].copy_from_slice(&f.buffer[s..s + 4]);
                }
            }
            let want = &frames[n];
            for y in 0..16 {
                for x in 0..32 {
                    let d = 4 * (y * 32 + x) as usize;
                    let p = want.pixel(x, y);
                    for c in 0..3 {
                        assert!(canvas[d + c].abs_diff(p[c]) <= 8, "frame {n} at ({x}, {y})");
                    }
                }
            }
            n += 1;
        }
        assert_eq!(n, 3);
        assert!(matches!(
            GifWriter::create(&path, 0, 10, 10.0),
            Err(ImageError::GifFrameSize { .. })
        ));
        assert!(matches!(
            GifWriter::create(&path, 10, 10, 0.0),
            Err(ImageError::FrameRate(_))
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
