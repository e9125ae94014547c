//! Illumination benchmark (issue 10's levers; one run, compare ratios): every lever of the
//! illumination stage as a row — the time of each stage, the peak memory of the process, the
//! self-lit frame against the emission-only frame, and the error against the `reference`:
//! - res-128 frame 16 and res-256 frame 16, dense look (density ×8, albedo 0.8), 320×240,
//!   16 spp: each row is a `pyrolight render` process (its `--stats` line gives the timings
//!   and the peak memory);
//! - res-128 frame 16: luminance relative RMSE (metrics.md) of the cached fluence against the
//!   exact twin at every 27th voxel with density (every third on each axis; the twin's values
//!   are kept in `target/bench-cache/` so reruns are cheap); res-256 frame 16 the same at
//!   every 216th (every sixth on each axis: the same spacing in world units);
//! - res-64 frame 12 at 160×90, 1 spp: luminance relative RMSE of the whole image against the
//!   `reference` method's image.
//!
//! Run: `cargo bench --bench illumination` (about 15 minutes on 2 cores the first time).

#[path = "support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};

use glam::Vec3;
use pyrolight::eval::ImageMetrics;
use pyrolight::render::{render_frame, Silent};
use pyrolight::scene::SceneFile;

use support::voxel_fluence::{cache_fluence, load, lum_rel_rmse, subsample, twin_fluence};

/// The levers: a name and the scene overrides that select it.
const LEVERS: &[(&str, &[&str])] = &[
    ("per voxel, maps ≥ 3 (before)", &["lighting.lattice=0", "lighting.shadows.map_from_level=3"]),
    ("l_min 1, per voxel, maps ≥ 3", &["lighting.lattice=0", "lighting.l_min=1", "lighting.shadows.map_from_level=3"]),
    (
        "lattice 0.5, maps ≥ 3, whole shadows",
        &["lighting.lattice=0.5", "lighting.near_shadow=false", "lighting.shadows.map_from_level=3"],
    ),
    (
        "lattice 1, maps ≥ 3, whole shadows",
        &["lighting.lattice=1", "lighting.near_shadow=false", "lighting.shadows.map_from_level=3"],
    ),
    ("lattice 1, maps ≥ 3", &["lighting.lattice=1", "lighting.shadows.map_from_level=3"]),
    ("lattice 2, no maps", &["lighting.lattice=2"]),
    ("defaults + merged dim lights 0.2", &["lighting.merge_dim=0.2"]),
    ("defaults + merged dim lights 0.5", &["lighting.merge_dim=0.5"]),
    // Every level lights the medium: res-256 then starts at level 0 (the defaults before
    // `lighting.levels`); res-128 is unchanged.
    ("every level (levels 7)", &["lighting.levels=7"]),
    ("defaults (lattice 1, near shadow, no maps)", &[]),
];

/// Single scattering (the levers' subject, what `reference` computes): `lighting.bounces = 0`.
const SINGLE: &str = "lighting.bounces=0";

fn scene(path: &Path, res: [u32; 2], spp: u32, extra: &[&str]) -> SceneFile {
    support::dense_scene(path, res, spp, &[extra, &[SINGLE]].concat())
}

/// Timings and peak memory of one `pyrolight render` process.
struct Run {
    stages: serde_json::Value,
    total: f64,
    peak_mib: f64,
}

fn run_process(dir: &Path, cache: &Path, overrides: &[&str]) -> Run {
    let overrides = [overrides, &[SINGLE]].concat();
    let line = support::render_process(dir, &support::dense_scene_text(cache, [320, 240], 16), &overrides);
    let stages = line["timings"].clone();
    let total = stages.as_object().unwrap().values().filter_map(|v| v.as_f64()).sum(); // per-pass lists are in the totals
    Run { stages, total, peak_mib: line["peak_memory_bytes"].as_f64().unwrap() / (1024.0 * 1024.0) }
}

fn stage(r: &Run, k: &str) -> f64 {
    r.stages[k].as_f64().unwrap_or(0.0)
}

