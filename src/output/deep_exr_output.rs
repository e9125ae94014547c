//! The deep EXR beside the production EXR (`output.deep_samples`): per pixel the volume's
//! samples along its rays (`[R, G, B, A, Z, ZBack]`, colour premultiplied), with the production
//! EXR's header (text attributes as `pyrolight/<key>`, camera matrices, chromaticities, pixel
//! aspect). Written through OpenEXR's C++ library ([`vdb::write_deep_exr`]); writes the file it
//! is given: callers stage it through an [`AtomicFile`](super::AtomicFile).

use std::path::Path;

use super::ExrMetadata;
use crate::vdb::{self, DeepImage};

/// Writes the `width`×`height` deep `pixels` (row-major, top row first) with the header `meta`.
/// Errors are the library's reason.
pub fn write_deep_exr(
    path: &Path,
    width: u32,
    height: u32,
    pixels: Vec<Vec<[f32; 6]>>,
    meta: ExrMetadata,
) -> Result<(), String> {
    let image = DeepImage {
        width,
        height,
        pixels,
        camera: meta.camera,
        chromaticities: Some(meta.chromaticities),
        pixel_aspect: meta.pixel_aspect,
        metadata: meta.text.into_iter().map(|(k, v)| (format!("pyrolight/{k}"), v)).collect(),
    };
    vdb::write_deep_exr(path, &image)
}
