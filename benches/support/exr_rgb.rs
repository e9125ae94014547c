//! Reading a float EXR's RGB back, shared by the bench binaries and the integration tests
//! (`tests/common` includes this file): the first RGBA layer, row-major, top row first.

use std::path::Path;

/// The RGB pixels of an EXR's first RGBA layer and its size (panics naming the file).
pub fn read_exr_rgb(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let size = image.layer_data.size;
    (size.width(), size.height(), image.layer_data.channel_data.pixels.1)
}
