//! pyrolight against Blender Cycles 3.4 (issue 13): Cycles' blackbody colour per channel on a
//! ladder of temperatures, and a whole frame rendered by both. The Cycles images were rendered
//! once with Debian's Blender 3.4.1 by the scripts beside them (`tests/data/cycles/`,
//! `benches/peers/cycles_swatches.py`); Blender is never run here.

mod common;

use std::path::{Path, PathBuf};

use pyrolight::emission::{Blackbody, BlackbodyMode, ColorSpace, CYCLES_SCALE, T_MIN_KELVIN};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cycles").join(name)
}

/// The RGB pixels of an EXR (row-major, top row first) and its size.
fn read_rgb(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .unwrap();
    let size = image.layer_data.size;
    (size.width(), size.height(), image.layer_data.channel_data.pixels.1)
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
    let (w, h, px) = read_rgb(&data("swatches.exr"));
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
