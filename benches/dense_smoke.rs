//! Dense smoke's accuracy suite: the defaults' mean luminance against pyrolight's path tracer
//! over every shared cache, three frames of each sequence (fireball, peak, late plume), density
//! ×1 … ×200 and albedo 0.5, 0.8, 0.95 and 1, at 48×36 — and single scattering
//! (`lighting.bounces = 0`) against the path tracer's first order (`render.max_bounces = 0`) in
//! the same rows. The path tracer's image is the average of four seeds of 256 spp
//! (`render.max_bounces` 1024); its mean's noise is the four means' standard error, and its
//! pixels' noise (luminance relative RMSE of the 1024-spp average) is that of two seeds over
//! 2√2. A row says whether the default render warned.
//!
//! Writes `docs/eval/dense_smoke.md` and `docs/eval/dense_smoke.{svg,png}` (mean ratio against
//! the densest voxel's σt·h, one line per albedo, one panel per frame). Run:
//! `cargo bench --bench dense_smoke` (the whole suite: hours on 2 cores);
//! `DENSE_SMOKE=quick` for mantaflow64 frame 12 and mantaflow256 frame 16 at ×1, ×40 and ×200,
//! albedo 0.8 and 0.95 (minutes); `DENSE_SMOKE_FRAMES=m128` keeps the frames whose name contains
//! it; `DENSE_SMOKE_REPORT=NAME` writes `docs/eval/NAME.*` instead. The path tracer's images are
//! kept in `target/bench-dense-smoke/path-traced/` and reused: a rerun renders only pyrolight's.

#[path = "eval/chart.rs"]
#[allow(dead_code)]
mod chart_style;
#[path = "support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use chart_style::COLOURS;
use plotters::prelude::*;
use pyrolight::eval::{luminance, ImageMetrics};
use pyrolight::vdb::{read_float_grids, CacheFile};
use support::exr_rgb::read_exr_rgb;

/// The film of every cell (the path tracer's cost is pixels × samples × collisions).
const RES: [u32; 2] = [48, 36];
/// Path-traced seeds per reference, and samples each.
const PT_SEEDS: u64 = 4;
const PT_SPP: u32 = 256;

/// One frame of a shared cache.
struct Frame {
    name: String,
    cache: PathBuf,
}

/// One cell's measurements.
struct Cell {
    frame: usize,
    density: f32,
    albedo: f32,
    /// σt·h of the densest voxel.
    tau: f64,
    /// The path tracer's mean luminance and its relative standard error.
    pt_mean: f64,
    pt_mean_noise: f64,
    /// Luminance relative RMSE of the path tracer's average (its pixels' noise).
    pt_rmse_noise: f64,
    lgh: ImageMetrics,
    lgh_seconds: f64,
    warned: bool,
    /// Single scattering against the first order, and the first order's mean noise.
    ss_ratio: f64,
    ss_noise: f64,
}

fn scene_text(cache: &Path, density: f32, albedo: f32) -> String {
    format!(
        "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 40.0\nresolution = [{}, {}]\n\n\
         [volume]\npath = \"{}\"\ndensity_scale = {density}\nalbedo = [{albedo}, {albedo}, {albedo}]\n\n\
         [render]\nspp = 16\n\n[output]\nhalf = false\npng = \"\"\n",
        RES[0],
        RES[1],
        cache.display()
    )
}

/// Renders `scene` with `args`; its RGB, wall seconds and whether it warned.
fn render(scene: &Path, exr: &Path, args: &[&str]) -> (Vec<[f32; 3]>, f64, bool) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .arg("render")
        .arg(scene)
        .args(["-q", "--force", "-o"])
        .arg(exr)
        .args(args)
        .output()
        .unwrap();
    let seconds = t.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}: {err}", scene.display());
    (read_exr_rgb(exr).2, seconds, err.contains("warning"))
}

fn mean_lum(rgb: &[[f32; 3]]) -> f64 {
    rgb.iter().map(|&p| luminance(p)).sum::<f64>() / rgb.len() as f64
}

