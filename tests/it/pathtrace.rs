//! The path tracer: bit-identical for any thread count; one scattering order
//! converges to the `reference` method; a uniform emissive cube against an independent random
//! walk per scattering order; albedo 0 bounces add nothing.

use crate::common;

use std::path::Path;

use pyrolight::eval::luminance;
use pyrolight::render::FrameImage;
use pyrolight::scene::SceneFile;
use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};

fn render(scene: &SceneFile, threads: usize) -> FrameImage {
    common::render_on(scene, threads).image
}

fn load(path: &Path, o: &[&str]) -> SceneFile {
    SceneFile::load(path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

fn bits(im: &FrameImage) -> Vec<u32> {
    im.beauty
        .iter()
        .flat_map(|p| p.map(f32::to_bits))
        .chain(
            im.emission.iter().chain(&im.scattering).chain(&im.multiple_scattering).flat_map(|p| p.map(f32::to_bits)),
        )
        .chain(im.depth.iter().map(|d| d.to_bits()))
        .collect()
}

fn mean_lum(px: &[[f32; 3]]) -> f64 {
    px.iter().map(|p| luminance(*p)).sum::<f64>() / px.len() as f64
}

#[test]
fn pathtrace_is_bit_identical_on_one_and_two_threads() {
    let dir = common::scratch("pathtrace_determinism");
    let path = common::small_scene(&dir, "");
    let scene = load(&path, &["render.method=pathtrace", "volume.g=0.3", "render.spp=2"]);
    let (a, b) = (render(&scene, 1), render(&scene, 2));
    assert_eq!(bits(&a), bits(&b));
    for (name, plane) in
        [("emission", &a.emission), ("scattering", &a.scattering), ("multiple", &a.multiple_scattering)]
    {
        assert!(plane.iter().any(|p| p[0] > 0.0), "{name} is empty");
    }
    // Another seed gives another image.
    let c = render(&load(&path, &["render.method=pathtrace", "volume.g=0.3", "render.spp=2", "render.seed=7"]), 2);
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn albedo_zero_bounces_add_nothing() {
    let dir = common::scratch("pathtrace_albedo0");
    let path = common::small_scene(&dir, "");
    let base = ["render.method=pathtrace", "volume.albedo=[0.0, 0.0, 0.0]", "render.spp=2"];
    let with = |o: &str| render(&load(&path, &[base[0], base[1], base[2], o]), 2);
    let emission_only = with("lighting.scattering=false");
    for bounces in ["render.max_bounces=0", "render.max_bounces=8"] {
        let im = with(bounces);
        assert_eq!(bits(&im), bits(&emission_only), "{bounces}");
    }
    assert!(emission_only.emission.iter().any(|p| p[0] > 0.0));
    assert!(emission_only.scattering.iter().chain(&emission_only.multiple_scattering).all(|p| *p == [0.0; 3]));
}

/// One scattering order (`max_bounces = 0`) against the `reference` method (every emissive
/// voxel a light, exact shadows, the per-voxel cache) on the small explosion at 32×24. The
/// emission is Le(3000 K) × flame, linear in the trilinear flame, so that the voxels-as-lights
/// model carries the same total emission as the continuous field the tracer sees. Both
/// methods are rendered with two seeds: the difference of each pair measures its Monte Carlo
/// error (at one voxel per pixel the reference's pixel jitter is noisy too), and the average
/// path-traced image must lie from the averaged reference within the error of the two
/// averages combined, sqrt((σ_pt² + σ_ref²)/2), plus headroom.
#[test]
fn one_order_converges_to_the_reference() {
    let dir = common::scratch("pathtrace_vs_reference");
    let path = common::small_scene(
        &dir,
        "[volume.emission]\nkelvin = { mode = \"linear\", grid = \"flame\", scale = 0.0, offset = 3000.0 }\n\
         intensity_grid = \"flame\"\n",
    );
    let size = "camera.resolution=[32, 24]";
    let t = std::time::Instant::now();
    let rf = |seed: &str| render(&load(&path, &[size, "render.method=reference", "render.spp=256", seed]), 2);
    let (ra, rb) = (rf("render.seed=1"), rf("render.seed=2"));
    let t_ref = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let pt = |seed: &str| {
        render(&load(&path, &[size, "render.method=pathtrace", "render.max_bounces=0", "render.spp=2048", seed]), 2)
    };
    let (pa, pb) = (pt("render.seed=1"), pt("render.seed=2"));
    let t_pt = t.elapsed().as_secs_f64();
    let common::SeedPairs { metrics: m, noise_test: noise_pt, noise_reference: noise_ref, expected } =
        common::compare_seed_pairs((&pa, &pb), (&ra, &rb));
    eprintln!(
        "reference 2×256 spp {t_ref:.1} s, noise {noise_ref:.4}; pathtrace 2×2048 spp {t_pt:.1} s, noise {noise_pt:.4}; \
         averages: luminance relative RMSE {:.4} against {expected:.4} expected from noise ({:.2}×), mean ratio {:.4}; \
         scattering share {:.3}",
        m.rel_rmse_lum,
        m.rel_rmse_lum / expected,
        m.mean_lum_ratio,
        mean_lum(&ra.scattering) / mean_lum(&ra.rgb())
    );
    assert!(pa.multiple_scattering.iter().all(|p| *p == [0.0; 3]));
    assert!(mean_lum(&pa.scattering) > 0.2 * mean_lum(&pa.rgb()), "single scattering must matter here");
    assert!(m.rel_rmse_lum < 1.3 * expected, "{m:?} against {expected} from noise");
    assert!((m.mean_lum_ratio - 1.0).abs() < 3.0 * expected / (768f64).sqrt() + 0.01, "{m:?}");
}

/// Independent random walk in a homogeneous cube [0, 1]³ (σt `sigma`, albedo `albedo`,
/// emission luminance `e`): the radiance leaving the centre of the face y = 0 toward −y, per
/// scattering order 0…orders−1. Each segment's emission is integrated in closed form,
/// E·(1 − e^(−σ·s))/σ over the distance s to the boundary, and the next collision is forced
/// inside (weight × (1 − e^(−σ·s))·albedo): another estimator than delta tracking.
fn cube_walk(sigma: f64, albedo: f64, e: f64, orders: usize, paths: usize) -> Vec<f64> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut sums = vec![0.0; orders];
    for _ in 0..paths {
        let (mut x, mut d, mut w) = ([0.5, 0.0, 0.5], [0.0, 1.0, 0.0], 1.0);
        for sum in sums.iter_mut() {
            let s = (0..3)
                .map(|k| {
                    if d[k] > 0.0 {
                        (1.0 - x[k]) / d[k]
                    } else if d[k] < 0.0 {
                        -x[k] / d[k]
                    } else {
                        f64::INFINITY
                    }
                })
                .fold(f64::INFINITY, f64::min);
            let absorbed = 1.0 - (-sigma * s).exp();
            *sum += w * e * absorbed / sigma;
            let t = -(1.0 - rnd() * absorbed).ln() / sigma;
            for k in 0..3 {
                x[k] += d[k] * t;
            }
            w *= absorbed * albedo;
            let z = 2.0 * rnd() - 1.0;
            let phi = 2.0 * std::f64::consts::PI * rnd();
            let r = (1.0 - z * z).sqrt();
            d = [r * phi.cos(), r * phi.sin(), z];
        }
    }
    sums.iter().map(|s| s / paths as f64).collect()
}

/// A 1 m cube of density 4, albedo 0.8, 3000 K (Cycles' blackbody, emission Le inside), seen
/// face-on: the path tracer's centre radiance with 1, 2 and 9 scattering orders against the
/// independent walk, whose own values are checked against the Monte Carlo values of
/// cycles-notes.md §1; the bound is three standard errors of the nine pixels' mean (measured
/// 0.1–0.2%) plus 0.3% for the one-voxel trilinear ramp at the faces.
#[test]
fn uniform_cube_matches_an_independent_walk_per_order() {
    let dir = common::scratch("pathtrace_cube");
    let n = 32;
    let h = 1.0 / n as f64;
    let mut density = Vec::new();
    let mut heat = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                density.push(([i, j, k], 4.0f32));
                heat.push(([i, j, k], 1.0f32));
            }
        }
    }
    let cube = dir.join("cube.vdb");
    write_fixture(
        &CacheFile::new(&cube),
        &[
            FixtureGrid { name: "density".into(), voxel_size: h, voxels: density, ..Default::default() },
            FixtureGrid { name: "temperature".into(), voxel_size: h, voxels: heat, ..Default::default() },
        ],
    )
    .unwrap();
    // Voxel centres at the integer indices: the cube's trilinear density spans [−h, 1] with
    // ramps of one voxel whose optical depth totals that of [−h/2, 1 − h/2].
    let c = (n as f64 - 1.0) * h / 2.0;
    let path = dir.join("cube.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nposition = [{c}, -3.0, {c}]\nlook_at = [{c}, {c}, {c}]\nfov = 0.5\nresolution = [3, 3]\n\n\
             [volume]\npath = \"cube.vdb\"\nvoxel_centers = \"index\"\ndensity_scale = 1.0\nalbedo = [0.8, 0.8, 0.8]\n\n\
             [volume.emission]\nkelvin = {{ mode = \"linear\", grid = \"temperature\", scale = 0.0, offset = 3000.0 }}\n\
             intensity_grid = \"temperature\"\n\n[render]\nmethod = \"pathtrace\"\nspp = 16384\n"
        ),
    )
    .unwrap();
    let e = {
        let rgb = pyrolight::emission::Blackbody::new(
            pyrolight::emission::BlackbodyMode::Cycles,
            pyrolight::emission::ColorSpace::Rec709,
        )
        .radiance(3000.0);
        luminance(rgb.to_array())
    };
    let walk = cube_walk(4.0, 0.8, e, 10, 400_000);
    let upto = |k: usize| walk[..k].iter().sum::<f64>();
    eprintln!(
        "walk per order {walk:.4?}; orders 0, ≤1, ≤2, ≤8, ≤9: {:.4} {:.4} {:.4} {:.4} {:.4}",
        upto(1),
        upto(2),
        upto(3),
        upto(9),
        upto(10)
    );
    // cycles-notes.md §1 (an independent Monte Carlo there): 0.358 emission, 0.584 one order,
    // 0.729 two. Its "0.956 for nine" is emission + eight orders (0.9558 here); nine orders
    // give 0.961, which Cycles' bounces 8 (0.955) matches with the −0.7% all its values show.
    for (k, v) in [(1, 0.358), (2, 0.584), (3, 0.729), (9, 0.956)] {
        assert!((upto(k) / v - 1.0).abs() < 0.01, "orders < {k}: {} vs {v}", upto(k));
    }
    // max_bounces N: scattering orders 1…N + 1 besides the emission (walk terms 0…N + 1).
    for (bounces, orders) in [(0u32, 2usize), (1, 3), (8, 10)] {
        let t = std::time::Instant::now();
        let im = render(&load(&path, &[&format!("render.max_bounces={bounces}")]), 2);
        let got = mean_lum(&im.rgb());
        // The nine pixels see the same centre (3 cm of a 1 m face): their spread gives the
        // standard error of their mean.
        let var = im.rgb().iter().map(|p| (luminance(*p) - got).powi(2)).sum::<f64>() / 8.0;
        let se = (var / 9.0).sqrt() / got;
        let split = [mean_lum(&im.emission), mean_lum(&im.scattering), mean_lum(&im.multiple_scattering)];
        let expect = upto(orders);
        let rel = got / expect - 1.0;
        eprintln!(
            "max_bounces {bounces}: {got:.4} vs {expect:.4} ({rel:+.4}); emission {:.4} (walk {:.4}), single {:.4} \
             (walk {:.4}), multiple {:.4} (walk {:.4}); standard error {se:.4}; {:.2} s",
            split[0],
            walk[0],
            split[1],
            walk[1],
            split[2],
            upto(orders) - walk[0] - walk[1],
            t.elapsed().as_secs_f64()
        );
        assert!(rel.abs() < 3.0 * se + 0.003, "max_bounces {bounces}: {got} vs {expect} (standard error {se})");
        // Each AOV holds its orders: emission, single, the rest.
        assert!((split[0] / walk[0] - 1.0).abs() < 0.01 && (split[1] / walk[1] - 1.0).abs() < 0.02, "{split:?}");
        assert_eq!(split[2] == 0.0, bounces == 0);
    }
}
