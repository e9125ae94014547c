//! Multiple scattering through the hierarchy: no pass at albedo 0; more bounces
//! never darken a pixel; each bounce adds less than the one before on the dense frame; LGH
//! with multiple scattering against the converged path tracer.

use crate::common;

use std::path::{Path, PathBuf};

use pyrolight::eval::{luminance, ImageMetrics};
use pyrolight::render::{FrameImage, RenderedFrame};
use pyrolight::scene::SceneFile;

fn render_with(path: &Path, o: &[&str], threads: usize) -> RenderedFrame {
    common::render_on(&SceneFile::load(path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap(), threads)
}

fn bits(im: &FrameImage) -> Vec<u32> {
    im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).chain(im.depth.iter().map(|d| d.to_bits())).collect()
}

fn mean_lum(px: &[[f32; 3]]) -> f64 {
    px.iter().map(|p| luminance(*p)).sum::<f64>() / px.len() as f64
}

/// The bundled res-128 frame 16, dense look (density ×8, albedo 0.8), at 32×24.
fn dense_frame(dir: &Path) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nresolution = [32, 24]\n\n[volume]\npath = \"{}\"\ndensity_scale = 8.0\n\
             albedo = [0.8, 0.8, 0.8]\n\n[render]\nspp = 4\n",
            common::bundled_frame().display()
        ),
    )
    .unwrap();
    path
}

#[test]
fn albedo_zero_runs_no_pass_and_changes_no_bit() {
    let dir = common::scratch("ms_albedo0");
    let path = common::small_scene(&dir, "");
    let none = render_with(&path, &["volume.albedo=[0.0, 0.0, 0.0]"], 2);
    let three = render_with(&path, &["volume.albedo=[0.0, 0.0, 0.0]", "lighting.bounces=3"], 2);
    assert_eq!(bits(&none.image), bits(&three.image));
    assert!(three.timings.bounces.is_empty(), "{:?}", three.timings.bounces);
    // With albedo the same scene runs three passes.
    let lit = render_with(&path, &["lighting.bounces=3"], 2);
    assert_eq!(lit.timings.bounces.len(), 3);
    assert!(lit.image.multiple_scattering.iter().any(|p| p[1] > 0.0));
}

#[test]
fn more_bounces_never_decrease_a_pixel_and_are_bit_identical_on_two_threads() {
    let dir = common::scratch("ms_monotone");
    let path = common::small_scene(&dir, "");
    let images: Vec<FrameImage> = (0..4)
        .map(|b| render_with(&path, &[&format!("lighting.bounces={b}"), "lighting.tail_ms=false"], 2).image)
        .collect();
    for b in 1..images.len() {
        let (lo, hi) = (&images[b - 1], &images[b]);
        for (i, (p, q)) in lo.beauty.iter().zip(&hi.beauty).enumerate() {
            // Exact in real arithmetic; the trilinear look-up of the summed field may round a
            // larger sum an ulp lower.
            assert!((0..3).all(|c| q[c] >= p[c] * (1.0 - 1e-6)), "bounce {b}, pixel {i}: {q:?} < {p:?}");
        }
        assert!(mean_lum(&hi.rgb()) > mean_lum(&lo.rgb()), "bounce {b} added nothing");
    }
    let one = render_with(&path, &["lighting.bounces=2", "lighting.tail_ms=false"], 1).image;
    assert_eq!(bits(&one), bits(&images[2]));
}

/// Dense frame: the light each pass adds (mean luminance of the image) shrinks pass by pass,
/// and the first pass adds less than single scattering.
#[test]
fn each_bounce_adds_less_than_the_one_before_on_the_dense_frame() {
    let dir = common::scratch("ms_decreasing");
    let path = dense_frame(&dir);
    let mut added = Vec::new();
    let mut last = mean_lum(&render_with(&path, &["lighting.scattering=false"], 2).image.rgb());
    for b in 0..=4 {
        let m = mean_lum(
            &render_with(
                &path,
                &[&format!("lighting.bounces={b}"), "lighting.l_min_ms=2", "lighting.tail_ms=false"],
                2,
            )
            .image
            .rgb(),
        );
        added.push(m - last);
        last = m;
    }
    eprintln!("mean luminance added by single scattering, then each pass: {added:.5?}");
    for b in 1..added.len() {
        assert!(added[b] > 0.0 && added[b] < added[b - 1], "pass {b}: {added:?}");
    }
}

