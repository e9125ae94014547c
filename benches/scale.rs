//! Scale benchmark (issue 25): the same fire at three simulation resolutions and at 1080p.
//! res-256 frame 16 and the same frame upsampled 2× and 4× per axis by
//! `../shared/tools/upsample_vdb.py` (same fire, same extent, 8× and 64× the voxels; the
//! script needs Debian's `python3-openvdb`, the caches are made once into
//! `target/bench-scale/`), dense look (density ×8, albedo 0.8), 320×240, 16 spp: emission
//! only, single scattering and the defaults (multiple scattering), each row one `pyrolight
//! render` process, its stage times and peak memory from `--stats`; then res-128 frame 16
//! (the bundled cache) at 320×240 and at 1920×1080 (4 spp, default look), and each upsampled
//! frame's image against the res-256 frame's (the same fire: luminance relative RMSE, with
//! the res-256 frame's seed-to-seed noise beside it).
//!
//! Writes `docs/eval/scale.md`. Run: `cargo bench --bench scale` (about 5 minutes on 2 cores
//! once the caches exist).

#[path = "support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use pyrolight::eval::ImageMetrics;
use support::exr_rgb::read_exr_rgb;

/// One row: name, cache, resolution, spp, look (density scale, albedo).
struct Frame {
    name: String,
    cache: PathBuf,
    res: [u32; 2],
    spp: u32,
    density_scale: f32,
    albedo: f32,
}

fn scene_text(f: &Frame) -> String {
    format!(
        "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nup = [0.0, 0.0, 1.0]\nfov = 40.0\n\
         resolution = [{}, {}]\n\n[volume]\npath = \"{}\"\ndensity_scale = {:.1}\nalbedo = [{a:.1}, {a:.1}, {a:.1}]\n\n\
         [render]\nspp = {}\n\n[output]\nhalf = false\n",
        f.res[0],
        f.res[1],
        f.cache.display(),
        f.density_scale,
        f.spp,
        a = f.albedo
    )
}

/// The three settings of a row: (column, overrides).
const MODES: [(&str, &[&str]); 3] = [
    ("emission only", &["lighting.scattering=false"]),
    ("single scattering", &["lighting.bounces=0"]),
    ("default (multiple scattering)", &[]),
];

/// Upsamples `src` by `factor` into `dst` unless it exists; false when the script cannot run.
fn upsample(src: &Path, dst: &Path, factor: u32) -> bool {
    if dst.is_file() {
        return true;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/tools/upsample_vdb.py");
    let tmp = dst.with_extension("partial.vdb");
    let ok = Command::new("/usr/bin/python3")
        .arg(&script)
        .arg(src)
        .arg(&tmp)
        .arg(factor.to_string())
        .status()
        .is_ok_and(|s| s.success());
    ok && std::fs::rename(&tmp, dst).is_ok()
}

/// Active voxels of the cache's `density` grid (`pyrolight info --json`).
fn density_voxels(cache: &Path) -> Option<i64> {
    let out = Command::new(env!("CARGO_BIN_EXE_pyrolight")).arg("info").arg(cache).arg("--json").output().ok()?;
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).ok()?;
    v.as_array()?.iter().find(|g| g["name"] == "density").and_then(|g| g["active_voxels"].as_i64())
}

fn stage(stats: &serde_json::Value, name: &str) -> f64 {
    stats["timings"][name].as_f64().unwrap_or(0.0)
}

