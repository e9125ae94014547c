//! Multiple-scattering benchmark (issue 11; one run, compare ratios): every lever of the
//! hierarchy's multiple-scattering passes as a row, on res-128 frame 16, dense look (density ×8,
//! albedo 0.8):
//! - the time: each row is a `pyrolight render` process at 320×240, 16 spp (its `--stats` line
//!   gives the stage timings): seconds per pass, all passes, and the whole frame against the
//!   single-scattered frame;
//! - the error: luminance relative RMSE (metrics.md) of the row's image at 32×24 (256 spp, so
//!   that the pixel jitter is converged) against the converged path tracer (the average of two
//!   seeds × 16 384 spp, all orders; kept in `target/bench-cache/`);
//! - the path tracer's time to reach that error: a ladder of path-traced images at 32×24 (seed 3,
//!   64…16 384 spp) against the same reference, interpolated log–log in spp, times the path
//!   tracer's seconds per spp at 320×240 (measured; per-pixel noise at a given spp taken as
//!   independent of the resolution) — and that time over the row's whole frame, beside the
//!   companion paper's anchor (20 min against 13 h: 39×).
//!
//! Run: `cargo bench --bench multiple_scattering` (about 15 minutes on 2 cores the first time);
//! `ROWS='a|b'` runs only the rows whose names contain a or b.

#[path = "support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};

use pyrolight::eval::ImageMetrics;
use pyrolight::render::{render_frame, FrameImage, Silent};
use pyrolight::scene::SceneFile;

/// Every multiple-scattering setting of a row is given, so that the rows do not follow the
/// defaults (the last row is the defaults).
const ROWS: &[(&str, &[&str])] = &[
    (
        "l_min_ms 0, 8 passes, lattice_ms 1, near shadow (before)",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=0",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 8 passes, lattice_ms 1, near shadow (before)",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 2, 8 passes, lattice_ms 1, near shadow (before)",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=2",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 8 passes, lattice_ms 1, no near shadow",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 8 passes, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 0, 8 passes, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=0",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 2, 8 passes, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=2",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 8 passes, lattice_ms 4, no near shadow",
        &[
            "lighting.bounces=8",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=4",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 4 passes, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=4",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=false",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 2 passes + tail, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=true",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 3 passes + tail, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=3",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=true",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, 2 passes + tail, lattice_ms 1, near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=true",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 1, vertex lights, 2 passes + tail, lattice_ms 1, near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=1",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=true",
            "lighting.lights_ms=vertices",
        ],
    ),
    (
        "l_min_ms 2, vertex lights, 2 passes + tail, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=2",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=true",
            "lighting.lights_ms=vertices",
        ],
    ),
    (
        "l_min_ms 1, vertex lights, 2 passes + tail, lattice_ms 2, no near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=true",
            "lighting.lights_ms=vertices",
        ],
    ),
    (
        "l_min_ms 1, 2 passes + tail, lattice_ms 2, near shadow",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=1",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=true",
            "lighting.tail_ms=true",
            "lighting.lights_ms=voxels",
        ],
    ),
    (
        "l_min_ms 0, 2 passes + tail, lattice_ms 2, no near shadow (vertices = voxels at level 0)",
        &[
            "lighting.bounces=2",
            "lighting.l_min_ms=0",
            "lighting.lattice_ms=2",
            "lighting.near_shadow_ms=false",
            "lighting.tail_ms=true",
            "lighting.lights_ms=vertices",
        ],
    ),
    ("defaults, the fire's top level on its own lattice (top_lattice 1)", &["lighting.top_lattice=1"]),
    ("defaults", &[]),
];

/// Path-traced spp of the ladder (seed 3) and of each reference seed (1 and 2).
const LADDER: &[u32] = &[64, 256, 1024, 4096, 16384];
const REFERENCE_SPP: u32 = 16384;

/// The companion paper's anchor: a multiply-scattered explosion frame in 20 min where a path
/// tracer needed 13 h.
const PAPER_RATIO: f64 = 13.0 * 60.0 / 20.0;

fn scene(path: &Path, res: [u32; 2], spp: u32, extra: &[&str]) -> SceneFile {
    support::dense_scene(path, res, spp, extra)
}