/// LGH with multiple scattering (the defaults: 2 passes and the geometric tail) against the path
/// tracer (2 seeds × 4096 spp, all orders) on the dense frame at 32×24; the LGH at 256 spp so
/// that its pixel jitter is converged too.
#[test]
fn lgh_with_multiple_scattering_matches_the_converged_path_tracer() {
    let dir = common::scratch("ms_vs_pathtrace");
    let path = dense_frame(&dir);
    let t = std::time::Instant::now();
    let pt = |seed: &str| render_with(&path, &["render.method=pathtrace", "render.spp=4096", seed], 2).image;
    let (a, b) = (pt("render.seed=1"), pt("render.seed=2"));
    let t_pt = t.elapsed().as_secs_f64();
    let noise = ImageMetrics::of(&a, &b).rel_rmse_lum / 2f64.sqrt();
    let mut traced = a.clone();
    for (p, q) in traced.beauty.iter_mut().zip(&b.beauty) {
        for c in 0..4 {
            p[c] = 0.5 * (p[c] + q[c]);
        }
    }
    eprintln!(
        "path tracer 2×4096 spp: {t_pt:.1} s, noise of one image {noise:.4} (of the average {:.4})",
        noise / 2f64.sqrt()
    );
    let single = render_with(&path, &["render.spp=256", "lighting.bounces=0"], 2).image;
    let m_single = ImageMetrics::of(&single, &traced);
    eprintln!(
        "single scattering: luminance relative RMSE {:.4}, mean {:.4}",
        m_single.rel_rmse_lum, m_single.mean_lum_ratio
    );
    // Measured (luminance relative RMSE against the average of the two path-traced images, whose
    // own noise is 2.2%; `benches/multiple_scattering.rs` measures against 2 × 16 384 spp): the
    // defaults (2 passes + tail, vertex lights, l_min_ms 1, lattice_ms 1) 2.7% (mean 1.000; 1.9%
    // with the reference's noise taken out; 3.0% at lattice_ms 2, 3.5% before the first level's
    // cells absorbed their own light); l_min_ms 2 4.9% (mean 0.987; 7.9% at lattice_ms 2, 5.9%
    // before: its 4-voxel cells absorb more of their own light at the centre); single
    // scattering alone 62.5% (mean 0.806). Bounds with about a third of headroom.
    let mut defaults = None;
    for (l_min_ms, bound) in [("1", 0.035), ("2", 0.065)] {
        let r = render_with(&path, &["render.spp=256", &format!("lighting.l_min_ms={l_min_ms}")], 2);
        let m = ImageMetrics::of(&r.image, &traced);
        eprintln!(
            "l_min_ms {l_min_ms}, defaults: passes {:.2} s ({:.2?}), illumination {:.2} s; luminance relative RMSE {:.4} \
             ({:.4} without the reference's noise), mean {:.4}",
            r.timings.multiple_scattering,
            r.timings.bounces,
            r.timings.illumination,
            m.rel_rmse_lum,
            (m.rel_rmse_lum.powi(2) - (noise / 2f64.sqrt()).powi(2)).max(0.0).sqrt(),
            m.mean_lum_ratio
        );
        assert!(m.rel_rmse_lum < bound, "l_min_ms {l_min_ms}: {m:?}");
        assert!((m.mean_lum_ratio - 1.0).abs() < 0.03, "l_min_ms {l_min_ms}: {m:?}");
        assert!(m.rel_rmse_lum < 0.2 * m_single.rel_rmse_lum);
        defaults.get_or_insert(r.image);
    }
    // The geometric tail against 8 explicit passes (the same settings otherwise). Measured 0.63%
    // luminance relative RMSE, mean −0.01%.
    let explicit = render_with(&path, &["render.spp=256", "lighting.bounces=8", "lighting.tail_ms=false"], 2).image;
    let m_tail = ImageMetrics::of(defaults.as_ref().unwrap(), &explicit);
    eprintln!("2 passes + tail against 8 passes: {m_tail:?}");
    assert!(m_tail.rel_rmse_lum < 0.015 && (m_tail.mean_lum_ratio - 1.0).abs() < 0.01, "{m_tail:?}");
}

