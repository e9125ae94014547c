//! The 8-bit PNG preview: exposure (stops), the sRGB transfer function, clamping.

use std::path::Path;

use crate::error::Error;

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(linear: f32) -> f32 {
    let v = linear.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Writes linear RGB pixels (row-major, top row first) as an 8-bit sRGB PNG to `path` (callers
/// stage it through an [`AtomicFile`](super::AtomicFile)).
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]], exposure: f32) -> Result<(), Error> {
    let gain = 2f32.powf(exposure);
    let bytes: Vec<u8> = rgb.iter().flat_map(|p| p.map(|c| (srgb_encode(c * gain) * 255.0 + 0.5) as u8)).collect();
    let write = || -> Result<(), String> {
        let file = std::fs::File::create(path).map_err(|e| e.to_string())?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&bytes).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())
    };
    write().map_err(|detail| Error::Output { path: path.display().to_string(), detail })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_reference_values() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_encode(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(srgb_encode(7.0), srgb_encode(1.0));
    }
}
