//! Footprint pyramid benchmark (issue 25's lever `render.footprint_filter`): frames seen so
//! small that a pixel spans many voxels, each rendered by LGH at its defaults with the pyramid
//! off and on (and at `footprint_bias` ±1), at 4 and 16 spp, one `pyrolight render` process per
//! image: its error (`../shared/design/metrics.md`: luminance relative RMSE over the target's
//! mean, mean luminance ratio) against the same frame marched at the voxels (pyramid off,
//! `render.footprint` 0: step 1 voxel) at 1024 spp — what the pixels average, converged — and
//! its noise, the luminance error between seeds 0 and 1.
//!
//! Writes `docs/eval/footprint.md`. Run: `cargo bench --bench footprint` (about 5 minutes on 2
//! cores: the lighting of each process is most of it).

#[path = "support/mod.rs"]
mod support;

use std::path::Path;

use pyrolight::eval::ImageMetrics;
use support::render_rgb as render;

/// A frame and look, and the resolutions it is seen at: (cache set, frame, look name, density
/// scale, albedo, resolutions).
type Frame = (&'static str, u32, &'static str, f32, f32, &'static [[u32; 2]]);

const FRAMES: [Frame; 3] = [
    ("mantaflow256", 16, "dense", 8.0, 0.8, &[[40, 30], [20, 15], [10, 8]]),
    ("mantaflow256", 16, "default", 1.0, 0.5, &[[20, 15]]),
    ("mantaflow128", 16, "dense", 8.0, 0.8, &[[12, 9]]),
];

/// (row name, overrides).
const SETTINGS: [(&str, &[&str]); 4] = [
    ("off (the voxels)", &["render.footprint_filter=false"]),
    ("on", &["render.footprint_filter=true"]),
    ("on, bias −1", &["render.footprint_filter=true", "render.footprint_bias=-1"]),
    ("on, bias +1", &["render.footprint_filter=true", "render.footprint_bias=1"]),
];

fn main() {
    let data = support::shared_data();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-footprint");
    std::fs::create_dir_all(&dir).unwrap();
    let mut report = String::from(
        "# Footprint pyramid (`render.footprint_filter`)\n\nWritten by `cargo bench --bench footprint` (benches/footprint.rs) \
         on 2 cores. LGH defaults (multiple scattering on) but for the rows' settings, one `pyrolight render` process per \
         image; error against the frame marched at the voxels (pyramid off, `render.footprint` 0) at 1024 spp, in the \
         conventions of `../shared/design/metrics.md` (luminance); noise is the luminance error between seeds 0 and 1. \
         P is the pixel's footprint in voxels where rays enter the volume (the level read is ⌊log2 P − 2 + bias⌋, none \
         below 1). Render seconds are the camera march with the pyramid's build.\n",
    );
    for (set, frame, look, density, albedo, resolutions) in FRAMES {
        let cache = data.join(set).join(format!("explosion.{frame:04}.vdb"));
        for &res in resolutions {
            let text = support::look_scene_text(&cache, res, density, albedo, "");
            let (target, _) =
                render(&dir, &text, &["render.spp=1024", "render.footprint=0", "render.footprint_filter=false"]);
            report += &format!(
                "\n## {set} frame {frame}, {look} look (density ×{density}, albedo {albedo}), {}×{}\n\n\
                 | setting | spp | lum. rel. RMSE | noise (seed 0 vs 1) | mean lum. ratio | render s |\n|---|---|---|---|---|---|\n",
                res[0], res[1]
            );
            for spp in [4u32, 16] {
                for (name, overrides) in SETTINGS {
                    let spp_key = format!("render.spp={spp}");
                    let mut o: Vec<&str> = overrides.to_vec();
                    o.push(&spp_key);
                    let (image, seconds) = render(&dir, &text, &o);
                    o.push("render.seed=1");
                    let (other, _) = render(&dir, &text, &o);
                    let m = ImageMetrics::of_rgb(&image, &target);
                    let noise = ImageMetrics::of_rgb(&other, &image).rel_rmse_lum;
                    report += &format!(
                        "| {name} | {spp} | {:.2}% | {:.2}% | {:.4} | {seconds:.2} |\n",
                        m.rel_rmse_lum * 100.0,
                        noise * 100.0,
                        m.mean_lum_ratio
                    );
                }
            }
        }
    }
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/eval");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("footprint.md"), &report).unwrap();
    support::write_report("footprint", &report);
}