/// The energy balance leaves optically thin smoke alone: on the bundled dense frame (σt·h ≈ 0.25
/// across its densest cell) the image is bit-identical with `lighting.balance_ms` off; at
/// density ×40 (σt·h ≈ 1.2) the passes are scaled, the image changes, and it is the same on one
/// thread and two.
#[test]
fn the_energy_balance_leaves_thin_smoke_bit_identical() {
    let dir = common::scratch("ms_balance_thin");
    let path = dense_frame(&dir);
    let on = render_with(&path, &[], 2);
    let off = render_with(&path, &["lighting.balance_ms=false"], 2);
    assert_eq!(bits(&on.image), bits(&off.image));
    let thick = render_with(&path, &["volume.density_scale=40"], 2);
    let thick_off = render_with(&path, &["volume.density_scale=40", "lighting.balance_ms=false"], 2);
    assert_ne!(bits(&thick.image), bits(&thick_off.image));
    // Brighter: the passes alone lose light in such cells.
    assert!(mean_lum(&thick.image.rgb()) > mean_lum(&thick_off.image.rgb()));
    // The balance's sums do not depend on the threads.
    assert_eq!(bits(&thick.image), bits(&render_with(&path, &["volume.density_scale=40"], 1).image));
}

/// The diffusion tail replaces the geometric one only in thick, nearly white smoke: on the
/// bundled dense frame at density ×40 (σt·h ≈ 1.2) and albedo 0.8 the image is bit-identical
/// with `lighting.diffusion_ms` off; at albedo 1 it changes, and it is the same on one thread
/// and two (the solve's sums are added in a fixed order).
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn the_diffusion_tail_applies_to_thick_white_smoke_only() {
    let dir = common::scratch("ms_diffusion_tail");
    let path = dense_frame(&dir);
    let grey = ["volume.density_scale=40", "volume.albedo=[0.8, 0.8, 0.8]"];
    let grey_off = [grey[0], grey[1], "lighting.diffusion_ms=false"];
    assert_eq!(bits(&render_with(&path, &grey, 2).image), bits(&render_with(&path, &grey_off, 2).image));
    let white = ["volume.density_scale=40", "volume.albedo=[1, 1, 1]"];
    let on = render_with(&path, &white, 2);
    let off = render_with(&path, &[white[0], white[1], "lighting.diffusion_ms=false"], 2);
    assert_ne!(bits(&on.image), bits(&off.image));
    assert!(mean_lum(&on.image.rgb()).is_finite());
    assert_eq!(bits(&on.image), bits(&render_with(&path, &white, 1).image));
}

/// mantaflow64 frame 12 at 32×24, 4 spp, the path tracer's bounces capped at `max_bounces`,
/// written to a scratch directory `name`.
fn mantaflow64_frame12(data: &Path, name: &str, max_bounces: u32) -> PathBuf {
    let path = common::scratch(name).join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nresolution = [32, 24]\n\n[volume]\npath = \"{}\"\n\n[render]\nspp = 4\nmax_bounces = {max_bounces}\n",
            data.join("mantaflow64/explosion.0012.vdb").display()
        ),
    )
    .unwrap();
    path
}

/// The mean luminance of `path` at density scale `density` and grey `albedo`, with `o`.
fn look_mean(path: &Path, density: f32, albedo: f32, o: &[&str]) -> f64 {
    let look = [format!("volume.density_scale={density}"), format!("volume.albedo=[{albedo}, {albedo}, {albedo}]")];
    let mut all: Vec<&str> = look.iter().map(String::as_str).collect();
    all.extend_from_slice(o);
    mean_lum(&render_with(path, &all, 2).image.rgb())
}