/// The exact twin's fluence at `points`, cached in `target/bench-cache/NAME`.
fn reference_fluence(name: &str, compute: impl FnOnce() -> Vec<Vec3>) -> Vec<Vec3> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-cache").join(name);
    if let Ok(b) = std::fs::read(&path) {
        let f: Vec<f32> = b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        return f.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    }
    let v = compute();
    let _ = std::fs::create_dir_all(path.parent().unwrap());
    let bytes: Vec<u8> = v.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect();
    let _ = std::fs::write(&path, bytes);
    v
}

fn main() {
    let data = support::shared_data();
    let f128 = data.join("mantaflow128/explosion.0016.vdb");
    let f256 = data.join("mantaflow256/explosion.0016.vdb");
    let f64_ = data.join("mantaflow64/explosion.0012.vdb");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-illumination");
    std::fs::create_dir_all(&dir).unwrap();

    // Error references.
    let s128 = scene(&f128, [320, 240], 16, &[]);
    let grids = load(&s128, &f128);
    let points = subsample(grids.density().unwrap(), 3);
    let ref128 = reference_fluence("res128_f16_dense_every27.f32", || twin_fluence(&s128, &grids, &points));
    // res-256: every 6th voxel per axis (the same spacing in world units as res-128's every 3rd).
    let s256 = scene(&f256, [320, 240], 16, &[]);
    let grids256 = load(&s256, &f256);
    let points256 = subsample(grids256.density().unwrap(), 6);
    let ref256 = reference_fluence("res256_f16_dense_every216.f32", || twin_fluence(&s256, &grids256, &points256));
    let ref64 = render_frame(&scene(&f64_, [160, 90], 1, &["render.method=reference"]), &Silent).unwrap().image;

    let mut r = String::from("# illumination benchmark (2 threads)\n\n");
    for (name, cache) in [("res-128 frame 16", &f128), ("res-256 frame 16", &f256)] {
        // `LEVERS=a,b` runs only the levers whose names contain a or b; `FRAMES=128` only res-128.
        if std::env::var("FRAMES").is_ok_and(|f| !name.contains(&f)) {
            continue;
        }
        let floor = run_process(&dir, cache, &["lighting.scattering=false"]);
        r += &format!(
            "## {name}, dense look, 320×240, 16 spp\n\nEmission-only frame: {:.2} s (render {:.2} s), peak {:.0} MiB.\n\n",
            floor.total,
            stage(&floor, "render"),
            floor.peak_mib
        );
        let res128 = name.starts_with("res-128");
        r += "| lever | shadows s | illumination s | render s | total s | × emission-only | peak MiB |";
        r += if res128 {
            " lum. rel. RMSE, res-128 voxels | lum. rel. RMSE, res-64 image |\n|---|---|---|---|---|---|---|---|---|\n"
        } else {
            " lum. rel. RMSE, res-256 voxels |\n|---|---|---|---|---|---|---|---|\n"
        };
        let only = std::env::var("LEVERS").ok();
        for (lever, overrides) in LEVERS {
            if only.as_ref().is_some_and(|o| !o.split(',').any(|w| lever.contains(w))) {
                continue;
            }
            let run = run_process(&dir, cache, overrides);
            r += &format!(
                "| {lever} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} |",
                stage(&run, "shadows") + stage(&run, "filtered_density"),
                stage(&run, "illumination"),
                stage(&run, "render"),
                run.total,
                run.total / floor.total,
                run.peak_mib
            );
            if !res128 {
                let e256 = lum_rel_rmse(
                    &cache_fluence(&scene(cache, [320, 240], 16, overrides), &grids256, &points256),
                    &ref256,
                );
                r += &format!(" {:.2}% |", 100.0 * e256);
            } else {
                let e128 =
                    lum_rel_rmse(&cache_fluence(&scene(&f128, [320, 240], 16, overrides), &grids, &points), &ref128);
                let img = render_frame(&scene(&f64_, [160, 90], 1, overrides), &Silent).unwrap().image;
                let e64 = ImageMetrics::of(&img, &ref64).rel_rmse_lum;
                r += &format!(" {:.2}% | {:.2}% |", 100.0 * e128, 100.0 * e64);
            }
            r += "\n";
            eprintln!("{name}: {lever} done");
        }
        r += "\n";
    }
    r += &format!(
        "Voxel subsamples: {} voxels of res-128 frame 16 (every 3rd per axis), {} of res-256 frame 16 (every 6th).\n",
        points.len(),
        points256.len()
    );
    support::write_report("illumination", &r);
}
