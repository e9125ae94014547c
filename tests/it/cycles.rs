//! pyrolight against Blender Cycles 3.4: Cycles' blackbody colour per channel on a
//! ladder of temperatures, and a whole frame rendered by both. The Cycles images were rendered
//! once with Debian's Blender 3.4.1 by the scripts beside them (`tests/data/cycles/`,
//! `tests/data/cycles/cycles_swatches.py`); Blender is never run here.

use crate::common;

use std::path::{Path, PathBuf};

use pyrolight::emission::{Blackbody, BlackbodyMode, ColorSpace, CYCLES_SCALE, T_MIN_KELVIN};
use pyrolight::eval::{mean_luminance_ratio, relative_rmse};
use pyrolight::render::{render_frame, Silent};
use pyrolight::scene::SceneFile;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cycles").join(name)
}

fn temperatures(path: &Path) -> Vec<f32> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.trim().parse::<f32>().ok())
        .collect()
}

/// Emissive cubes (1 m of emission-only Principled Volume each, one image column per
/// temperature) rendered by Cycles, against `cycles` blackbody emission per channel. Held-out
/// temperatures (none on the table's ladder), 800–12 000 K and beyond on both sides.
#[test]
fn cycles_blackbody_colour_matches_cycles_swatches_per_channel() {
    let temps = temperatures(&data("swatch_temps.csv"));
    let (w, h, px) = common::read_exr_rgb(&data("swatches.exr"));
    assert_eq!(w, temps.len());
    let bb = Blackbody::new(BlackbodyMode::Cycles, ColorSpace::Rec709);
    let (mut worst_rel, mut worst_abs, mut checked) = (0.0f64, 0.0f64, 0);
    for (i, &t) in temps.iter().enumerate() {
        let cycles: [f64; 3] = std::array::from_fn(|c| (0..h).map(|y| px[y * w + i][c] as f64).sum::<f64>() / h as f64);
        let ours = bb.radiance(t);
        if t < T_MIN_KELVIN {
            continue;
        }
        // Per channel, relative to that channel; where a channel is within 5% of the
        // luminance of zero (green near 950 K, blue near 1900 K), relative to the luminance.
        let lum = CYCLES_SCALE * (t as f64).powi(4);
        for c in 0..3 {
            let d = (ours[c] as f64 - cycles[c]).abs();
            if cycles[c].abs() >= 0.05 * lum {
                worst_rel = worst_rel.max(d / cycles[c].abs());
            } else {
                worst_abs = worst_abs.max(d / lum);
            }
            assert!(
                d <= 0.005 * cycles[c].abs().max(0.05 * lum),
                "{t} K channel {c}: pyrolight {} vs Cycles {}",
                ours[c],
                cycles[c]
            );
        }
        checked += 1;
    }
    eprintln!("{checked} temperatures: worst relative channel error {worst_rel:.2e}, near-zero channels {worst_abs:.2e} of luminance");
    assert!(checked > 200 && temps.iter().any(|&t| t > 12000.0) && temps.iter().any(|&t| t < 800.0));
}

/// The res-64 frame 12 at 64×48 rendered by Cycles 3.4 (16 384 samples, single scattering:
/// volume bounces 0, box filter, Standard view; `tests/data/cycles/render_frame.py`) against
/// pyrolight with `auto` voxel placement (`cell` for this Mantaflow cache) and the `cycles`
/// blackbody colour, on the same camera and material (the data README's). Measured: RGB
/// relative RMSE 1.9% at 1024 spp (pyrolight's own noise is 1.4% of it: two seeds differ by
/// 2.0%; Cycles' 0.4%: its 4096-sample image differs from this one by 1.0%), mean luminance
/// ratio 1.0034, luminance relative RMSE 1.9%, channel means R +0.2%, G +0.6%, B +2.7%; with
/// `index` placement 80% at 64 spp (against 5.9% for `auto` at 64 spp).
#[test]
fn pyrolight_matches_cycles_on_a_real_frame() {
    let Some(shared) = common::shared_data() else { return };
    let dir = common::scratch("cycles_frame");
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 40.0\nresolution = [64, 48]\n\n\
             [volume]\npath = \"{}\"\nalbedo = [0.5, 0.5, 0.5]\nvoxel_centers = \"auto\"\n\n\
             [volume.emission]\nblackbody = \"cycles\"\n\n[lighting]\nbounces = 0\n\n[render]\nspp = 1024\n",
            shared.join("mantaflow64/explosion.0012.vdb").display()
        ),
    )
    .unwrap();
    let (w, h, cycles) = common::read_exr_rgb(&data("mantaflow64_0012.exr"));
    assert_eq!((w, h), (64, 48));
    let render = |o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        let scene = SceneFile::load(&path, &o).unwrap();
        render_frame(&scene, &Silent).unwrap().image.rgb()
    };
    let ours = render(&[]);
    let (rmse, ratio) = (relative_rmse(&ours, &cycles), mean_luminance_ratio(&ours, &cycles));
    eprintln!("auto + cycles, 1024 spp: RGB relative RMSE {rmse:.4}, mean luminance ratio {ratio:.5}");
    assert!(rmse < 0.03, "RGB relative RMSE {rmse}");
    assert!((ratio - 1.0).abs() < 0.005, "mean luminance ratio {ratio}");
    // The half-voxel placement is what makes the images agree.
    let auto64 = relative_rmse(&render(&["render.spp=64"]), &cycles);
    let index64 = relative_rmse(&render(&["render.spp=64", "volume.voxel_centers=index"]), &cycles);
    eprintln!("64 spp: auto {auto64:.4}, index {index64:.4}");
    assert!(index64 > 3.0 * auto64, "auto {auto64}, index {index64}");
}