/// The path tracer's average over [`PT_SEEDS`] seeds with `extra` settings: the image, its
/// mean luminance, the mean's relative standard error and the pixels' relative RMSE noise.
/// Each seed's image is kept in `refs` under `key` and reused by later runs (delete the folder
/// after a change to the path tracer).
fn path_traced(scene: &Path, refs: &Path, key: &str, extra: &[&str]) -> (Vec<[f32; 3]>, f64, f64, f64) {
    let spp = PT_SPP.to_string();
    let images: Vec<Vec<[f32; 3]>> = (0..PT_SEEDS)
        .map(|s| {
            let exr = refs.join(format!("{key}.seed{s}.exr"));
            if exr.is_file() {
                return read_exr_rgb(&exr).2;
            }
            let seed = format!("render.seed={}", 101 + s);
            let mut args = vec!["--method", "pathtrace", "--spp", &spp, "--set", &seed];
            for e in extra {
                args.extend(["--set", e]);
            }
            let partial = refs.join(format!("{key}.seed{s}.partial.exr"));
            let image = render(scene, &partial, &args).0;
            std::fs::rename(&partial, &exr).unwrap();
            image
        })
        .collect();
    let n = images.len() as f32;
    let avg: Vec<[f32; 3]> = (0..images[0].len())
        .map(|i| {
            let s = images.iter().fold([0.0f32; 3], |a, im| [a[0] + im[i][0], a[1] + im[i][1], a[2] + im[i][2]]);
            [s[0] / n, s[1] / n, s[2] / n]
        })
        .collect();
    let means: Vec<f64> = images.iter().map(|im| mean_lum(im)).collect();
    let m = means.iter().sum::<f64>() / means.len() as f64;
    let var = means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (means.len() - 1) as f64;
    let mean_noise = (var / means.len() as f64).sqrt() / m;
    let pair = ImageMetrics::of_rgb(&images[1], &images[0]).rel_rmse_lum;
    let rmse_noise = pair / (2.0 * std::f64::consts::SQRT_2);
    (avg, m, mean_noise, rmse_noise)
}

fn frames(data: &Path, quick: bool) -> Vec<Frame> {
    let f = |name: &str, rel: &str| Frame { name: name.into(), cache: data.join(rel) };
    if quick {
        return vec![f("m64 f12", "mantaflow64/explosion.0012.vdb"), f("m256 f16", "mantaflow256/explosion.0016.vdb")];
    }
    vec![
        f("m64 f6 (fireball)", "mantaflow64/explosion.0006.vdb"),
        f("m64 f12 (peak)", "mantaflow64/explosion.0012.vdb"),
        f("m64 f30 (late plume)", "mantaflow64/explosion.0030.vdb"),
        f("m128 f8 (fireball)", "mantaflow128/explosion.0008.vdb"),
        f("m128 f14 (peak)", "mantaflow128/explosion.0014.vdb"),
        f("m128 f20 (late)", "mantaflow128/explosion.0020.vdb"),
        f("m256 f16", "mantaflow256/explosion.0016.vdb"),
        f("variant f12", "variants/explosion_full_nocompression.0012.vdb"),
    ]
}

/// σt·h of the densest voxel at density scale 1 (σt = density × scale per world unit).
fn tau_per_scale(cache: &Path) -> f64 {
    let g = read_float_grids(&CacheFile::new(cache), &["density".to_string()]).unwrap();
    g[0].value_max as f64 * g[0].world_from_index[0]
}

