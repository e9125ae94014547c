//! Motion blur benchmark (issue 22): mantaflow128 frame 16, dense look (density ×8, albedo
//! 0.8), 320×240, 16 spp, LGH defaults (multiple scattering on).
//!
//! - Cost: blur off and blur on at the defaults (shutter 0.5 frames, centred), each rendered
//!   `RUNS` times alternately by its own `pyrolight render` process; medians and their ratio.
//! - Error: against the sub-frame twin — the average of `SUBFRAMES` renders without blur, each
//!   of the grids explicitly advected to its shutter time (`render::advected_grid`, written as
//!   a VDB) and lit from scratch. Blur on differs from it by the per-sample advection and by its
//!   lighting being the frame's (carried with the smoke, not re-lit); blur off, by the blur
//!   itself. The noise floor is blur on's luminance error between seeds 0 and 1, over √2.
//!
//! Writes `docs/eval/motion_blur.md`. Run: `cargo bench --bench motion_blur` (about 5 minutes
//! on 2 cores).

#[path = "support/mod.rs"]
mod support;

use std::path::Path;

use pyrolight::eval::ImageMetrics;
use pyrolight::motion::advected_grid;
use pyrolight::render::{advection, FrameInputs};
use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};
use support::exr_rgb::read_exr_rgb;

const RES: [u32; 2] = [320, 240];
const SPP: u32 = 16;
const RUNS: usize = 3;
const SUBFRAMES: usize = 16;
/// The twin's sub-frames are resampled on a lattice this many times finer than the cache's
/// (even), so that resampling smooths the grids little.
const REFINE: i32 = 2;

fn render(dir: &Path, text: &str, overrides: &[&str]) -> (Vec<[f32; 3]>, serde_json::Value) {
    let stats = support::render_process(dir, text, overrides);
    (read_exr_rgb(&dir.join("out.exr")).2, stats)
}

