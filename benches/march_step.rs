//! Camera march step benchmark (issue 25's lever `render.step`): for each frame and look, the
//! LGH default render (multiple scattering on) at 320×240, 16 spp, one `pyrolight render`
//! process per step, its render-stage time and its error (`../shared/design/metrics.md`:
//! luminance and RGB relative RMSE over the target's mean, mean luminance ratio) against the
//! same settings marched at 1/8 voxel with 64 spp — the converged march, so the error is the
//! step's bias plus each image's own sampling noise. The noise floor is the error between two
//! seeds at step 0.5 (divided by √2: the noise of one image), stated beside the rows.
//!
//! Writes `docs/eval/march_step.md`. Run: `cargo bench --bench march_step` (about 15 minutes
//! on 2 cores; the targets are most of it).

#[path = "support/mod.rs"]
mod support;

use std::path::Path;

use pyrolight::eval::ImageMetrics;
use support::render_rgb as render;

const STEPS: [f32; 6] = [0.25, 0.5, 0.75, 1.0, 1.5, 2.0];
const RES: [u32; 2] = [320, 240];
const SPP: u32 = 16;

/// (name, density scale, albedo), as the evaluation's looks.
const LOOKS: [(&str, f32, f32); 2] = [("default", 1.0, 0.5), ("dense", 8.0, 0.8)];

fn scene_text(cache: &Path, (_, density, albedo): (&str, f32, f32)) -> String {
    support::look_scene_text(cache, RES, density, albedo, &format!("[render]\nspp = {SPP}\n\n"))
}

fn main() {
    let data = support::shared_data();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-march-step");
    std::fs::create_dir_all(&dir).unwrap();
    let mut report = format!(
        "# Camera march step (`render.step`)\n\nWritten by `cargo bench --bench march_step` (benches/march_step.rs) on 2 cores. \
         LGH defaults (multiple scattering on), {}×{}, {SPP} spp, one `pyrolight render` process per row; error against the \
         same settings at step 1/8 voxel and 64 spp (the converged march), in the conventions of `../shared/design/metrics.md`. \
         The noise floor is one image's sampling noise: the luminance error between seeds 0 and 1 at step 0.5, over √2. \
         Times are the render stage (the camera march) of one run each: compare ratios within a table.\n",
        RES[0], RES[1]
    );
    // (error at step 1 − error at step 0.5, time ratio) per table, for the closing line.
    let mut default_cost: Vec<(f64, f64)> = Vec::new();
    for (set, frame) in [("mantaflow128", 16), ("mantaflow64", 12)] {
        let cache = data.join(set).join(format!("explosion.{frame:04}.vdb"));
        for look in LOOKS {
            let text = scene_text(&cache, look);
            let (target, target_s) = render(&dir, &text, &["render.step=0.125", "render.spp=64"]);
            let (seed1, _) = render(&dir, &text, &["render.step=0.5", "render.seed=1"]);
            report += &format!(
                "\n## {set} frame {frame}, {} look\n\nTarget: {target_s:.1} s of march.\n\n\
                 | step (voxels) | render s | ÷ step 0.5 | lum. rel. RMSE | RGB rel. RMSE | mean lum. ratio |\n|---|---|---|---|---|---|\n",
                look.0
            );
            let mut rows = Vec::new();
            for step in STEPS {
                let (image, seconds) = render(&dir, &text, &[&format!("render.step={step}")]);
                rows.push((step, seconds, ImageMetrics::of_rgb(&image, &target), image));
            }
            let half = rows.iter().find(|r| r.0 == 0.5).map(|r| r.1).unwrap_or(f64::NAN);
            for (step, seconds, m, _) in &rows {
                report += &format!(
                    "| {step} | {seconds:.2} | {:.2} | {:.2}% | {:.2}% | {:.4} |\n",
                    seconds / half,
                    m.rel_rmse_lum * 100.0,
                    m.rel_rmse_rgb * 100.0,
                    m.mean_lum_ratio
                );
            }
            let (at_half, at_one) =
                (rows.iter().find(|r| r.0 == 0.5).unwrap(), rows.iter().find(|r| r.0 == 1.0).unwrap());
            default_cost.push(((at_one.2.rel_rmse_lum - at_half.2.rel_rmse_lum) * 100.0, at_one.1 / at_half.1));
            let at_half = &at_half.3;
            let floor = ImageMetrics::of_rgb(&seed1, at_half).rel_rmse_lum / 2f64.sqrt();
            report += &format!("\nNoise floor (one image at {SPP} spp): {:.2}% luminance.\n", floor * 100.0);
        }
    }
    let range = |f: fn(&(f64, f64)) -> f64| {
        let v: Vec<f64> = default_cost.iter().map(f).collect();
        (v.iter().cloned().fold(f64::INFINITY, f64::min), v.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
    };
    let ((e0, e1), (t0, t1)) = (range(|c| c.0), range(|c| c.1));
    report += &format!(
        "\nThe default is 1 voxel (Blender Cycles' default step rate is 1 too): {t0:.2}–{t1:.2}× the march time of 0.5 \
         voxel for {e0:+.2} to {e1:+.2} points of luminance error at {SPP} spp, with the energy unchanged (the stratified \
         march offset keeps the estimate unbiased); at the default 4 spp each image's own noise is twice as large, and \
         the step's share of the error smaller still.\n"
    );
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/eval");
    std::fs::create_dir_all(&docs).unwrap();
    std::fs::write(docs.join("march_step.md"), &report).unwrap();
    support::write_report("march_step", &report);
}