fn main() {
    let data = support::shared_data();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("target/bench-scale");
    std::fs::create_dir_all(&dir).unwrap();
    let r256 = data.join("mantaflow256/explosion.0016.vdb");
    let mut frames = vec![Frame {
        name: "res-256 f16".into(),
        cache: r256.clone(),
        res: [320, 240],
        spp: 16,
        density_scale: 8.0,
        albedo: 0.8,
    }];
    let mut notes = String::new();
    for factor in [2u32, 4] {
        let dst = dir.join(format!("res256_x{factor}.vdb"));
        if upsample(&r256, &dst, factor) {
            frames.push(Frame {
                name: format!("×{factor} ({}-class)", 256 * factor),
                cache: dst,
                res: [320, 240],
                spp: 16,
                density_scale: 8.0,
                albedo: 0.8,
            });
        } else {
            notes += &format!("- ×{factor}: not measured (`upsample_vdb.py` needs Debian's `python3-openvdb`).\n");
        }
    }
    let r128 = data.join("mantaflow128/explosion.0016.vdb");
    frames.push(Frame {
        name: "res-128 f16".into(),
        cache: r128.clone(),
        res: [320, 240],
        spp: 16,
        density_scale: 8.0,
        albedo: 0.8,
    });
    frames.push(Frame {
        name: "res-128 f16, 1920×1080, 4 spp, default look".into(),
        cache: r128,
        res: [1920, 1080],
        spp: 4,
        density_scale: 1.0,
        albedo: 0.5,
    });

    let mut report = String::from(
        "# Scale: cost follows the image, not the cache\n\nWritten by `cargo bench --bench scale` (benches/scale.rs) on 2 cores. \
         res-256 frame 16 and the same frame upsampled 2× and 4× per axis (`../shared/tools/upsample_vdb.py`: same fire, same \
         extent), dense look (density ×8, albedo 0.8) unless stated, 320×240, 16 spp, defaults otherwise; each cell one \
         `pyrolight render` process (`--stats`: total seconds and peak memory). One run each on a noisy machine: compare \
         ratios within the table.\n\n\
         | cache | active density voxels | emission only | single scattering | default (multiple scattering) | stages of the default | peak memory (default) |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let mut images: Vec<(String, Vec<[f32; 3]>)> = Vec::new();
    let mut base_default = f64::NAN;
    for f in &frames {
        let text = scene_text(f);
        let mut cells = Vec::new();
        let mut last = serde_json::Value::Null;
        for (_, o) in MODES {
            let stats = support::render_process(&dir, &text, o);
            cells.push(stats["timings"].as_object().map_or(0.0, |t| {
                t.iter().filter(|(k, _)| k.as_str() != "bounces").filter_map(|(_, v)| v.as_f64()).sum::<f64>()
            }));
            last = stats;
        }
        if f.res == [320, 240] && f.cache.to_string_lossy().contains("mantaflow256") || f.name.starts_with('×') {
            images.push((f.name.clone(), read_exr_rgb(&dir.join("out.exr")).2));
        }
        if f.name.starts_with("res-256") {
            base_default = cells[2];
        }
        let voxels = last["cache_voxels"].as_u64().unwrap_or(0);
        let stages = ["hierarchy", "illumination", "multiple_scattering", "render"]
            .map(|s| format!("{} {:.1} s", s.replace('_', " "), stage(&last, s)))
            .join(", ");
        let peak = last["peak_memory_bytes"].as_f64().unwrap_or(0.0) / (1024.0 * 1024.0);
        let ratio =
            if f.res == [320, 240] { format!(" ({:.2}× res-256)", cells[2] / base_default) } else { String::new() };
        let active = density_voxels(&f.cache).map_or("—".into(), |v| format!("{:.2} M", v as f64 / 1e6));
        report += &format!(
            "| {} | {active} | {:.1} s | {:.1} s | {:.1} s{ratio}; ÷ emission only {:.2} | {stages}; cache voxels {voxels} | {peak:.0} MiB |\n",
            f.name,
            cells[0],
            cells[1],
            cells[2],
            cells[2] / cells[0],
        );
    }
    if let Some((_, base)) = images.first() {
        let text = scene_text(&frames[0]);
        support::render_process(&dir, &text, &["render.seed=1"]);
        let seed1 = read_exr_rgb(&dir.join("out.exr")).2;
        let floor = ImageMetrics::of_rgb(&seed1, base).rel_rmse_lum;
        report += &format!(
            "\nThe upsampled frames' images (defaults) against the res-256 frame's, luminance relative RMSE (the res-256 frame \
             at seed 1 against seed 0: {:.2}%):\n\n",
            floor * 100.0
        );
        for (name, im) in images.iter().skip(1) {
            let m = ImageMetrics::of_rgb(im, base);
            report +=
                &format!("- {name}: {:.2}% (mean luminance ratio {:.4})\n", m.rel_rmse_lum * 100.0, m.mean_lum_ratio);
        }
    }
    if !notes.is_empty() {
        report += &format!("\n{notes}");
    }
    let docs = root.join("docs/eval");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("scale.md"), &report).unwrap();
    support::write_report("scale", &report);
}