/// A stage's seconds, or with `"total"` the sum of every stage.
fn seconds(stats: &serde_json::Value, key: &str) -> f64 {
    let t = &stats["timings"];
    match key {
        "total" => t.as_object().map_or(f64::NAN, |m| m.values().filter_map(|v| v.as_f64()).sum()),
        _ => t[key].as_f64().unwrap_or(f64::NAN),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let data = support::shared_data();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-motion-blur");
    std::fs::create_dir_all(&dir).unwrap();
    let cache = data.join("mantaflow128/explosion.0016.vdb");
    let text = support::dense_scene_text(&cache, RES, SPP) + "\n[output]\nhalf = false\n";
    let on = ["motion_blur.enabled=true"];

    // Cost: alternate the two so that the machine's load falls on both alike.
    let (mut off_total, mut on_total, mut off_render, mut on_render) = (vec![], vec![], vec![], vec![]);
    for _ in 0..RUNS {
        let (_, stats) = render(&dir, &text, &[]);
        off_total.push(seconds(&stats, "total"));
        off_render.push(seconds(&stats, "render"));
        let (_, stats) = render(&dir, &text, &on);
        on_total.push(seconds(&stats, "total"));
        on_render.push(seconds(&stats, "render"));
    }
    // The error renders at 4× the samples, so that their own noise is a small part of it.
    let spp = format!("render.spp={}", 4 * SPP);
    let (on_image, _) = render(&dir, &text, &["motion_blur.enabled=true", &spp]);
    let (off_image, _) = render(&dir, &text, &[&spp]);
    let (seed1, _) = render(&dir, &text, &["motion_blur.enabled=true", "render.seed=1", &spp]);

    // The twin: sub-frames at the shutter's stratified times, grids advected explicitly.
    let scene = support::dense_scene(&cache, RES, SPP, &on);
    let inputs = FrameInputs::load(&scene).unwrap();
    let velocity = inputs.grids.velocity().expect("the frame has a velocity");
    let adv = advection(&scene, velocity);
    let h = inputs.grids.density().unwrap().transform().voxel_size().x as f64;
    // Each sub-frame's grids are written once; the twin renders them with `extra` overrides.
    let mut subframes = Vec::new();
    for i in std::iter::once(usize::MAX).chain(0..SUBFRAMES) {
        // The sub-frame at the frame itself first: the same render as blur off, if the
        // sub-frames are written and placed as the frame is.
        let time = if i == usize::MAX { 0.0 } else { scene.motion_blur.time((i as f32 + 0.5) / SUBFRAMES as f32) };
        let grids: Vec<FixtureGrid> = inputs
            .grids
            .roles()
            .map(|(_, g)| {
                let moved = advected_grid(g, &adv, time, REFINE);
                // The frame's voxel j sits at (j + ½)·h (Blender's cell centres); the refined
                // lattice's voxel i at (i / REFINE + ½)·h, which an index-placed grid of voxel
                // h / REFINE holds at i + REFINE / 2.
                let shift = glam::IVec3::splat(REFINE / 2);
                let mut voxels = Vec::new();
                moved.for_each_voxel(|ijk, v| voxels.push(((ijk + shift).to_array(), v)));
                FixtureGrid { name: g.name().into(), voxel_size: h / REFINE as f64, voxels, ..Default::default() }
            })
            .collect();
        let path = dir.join(format!("sub.{:04}.vdb", subframes.len()));
        write_fixture(&CacheFile::new(&path), &grids).unwrap();
        subframes.push(path);
    }
    let mut twin_seconds = 0.0;
    let mut twin_of = |extra: &[&str]| {
        let mut twin = vec![[0.0f32; 3]; (RES[0] * RES[1]) as usize];
        let mut zero = Vec::new();
        for (n, path) in subframes.iter().enumerate() {
            let sub = support::dense_scene_text(path, RES, SPP) + "\n[output]\nhalf = false\n";
            let mut o = vec![spp.as_str()];
            o.extend_from_slice(extra);
            let (image, stats) = render(&dir, &sub, &o);
            if n == 0 {
                zero = image;
                continue;
            }
            twin_seconds += seconds(&stats, "total");
            for (t, p) in twin.iter_mut().zip(&image) {
                for c in 0..3 {
                    t[c] += p[c] / SUBFRAMES as f32;
                }
            }
        }
        (twin, zero)
    };
    let (twin, zero) = twin_of(&[]);
    let emission = ["lighting.scattering=false"];
    let (twin_emission, zero_emission) = twin_of(&emission);
    let (on_emission, _) = render(&dir, &text, &["motion_blur.enabled=true", &spp, emission[0]]);
    let (off_emission, _) = render(&dir, &text, &[&spp, emission[0]]);
    let blur_emission = ImageMetrics::of_rgb(&on_emission, &twin_emission);
    let still_emission = ImageMetrics::of_rgb(&off_emission, &twin_emission);
    let placed = ImageMetrics::of_rgb(&zero, &off_image);
    let placed_emission = ImageMetrics::of_rgb(&zero_emission, &off_emission);
    let blur = ImageMetrics::of_rgb(&on_image, &twin);
    let still = ImageMetrics::of_rgb(&off_image, &twin);
    let floor = ImageMetrics::of_rgb(&on_image, &seed1).rel_rmse_lum / 2f64.sqrt();
    let (t_off, t_on) = (median(off_total), median(on_total));
    let (r_off, r_on) = (median(off_render), median(on_render));
    let report = format!(
        "# Motion blur\n\nWritten by `cargo bench --bench motion_blur` (benches/motion_blur.rs) on 2 cores: mantaflow128 \
         frame 16, dense look (density ×8, albedo 0.8), {}×{}, {SPP} spp, LGH defaults (multiple scattering on), \
         `[motion_blur]` defaults (shutter 0.5 frames, centred; Mantaflow velocity 0.08 voxels per frame per unit). \
         Errors in the conventions of `../shared/design/metrics.md` (relative RMSE over the target's mean).\n\n\
         ## Cost\n\nMedians of {RUNS} `pyrolight render` processes each, run alternately:\n\n\
         | | total s | render (march) s |\n|---|---|---|\n\
         | blur off | {t_off:.2} | {r_off:.2} |\n| blur on | {t_on:.2} | {r_on:.2} |\n| ratio | **{:.2}×** | {:.2}× |\n\n\
         ## Error against the sub-frame twin\n\nAt {} spp. The twin averages {SUBFRAMES} renders without blur, each of \
         the grids (density, flame) explicitly advected to its shutter time on a lattice {REFINE}× finer than the cache's \
         and lit from scratch ({twin_seconds:.0} s in all). Noise floor (blur on, seeds 0 and 1, over √2): {:.2}% luminance.\n\n\
         | image | lum. rel. RMSE | RGB rel. RMSE | mean lum. ratio |\n|---|---|---|---|\n\
         | blur on (per-sample advection, the frame's lighting) | {:.2}% | {:.2}% | {:.4} |\n\
         | blur off (the still frame) | {:.2}% | {:.2}% | {:.4} |\n\
         | emission only, blur on | {:.2}% | {:.2}% | {:.4} |\n\
         | emission only, blur off | {:.2}% | {:.2}% | {:.4} |\n\n\
         Emission only there is no lighting to carry: blur on and the twin advect by the same rule, and what is left \
         between them is the twin's resampling of the grids at the advected voxel centres (trilinear interpolation \
         smooths detail at the voxel scale, and the emission is a steep function of the flame). The twin's sub-frame \
         at the frame itself (zero displacement: the same fields on the finer lattice, lit there) against blur off: \
         {:.2}% luminance, {:.2}% emission only (the finer lattice's own lighting and march).\n",
        RES[0],
        RES[1],
        t_on / t_off,
        r_on / r_off,
        4 * SPP,
        floor * 100.0,
        blur.rel_rmse_lum * 100.0,
        blur.rel_rmse_rgb * 100.0,
        blur.mean_lum_ratio,
        still.rel_rmse_lum * 100.0,
        still.rel_rmse_rgb * 100.0,
        still.mean_lum_ratio,
        blur_emission.rel_rmse_lum * 100.0,
        blur_emission.rel_rmse_rgb * 100.0,
        blur_emission.mean_lum_ratio,
        still_emission.rel_rmse_lum * 100.0,
        still_emission.rel_rmse_rgb * 100.0,
        still_emission.mean_lum_ratio,
        placed.rel_rmse_lum * 100.0,
        placed_emission.rel_rmse_lum * 100.0,
    );
    support::write_report("motion_blur", &report);
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/eval");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("motion_blur.md"), report).unwrap();
}