/// The stage timings of one `pyrolight render` process at 320×240, `spp` samples.
fn run_process(dir: &Path, cache: &Path, spp: u32, overrides: &[&str]) -> serde_json::Value {
    support::render_process(dir, &support::dense_scene_text(cache, [320, 240], spp), overrides)["timings"].clone()
}

/// Sum of the numeric stage timings (the per-pass list is in `multiple_scattering`).
fn total(t: &serde_json::Value) -> f64 {
    t.as_object().unwrap().values().filter_map(|v| v.as_f64()).sum()
}

fn stage(t: &serde_json::Value, k: &str) -> f64 {
    t[k].as_f64().unwrap_or(0.0)
}

/// A path-traced image at 32×24, kept in `target/bench-cache/NAME` (RGBA per pixel, f32).
fn traced(name: &str, cache: &Path, spp: u32, seed: u32, look: &[&str]) -> FrameImage {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-cache").join(name);
    let (w, h) = (32u32, 24u32);
    if let Ok(b) = std::fs::read(&path) {
        if b.len() == (w * h * 16) as usize {
            let f: Vec<f32> = b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
            let mut im = FrameImage::new(w, h);
            for (p, c) in im.beauty.iter_mut().zip(f.chunks_exact(4)) {
                *p = [c[0], c[1], c[2], c[3]];
            }
            return im;
        }
    }
    let seed = format!("render.seed={seed}");
    let s = scene(cache, [w, h], spp, &[&["render.method=pathtrace", seed.as_str()], look].concat());
    let im = render_frame(&s, &Silent).unwrap().image;
    let _ = std::fs::create_dir_all(path.parent().unwrap());
    let bytes: Vec<u8> = im.beauty.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let _ = std::fs::write(&path, bytes);
    im
}

/// The average of two path-traced seeds × [`REFERENCE_SPP`] at 32×24 with the `look` overrides,
/// and its own noise (luminance relative RMSE).
fn converged(cache: &Path, name: &str, look: &[&str]) -> (FrameImage, f64) {
    let a = traced(&format!("ms_res128_f16_{name}_32x24_pt_seed1.f32"), cache, REFERENCE_SPP, 1, look);
    let b = traced(&format!("ms_res128_f16_{name}_32x24_pt_seed2.f32"), cache, REFERENCE_SPP, 2, look);
    let floor = ImageMetrics::of(&a, &b).rel_rmse_lum / 2.0; // noise of the average of the two
    let mut reference = a.clone();
    for (p, q) in reference.beauty.iter_mut().zip(&b.beauty) {
        for c in 0..4 {
            p[c] = 0.5 * (p[c] + q[c]);
        }
    }
    (reference, floor)
}

/// The spp at which the ladder's error reaches `e` (log–log interpolation between rungs,
/// extrapolation along the last two past either end).
fn spp_for_error(ladder: &[(u32, f64)], e: f64) -> f64 {
    let k = ladder.windows(2).position(|w| w[1].1 <= e).unwrap_or(ladder.len() - 2);
    let ((s0, e0), (s1, e1)) = (ladder[k], ladder[k + 1]);
    let slope = (e1.ln() - e0.ln()) / ((s1 as f64).ln() - (s0 as f64).ln());
    ((s0 as f64).ln() + (e.ln() - e0.ln()) / slope).exp()
}

