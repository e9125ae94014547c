//! Reading a float EXR's RGB back, shared by the bench binaries and the integration tests
//! (`tests/it/common` includes this file): the library's reader, panicking with the file's name.

use std::path::Path;

/// The RGB pixels of an EXR's first RGBA layer and its size (panics naming the file).
pub fn read_exr_rgb(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    let image = pyrolight::output::RgbImage::read_exr(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (image.width, image.height, image.pixels)
}