fn main() {
    let data = support::shared_data();
    let quick = std::env::var("DENSE_SMOKE").is_ok_and(|v| v == "quick");
    let keep = std::env::var("DENSE_SMOKE_FRAMES").ok();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("target/bench-dense-smoke");
    let refs = dir.join("path-traced");
    std::fs::create_dir_all(&refs).unwrap();
    let stem = std::env::var("DENSE_SMOKE_REPORT").unwrap_or_else(|_| "dense_smoke".into());
    let frames: Vec<Frame> = frames(&data, quick)
        .into_iter()
        .filter(|f| keep.as_ref().is_none_or(|k| f.name.contains(k.as_str())))
        .collect();
    let (densities, albedos): (&[f32], &[f32]) = if quick {
        (&[1.0, 40.0, 200.0], &[0.8, 0.95])
    } else {
        (&[1.0, 4.0, 16.0, 40.0, 200.0], &[0.5, 0.8, 0.95, 1.0])
    };
    let mut cells: Vec<Cell> = Vec::new();
    for (fi, frame) in frames.iter().enumerate() {
        let tau1 = tau_per_scale(&frame.cache);
        for &density in densities {
            for &albedo in albedos {
                let scene = dir.join("scene.toml");
                std::fs::write(&scene, scene_text(&frame.cache, density, albedo)).unwrap();
                let key = format!("{}_x{density}_a{albedo}", frame.cache.file_stem().unwrap().to_string_lossy());
                let key = format!("{}_{key}", frame.cache.parent().unwrap().file_name().unwrap().to_string_lossy());
                let (pt, pt_mean, pt_mean_noise, pt_rmse_noise) =
                    path_traced(&scene, &refs, &format!("{key}_all"), &["render.max_bounces=1024"]);
                let (pt1, _, ss_noise, _) =
                    path_traced(&scene, &refs, &format!("{key}_first"), &["render.max_bounces=0"]);
                let (lgh, lgh_seconds, warned) = render(&scene, &dir.join("lgh.exr"), &[]);
                let (ss, _, _) = render(&scene, &dir.join("ss.exr"), &["--set", "lighting.bounces=0"]);
                let cell = Cell {
                    frame: fi,
                    density,
                    albedo,
                    tau: tau1 * density as f64,
                    pt_mean,
                    pt_mean_noise,
                    pt_rmse_noise,
                    lgh: ImageMetrics::of_rgb(&lgh, &pt),
                    lgh_seconds,
                    warned,
                    ss_ratio: ImageMetrics::of_rgb(&ss, &pt1).mean_lum_ratio,
                    ss_noise,
                };
                eprintln!(
                    "{} ×{density} albedo {albedo}: σt·h {:.2}, LGH/PT {:.4} (±{:.4}), SS/PT1 {:.4}{}",
                    frame.name,
                    cell.tau,
                    cell.lgh.mean_lum_ratio,
                    cell.pt_mean_noise,
                    cell.ss_ratio,
                    if warned { ", warned" } else { "" }
                );
                cells.push(cell);
            }
        }
    }
    let out = root.join("docs/eval");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join(format!("{stem}.md")), report(&frames, &cells, quick)).unwrap();
    chart(&out.join(&stem), &frames, &cells, albedos);
}

/// The table, a row per cell, and how the cells fare against the targets.
fn report(frames: &[Frame], cells: &[Cell], quick: bool) -> String {
    let mut s = String::from("# Dense smoke: the defaults against the path tracer\n\n");
    s += &format!(
        "`cargo bench --bench dense_smoke`{}: {}×{}, the defaults at 16 spp; the path tracer {PT_SEEDS} seeds × \
         {PT_SPP} spp (`render.max_bounces` 1024), its mean's relative standard error in brackets; single \
         scattering (`lighting.bounces = 0`) against the path tracer's first order (`render.max_bounces = 0`). \
         σt·h: the densest voxel's optical depth. Lum. RMSE: luminance relative RMSE of the default \
         against the path tracer's average, beside the average's own pixel noise. Targets (issue 45): up to σt·h 4 \
         and albedo 0.95 the mean within 3% and the RMSE within 2× the noise, single scattering within 2%; \
         beyond, within 10% and warned.\n\n",
        if quick { " with `DENSE_SMOKE=quick`" } else { "" },
        RES[0],
        RES[1]
    );
    s += "| frame | density | σt·h | albedo | LGH / PT mean (PT ±) | lum. RMSE (PT noise) | SS / first order (±) | warned | LGH s |\n";
    s += "|---|---|---|---|---|---|---|---|---|\n";
    for c in cells {
        s += &format!(
            "| {} | ×{} | {:.2} | {} | {:.3} (±{:.3}) | {:.1}% ({:.1}%) | {:.3} (±{:.3}) | {} | {:.1} |\n",
            frames[c.frame].name,
            c.density,
            c.tau,
            c.albedo,
            c.lgh.mean_lum_ratio,
            c.pt_mean_noise,
            100.0 * c.lgh.rel_rmse_lum,
            100.0 * c.pt_rmse_noise,
            c.ss_ratio,
            c.ss_noise,
            if c.warned { "yes" } else { "no" },
            c.lgh_seconds
        );
    }
    let inside = |c: &&Cell| c.tau <= 4.0 && c.albedo <= 0.95;
    let within = cells.iter().filter(inside).filter(|c| (c.lgh.mean_lum_ratio - 1.0).abs() <= 0.03).count();
    let ss_within = cells.iter().filter(inside).filter(|c| (c.ss_ratio - 1.0).abs() <= 0.02).count();
    let off = cells.iter().filter(|c| (c.lgh.mean_lum_ratio - 1.0).abs() > 0.05);
    let off_unwarned = off.clone().filter(|c| !c.warned).count();
    let near_warned = cells.iter().filter(|c| (c.lgh.mean_lum_ratio - 1.0).abs() <= 0.02 && c.warned).count();
    s += &format!(
        "\nUp to σt·h 4 and albedo 0.95: {within} of {} cells within 3% in mean, single scattering {ss_within} within 2%. \
         More than 5% off: {} cells, {off_unwarned} of them not warned; within 2% but warned: {near_warned}.\n",
        cells.iter().filter(inside).count(),
        off.count(),
    );
    s += &format!(
        "\nThe path tracer's mean luminance per cell ranges {:.3e} … {:.3e}.\n",
        min_mean(cells),
        max_mean(cells)
    );
    s
}