/// mantaflow64 frame 12 at 32×24 across optical thickness and albedo: density ×1,
/// ×16, ×40 and ×1000, albedo 0, 0.5, 0.8 and 1, against the path tracer (256 spp, 512
/// bounces): the defaults' mean luminance within [`bounds_for`] of it, and each pass (without
/// the tail) adding less light to the image than the order before. Before the first level's
/// cells absorbed their own light (`shadow::self_absorption`), at albedo 0.8: ×16 1.29, ×40
/// 3.3, ×1000 ~3000, the passes growing; now 1.00, 1.00, 0.87 (all measurements in
/// [`bounds_for`]). At ×16 and ×40, albedo 0.8, the energy balance must bring the mean nearer
/// the path tracer's than the passes alone.
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
// `!(a < b)`: a NaN fails the check too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn passes_lose_energy_and_match_the_path_tracer_at_any_thickness() {
    let Some(data) = common::shared_data() else { return };
    let path = mantaflow64_frame12(&data, "ms_sweep", 512);
    let mut failures = Vec::new();
    for density in [1.0f32, 16.0, 40.0, 1000.0] {
        for albedo in [0.0f32, 0.5, 0.8, 1.0] {
            let with = |o: &[&str]| look_mean(&path, density, albedo, o);
            // Opaque white smoke passes its light on through tens of thousands of orders.
            let bounces = if density >= 1000.0 && albedo == 1.0 { 65536 } else { 512 };
            let traced = with(&["render.method=pathtrace", "render.spp=256", &format!("render.max_bounces={bounces}")]);
            let lgh = with(&[]);
            let mut added = Vec::new();
            let mut last = with(&["lighting.scattering=false"]);
            for b in 0..=3 {
                let m = with(&[&format!("lighting.bounces={b}"), "lighting.tail_ms=false"]);
                added.push(m - last);
                last = m;
            }
            let ratio = lgh / traced;
            eprintln!("density ×{density}, albedo {albedo}: LGH / path tracer {ratio:.4}; added per order {added:.5?}");
            // Where the passes' energy is balanced (σt·h 1 and 2.5 across the densest cell
            // here), the balance brings the mean nearer the path tracer's than the passes alone.
            if (density == 16.0 || density == 40.0) && albedo == 0.8 {
                let alone = with(&["lighting.balance_ms=false"]) / traced;
                eprintln!("  without the balance: {alone:.4}");
                if !((ratio - 1.0).abs() < (alone - 1.0).abs()) {
                    failures.push(format!("×{density}, albedo {albedo}: balanced {ratio:.4}, alone {alone:.4}"));
                }
            }
            if albedo == 0.0 {
                if added[1..].iter().any(|&a| a != 0.0) {
                    failures.push(format!("×{density}, albedo 0: a pass added light: {added:?}"));
                }
            } else {
                for b in 1..added.len() {
                    if !(added[b] < added[b - 1]) {
                        failures.push(format!("×{density}, albedo {albedo}: pass {b} adds more: {added:?}"));
                    }
                }
            }
            let (lo, hi) = bounds_for(density, albedo);
            if !(lo..=hi).contains(&ratio) {
                failures.push(format!("×{density}, albedo {albedo}: mean {ratio:.4}, outside [{lo}, {hi}]"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Opaque, nearly white smoke: mantaflow64 frame 12 at 32×24, σt·h 26 and 64 in the
/// densest cell, albedo 0.98 and 0.99, where the path tracer converges within its 1024 bounces
/// (512 give the same mean to 0.2% at 0.99 ×1000): the defaults' mean within 20% of it (the
/// goal is 5%). Before the diffusion tail was kept in cells this thick at these albedos,
/// measured 0.711 (0.98 ×400) and 0.541 (0.99 ×1000), then 0.954 and 1.026 — with camera steps
/// grown to 2 voxels that sampled the smoke below its lit skin, where the passes' light sits
/// deeper than the path tracer's. Marched at steps a mean free path thin at the densest smoke
/// (`render::opaque_steps`, 0.25 voxel here, the finest), which makes emission alone at ×1000 0.935 →
/// 1.014 of the path tracer's, they are 0.846 and 0.849: the multiple scattering of opaque
/// white smoke is 15% dark at the skin the camera sees. Above 0.995 and at albedo 1 (×1000,
/// against path tracers at 4096 and 65536 bounces), where the solve used to fade out in
/// opaque cells: measured 0.673 and 0.082 with it faded, 0.921 and 1.39 with it kept in full,
/// 0.921 and 1.065 now (a quarter of the fade kept at albedo 1); the path tracer at 65536
/// bounces still gains light there (1024, 4096, 16384 bounces: 0.37, 0.58, 0.81 of its mean
/// at 128 spp), so it may sit a few per cent below the converged mean, and the bound is 1.15.
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn opaque_nearly_white_smoke_keeps_its_light() {
    let Some(data) = common::shared_data() else { return };
    let path = mantaflow64_frame12(&data, "ms_opaque_white", 1024);
    let mut failures = Vec::new();
    let cases = [
        (400.0f32, 0.98f32, 1024, 1.1),
        (1000.0, 0.99, 1024, 1.1),
        (1000.0, 0.995, 4096, 1.1),
        (1000.0, 1.0, 65536, 1.15),
    ];
    for (density, albedo, bounces, hi) in cases {
        let with = |o: &[&str]| look_mean(&path, density, albedo, o);
        let traced = with(&["render.method=pathtrace", "render.spp=256", &format!("render.max_bounces={bounces}")]);
        let ratio = with(&[]) / traced;
        eprintln!("density ×{density}, albedo {albedo}: LGH / path tracer {ratio:.4}");
        if !(0.8..=hi).contains(&ratio) {
            failures.push(format!("×{density}, albedo {albedo}: {ratio:.4}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The sweep's range for LGH / path tracer (mean luminance) of a look. The goal is ±5%
/// everywhere; it is met up to ×40 below albedo 1 (measured 0.994…1.018; the energy balance
/// brings ×16 and ×40 at albedo 0.8 from 0.98 to 1.00) and by emission alone at any density
/// (×1000 1.014: no camera step is thicker than a mean free path at the densest smoke its ray meets,
/// `render::opaque_steps`; 0.935 before). Where it is not, the range still refuses any gain
/// of energy and states what is left: at ×1000 the fire and the smoke are opaque within a
/// voxel, and the cache's centre samples miss the skin the camera sees (0.914 at albedo 0.5,
/// 0.901 at 0.8; 0.86 and 0.87 with steps that skipped the skin); at albedo 1 no light is
/// absorbed and thick smoke passes it on through hundreds of orders, which the passes, the
/// geometric tail and a balance of one factor a pass do not follow (0.92 at ×16, 0.75 at
/// ×40); the diffusion tail (`lighting.diffusion_ms`) brings ×16 to 0.90 and ×40 to 0.85
/// (0.875 with the camera's steps at 1 voxel there, where 0.39 voxel reads the skin); at ×1000
/// three quarters of it are kept (1.07 against a path tracer at 65536 bounces, which still
/// gains light there: see `opaque_nearly_white_smoke_keeps_its_light`).
fn bounds_for(density: f32, albedo: f32) -> (f64, f64) {
    match (density, albedo) {
        (d, a) if d <= 40.0 && (a < 1.0 || d <= 1.0) || a == 0.0 => (0.95, 1.05),
        (d, _) if d <= 40.0 => (0.8, 1.05),
        (_, a) if a < 1.0 => (0.87, 1.05),
        _ => (0.8, 1.15),
    }
}

/// Smoke the passes are known to get wrong (the sweep above: thick and near-white) renders with
/// a warning naming the frame and the unbiased method; the same thickness at albedo 0.8, which
/// the sweep found right, renders without one. Bundled frame (densest voxel 0.66, h = 1/32):
/// density ×64 gives σt·h ≈ 1.3.
#[test]
fn thick_near_white_smoke_is_warned() {
    let dir = common::scratch("ms_thick_warning");
    let scene = common::example_view_scene(&dir, &common::bundled_frame(), [12, 8], 64.0, "[render]\nspp = 1\n");
    let run = |albedo: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
            .arg("render")
            .arg(&scene)
            .args(["-o"])
            .arg(dir.join("out.exr"))
            .args(["--set", &format!("volume.albedo=[{albedo}, {albedo}, {albedo}]")])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", common::stderr(&o));
        common::stderr(&o)
    };
    let white = run("1.0");
    assert!(
        white.contains("explosion.0016.vdb") && white.contains("optically thick") && white.contains("pathtrace"),
        "{white}"
    );
    let grey = run("0.8");
    assert!(!grey.contains("optically thick"), "{grey}");
}

/// Thick smoke runs its passes as their energy balance and tails were fitted: on the
/// bundled frame at density ×64 (σt·h ≈ 1.3 across the densest voxel) `lighting.l_min_ms` 2,
/// `lattice_ms` 0, `near_shadow_ms` and `lights_ms = "voxels"` leave the image bit-identical
/// to the defaults' and are named in a warning (applied there, mantaflow64 frame 12 ×40 at
/// albedo 0.8 rendered 1.77 and 1.84 of the path tracer's mean with the middle two); a first
/// level raised by `l_min` is warned there. In thin smoke (×1) the keys still apply, without
/// either warning.
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn thick_smoke_keeps_the_passes_its_rules_were_fitted_to() {
    let dir = common::scratch("ms_thick_fitted");
    let knobs = [
        "lighting.lattice_ms=0",
        "lighting.near_shadow_ms=true",
        "lighting.lights_ms=\"voxels\"",
        "lighting.l_min_ms=2",
    ];
    let run = |density: f32, o: &[&str]| {
        let scene = common::example_view_scene(&dir, &common::bundled_frame(), [12, 8], density, "[render]\nspp = 1\n");
        let out = dir.join("out.exr");
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"));
        cmd.arg("render").arg(&scene).arg("-o").arg(&out).args(["--set", "volume.albedo=[0.8, 0.8, 0.8]"]);
        o.iter().for_each(|s| {
            cmd.args(["--set", s]);
        });
        let done = cmd.output().unwrap();
        assert!(done.status.success(), "{}", common::stderr(&done));
        (common::read_exr_rgb(&out).2, common::stderr(&done))
    };
    let (defaults, quiet) = run(64.0, &[]);
    let (knobbed, warned) = run(64.0, &knobs);
    assert!(!quiet.contains("were fitted to"), "{quiet}");
    assert!(
        warned.contains("explosion.0016.vdb")
            && warned.contains("lighting.lattice_ms = 0")
            && warned.contains("lighting.near_shadow_ms = true")
            && warned.contains("lighting.lights_ms = \"voxels\"")
            && warned.contains("lighting.l_min_ms = 2"),
        "{warned}"
    );
    assert!(defaults == knobbed, "thick smoke's passes followed the knobs");
    let (_, coarse) = run(64.0, &["lighting.l_min=1"]);
    assert!(coarse.contains("lighting.l_min = 1 raises the first level to 1"), "{coarse}");
    let (thin_defaults, _) = run(1.0, &[]);
    let (thin_knobbed, thin_log) = run(1.0, &[knobs[0], "lighting.l_min=1"]);
    assert!(!thin_log.contains("were fitted to") && !thin_log.contains("raises the first level"), "{thin_log}");
    assert!(thin_defaults != thin_knobbed, "lattice_ms 0 changed nothing in thin smoke");
}

/// Collects a render's warnings.
struct Warnings(std::sync::Mutex<Vec<String>>);

impl pyrolight::render::Observer for Warnings {
    fn progress(&self, _: &str, _: usize, _: usize) {}
    fn warning(&self, message: &str) {
        self.0.lock().unwrap().push(message.to_string());
    }
}

/// `lighting.l_min_ms` at the level the smoke spans is lowered a level with a warning naming
/// the key, as above it: at that level a few vertices each stand for a cell half as wide as
/// the smoke, lit as their own voxel is, and the passes blew up (mantaflow64 frame 12 at
/// density ×4, albedo 0.8, 64×48: the multiple-scattering AOV's mean 57× the defaults'). At
/// every level the passes accept, the AOV's mean stays within 1.5× the defaults'.
#[test]
fn l_min_ms_at_the_level_the_smoke_spans_is_lowered_and_no_pass_gains_light() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("ms_l_min_ms_spanned");
    let cache = data.join("mantaflow64/explosion.0012.vdb");
    let path = common::example_view_scene(&dir, &cache, [64, 48], 4.0, "[render]\nspp = 1\n");
    let scene = |o: &[String]| SceneFile::load(&path, o).unwrap();
    let smoke_level = {
        let s = scene(&[]);
        let inputs = pyrolight::render::FrameInputs::load(&s).unwrap();
        let medium = inputs.medium();
        let (lo, hi) = medium.density().unwrap().world_bounds().unwrap();
        pyrolight::lgh::LightHierarchy::level_spanning((hi - lo).max_element(), medium.voxel_size())
    };
    let render = |o: &[String]| {
        let warnings = Warnings(Default::default());
        let image = pyrolight::render::render_frame(&scene(o), &warnings).unwrap().image;
        (mean_lum(&image.multiple_scattering), warnings.0.into_inner().unwrap())
    };
    let (defaults, quiet) = render(&[]);
    assert!(defaults > 0.0 && quiet.is_empty(), "{quiet:?}");
    for level in 2..=smoke_level + 1 {
        let (mean, warnings) = render(&[format!("lighting.l_min_ms={level}")]);
        eprintln!("l_min_ms {level} (the smoke spans {smoke_level}): {:.3}× the defaults' mean", mean / defaults);
        assert!(mean <= 1.5 * defaults, "l_min_ms {level}: {mean} against {defaults}");
        let named = warnings.iter().any(|w| w.contains(&format!("lighting.l_min_ms {level} is at or above")));
        assert_eq!(named, level >= smoke_level, "l_min_ms {level}: {warnings:?}");
    }
}
