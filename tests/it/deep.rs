//! The deep EXR (`output.deep_samples`): written with OpenEXR's C++ library beside the
//! EXR, at most N volumetric samples per pixel, which flatten (front-to-back over) to the
//! beauty; `exrheader` reads it; comp can hold the fire out against the set with it.

use crate::common;

use pyrolight::render::flatten;
use pyrolight::scene::SceneFile;
use pyrolight::vdb::read_deep_exr;

#[test]
fn the_deep_image_flattens_to_the_beauty() {
    let dir = common::scratch("deep_flatten");
    let scene_path = common::small_scene(&dir, "deep_samples = 6\n");
    common::render_quietly(&scene_path);
    let deep_path = dir.join("out/small.deep.exr");
    let deep = read_deep_exr(&deep_path).unwrap();
    // The same frame rendered in memory: its beauty (black background) is what the deep
    // samples composite to.
    let scene = SceneFile::load(&scene_path, &[]).unwrap();
    let image = common::render_on(&scene, 2).image;
    assert_eq!((deep.width, deep.height), (image.width, image.height));
    let (mut deep_pixels, mut worst) = (0, 0.0f32);
    let peak = image.beauty.iter().map(|p| p[0].max(p[1]).max(p[2])).fold(0.0f32, f32::max);
    for (i, samples) in deep.pixels.iter().enumerate() {
        assert!(samples.len() <= 6, "pixel {i}: {} samples", samples.len());
        assert!(samples.iter().all(|s| s[4] < s[5] && (0.0..=1.0).contains(&s[3])), "pixel {i}: {samples:?}");
        assert!(samples.windows(2).all(|w| w[0][5] <= w[1][4]), "front to back");
        deep_pixels += (!samples.is_empty()) as usize;
        let (c, alpha) = flatten(samples);
        let b = image.beauty[i];
        for k in 0..3 {
            worst = worst.max((c[k] - b[k]).abs() / peak);
        }
        assert!((alpha - b[3]).abs() < 1e-5, "pixel {i}: alpha {alpha} vs {}", b[3]);
    }
    assert!(deep_pixels > image.beauty.len() / 10, "the volume is deep somewhere ({deep_pixels} pixels)");
    assert!(worst < 1e-5, "flattened vs beauty: {worst} of the peak");
    // OpenEXR's own tool reads it as a deep scanline image with the camera's matrices.
    let header = std::process::Command::new("exrheader").arg(&deep_path).output().expect("exrheader (openexr)");
    let text = String::from_utf8_lossy(&header.stdout);
    assert!(header.status.success(), "{text}");
    for want in ["deepscanline", "ZBack", "worldToCamera", "worldToNDC"] {
        assert!(text.contains(want), "exrheader: no {want}: {text}");
    }
}
