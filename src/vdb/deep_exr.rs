//! OpenEXR's deep scanline images through its C++ library: [`DeepImage`] in Rust memory,
//! written ([`write_deep_exr`]) and read back ([`read_deep_exr`]).

use std::path::Path;

use super::bridge::ffi;

/// A deep image in Rust memory: per pixel (row-major, top row first) its samples, each
/// `[R, G, B, A, Z, ZBack]` (colour premultiplied by alpha; Z and ZBack the sample's front and
/// back distance from the camera).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeepImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec<[f32; 6]>>,
    /// OpenEXR's `worldToCamera` and `worldToNDC` (Imath row-vector layout), if known.
    pub camera: Option<([f32; 16], [f32; 16])>,
    /// (x, y) of red, green, blue and white, if known.
    pub chromaticities: Option<[[f32; 2]; 4]>,
    /// Width over height of a pixel (0: the default 1).
    pub pixel_aspect: f32,
    /// String attributes of the header.
    pub metadata: Vec<(String, String)>,
}

/// Writes `image` as a deep scanline EXR (32-bit float R, G, B, A, Z, ZBack) with OpenEXR's
/// C++ library. The caller stages `path` (an atomic output).
pub fn write_deep_exr(path: &Path, image: &DeepImage) -> Result<(), String> {
    let p = path.to_str().ok_or("path is not valid UTF-8")?;
    let (to_camera, to_ndc) = image.camera.map_or((Vec::new(), Vec::new()), |(a, b)| (a.to_vec(), b.to_vec()));
    let data = ffi::DeepImageData {
        width: image.width,
        height: image.height,
        counts: image.pixels.iter().map(|p| p.len() as u32).collect(),
        samples: {
            // Sized once: the samples may be gigabytes.
            let mut s = Vec::with_capacity(image.pixels.iter().map(|p| p.len() * 6).sum());
            s.extend(image.pixels.iter().flatten().flatten().copied());
            s
        },
        world_to_camera: to_camera,
        world_to_ndc: to_ndc,
        chromaticities: image.chromaticities.map_or(Vec::new(), |c| c.iter().flatten().copied().collect()),
        pixel_aspect: image.pixel_aspect,
        metadata: image.metadata.iter().map(|(k, v)| ffi::MetaEntry { key: k.clone(), value: v.clone() }).collect(),
    };
    ffi::write_deep_exr(p, &data).map_err(|e| e.what().trim_start_matches("write: ").to_string())
}

/// Reads a deep scanline EXR's samples (channels it lacks read as 0).
pub fn read_deep_exr(path: &Path) -> Result<DeepImage, String> {
    let p = path.to_str().ok_or("path is not valid UTF-8")?;
    let d = ffi::read_deep_exr(p).map_err(|e| format!("{}: {}", path.display(), e.what()))?;
    let mut pixels = Vec::with_capacity(d.counts.len());
    let mut it = d.samples.chunks_exact(6);
    for &n in &d.counts {
        pixels.push((0..n).map(|_| it.next().map_or([0.0; 6], |c| std::array::from_fn(|k| c[k]))).collect());
    }
    Ok(DeepImage {
        width: d.width,
        height: d.height,
        pixels,
        camera: None,
        chromaticities: None,
        pixel_aspect: d.pixel_aspect,
        metadata: Vec::new(),
    })
}