fn min_mean(cells: &[Cell]) -> f64 {
    cells.iter().map(|c| c.pt_mean).fold(f64::MAX, f64::min)
}
fn max_mean(cells: &[Cell]) -> f64 {
    cells.iter().map(|c| c.pt_mean).fold(0.0, f64::max)
}

/// Mean ratio against σt·h (log axis), one line per albedo, one panel per frame.
fn chart(stem: &Path, frames: &[Frame], cells: &[Cell], albedos: &[f32]) {
    if !chart_style::register_font() {
        eprintln!("no font for the chart; the table is written");
        return;
    }
    let cols = frames.len().clamp(1, 4);
    let rows = frames.len().div_ceil(cols);
    let size = (320 * cols as u32, 260 * rows as u32);
    draw(SVGBackend::new(&stem.with_extension("svg"), size).into_drawing_area(), frames, cells, albedos, rows, cols);
    draw(BitMapBackend::new(&stem.with_extension("png"), size).into_drawing_area(), frames, cells, albedos, rows, cols);
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    frames: &[Frame],
    cells: &[Cell],
    albedos: &[f32],
    rows: usize,
    cols: usize,
) {
    root.fill(&WHITE).unwrap();
    let taus = cells.iter().map(|c| c.tau);
    let (lo, hi) = taus.fold((f64::MAX, f64::MIN), |(a, b), t| (a.min(t), b.max(t)));
    let (x0, x1) = (lo * 0.7, hi * 1.4);
    let ratios = cells.iter().map(|c| c.lgh.mean_lum_ratio);
    let (y0, y1) = ratios.fold((0.9f64, 1.1f64), |(a, b), r| (a.min(r - 0.02), b.max(r + 0.02)));
    for (fi, (area, frame)) in root.split_evenly((rows, cols)).iter().zip(frames).enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(&frame.name, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .unwrap();
        chart
            .configure_mesh()
            .x_desc("σt·h of the densest voxel")
            .y_desc("LGH / path tracer")
            .label_style(("sans-serif", 11))
            .draw()
            .unwrap();
        for band in [0.97, 1.03] {
            chart.draw_series(LineSeries::new([(x0, band), (x1, band)], RGBColor(200, 200, 200))).unwrap();
        }
        for (ai, &albedo) in albedos.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = cells
                .iter()
                .filter(|c| c.frame == fi && c.albedo == albedo)
                .map(|c| (c.tau, c.lgh.mean_lum_ratio))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let colour = COLOURS[ai % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .unwrap()
                .label(format!("albedo {albedo}"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 14, y)], colour.stroke_width(2)));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled()))).unwrap();
        }
        if fi == 0 {
            chart.configure_series_labels().label_font(("sans-serif", 10)).background_style(WHITE).draw().unwrap();
        }
    }
    root.present().unwrap();
}