fn main() {
    let data = support::shared_data();
    let f128 = data.join("mantaflow128/explosion.0016.vdb");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-multiple-scattering");
    std::fs::create_dir_all(&dir).unwrap();

    // The converged path tracer and its ladder, at 32×24.
    let (reference, floor) = converged(&f128, "dense", &[]);
    let ladder: Vec<(u32, f64)> = LADDER
        .iter()
        .map(|&spp| {
            let im = traced(&format!("ms_res128_f16_dense_32x24_pt_seed3_{spp}.f32"), &f128, spp, 3, &[]);
            (spp, ImageMetrics::of(&im, &reference).rel_rmse_lum)
        })
        .collect();
    let pt = run_process(&dir, &f128, 4, &["render.method=pathtrace"]);
    let pt_per_spp = stage(&pt, "render") / 4.0;

    let single = run_process(&dir, &f128, 16, &["lighting.bounces=0"]);
    let single_err = ImageMetrics::of(
        &render_frame(&scene(&f128, [32, 24], 256, &["lighting.bounces=0"]), &Silent).unwrap().image,
        &reference,
    );

    let mut r = String::from("# multiple-scattering benchmark (2 threads)\n\n");
    r += &format!(
        "res-128 frame 16, dense look. Time at 320×240, 16 spp; error at 32×24, 256 spp: luminance relative \
         RMSE against the path tracer (2 seeds × {REFERENCE_SPP} spp, all orders; its own noise {:.2}%).\n\n",
        100.0 * floor
    );
    r += &format!(
        "Single-scattered frame: {:.2} s (illumination {:.2} s, render {:.2} s); error {:.1}% (mean {:.3}).\n\n",
        total(&single),
        stage(&single, "illumination"),
        stage(&single, "render"),
        100.0 * single_err.rel_rmse_lum,
        single_err.mean_lum_ratio
    );
    r += &format!(
        "Path tracer at 320×240: {:.3} s per spp. Ladder (32×24, seed 3, error against the reference):",
        pt_per_spp
    );
    for (spp, e) in &ladder {
        r += &format!(" {spp} spp {:.2}%;", 100.0 * e);
    }
    r += "\n\n| row | s per pass | passes s | render s | frame s | × single | lum. rel. RMSE | mean | PT spp to that error | PT s | PT / frame |\n";
    r += "|---|---|---|---|---|---|---|---|---|---|---|\n";
    let only = std::env::var("ROWS").ok();
    for (name, overrides) in ROWS {
        if only.as_ref().is_some_and(|o| !o.split('|').any(|w| name.contains(w))) {
            continue;
        }
        let t = run_process(&dir, &f128, 16, overrides);
        let bounces: Vec<f64> = t["bounces"].as_array().unwrap().iter().filter_map(|v| v.as_f64()).collect();
        let per_pass = bounces.iter().sum::<f64>() / bounces.len().max(1) as f64;
        let im = render_frame(&scene(&f128, [32, 24], 256, overrides), &Silent).unwrap().image;
        let m = ImageMetrics::of(&im, &reference);
        let spp = spp_for_error(&ladder, m.rel_rmse_lum);
        let pt_seconds = spp * pt_per_spp;
        let frame = total(&t);
        r += &format!(
            "| {name} | {per_pass:.2} | {:.2} | {:.2} | {frame:.2} | {:.2} | {:.2}% | {:.3} | {spp:.0} | {pt_seconds:.0} | {:.0}× |\n",
            stage(&t, "multiple_scattering"),
            stage(&t, "render"),
            frame / total(&single),
            100.0 * m.rel_rmse_lum,
            m.mean_lum_ratio,
            pt_seconds / frame
        );
        eprintln!("{name} done");
    }
    // The default look (density ×1, albedo 0.5): what multiple scattering changes there (the
    // measurement behind the default of lighting.bounces).
    let look = ["volume.density_scale=1.0", "volume.albedo=[0.5, 0.5, 0.5]"];
    let (light_reference, light_floor) = converged(&f128, "default_look", &look);
    r += &format!(
        "\nDefault look (density ×1, albedo 0.5; path tracer's own noise {:.2}%):\n\n| bounces | frame s | × single | lum. rel. RMSE | mean |\n|---|---|---|---|---|\n",
        100.0 * light_floor
    );
    let mut light_single = 0.0;
    for bounces in ["lighting.bounces=0", "lighting.bounces=2"] {
        let o = [&look[..], &[bounces]].concat();
        let t = total(&run_process(&dir, &f128, 16, &o));
        if light_single == 0.0 {
            light_single = t;
        }
        let m =
            ImageMetrics::of(&render_frame(&scene(&f128, [32, 24], 256, &o), &Silent).unwrap().image, &light_reference);
        r += &format!(
            "| {bounces} (other settings default) | {t:.2} | {:.2} | {:.2}% | {:.3} |\n",
            t / light_single,
            100.0 * m.rel_rmse_lum,
            m.mean_lum_ratio
        );
    }
    r += &format!(
        "\nThe companion paper's anchor: {PAPER_RATIO:.0}× (20 min against a path tracer's 13 h, still noisy). \
         \"× single\" is the whole frame against the single-scattered frame of the same run.\n"
    );
    support::write_report("multiple_scattering", &r);
}
