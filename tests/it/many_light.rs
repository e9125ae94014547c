//! Many-light Monte Carlo (`render.method = "manylight"`): bit-identical for any
//! thread count, another seed another image, the emission part bit-identical to the other
//! methods', albedo 0 the emission-only image, and convergence to the `reference` method within
//! the Monte Carlo error measured from two seeds.

use crate::common;

use std::path::Path;

use pyrolight::render::FrameImage;
use pyrolight::scene::SceneFile;

fn render(scene: &SceneFile, threads: usize) -> FrameImage {
    common::render_on(scene, threads).image
}

fn load(path: &Path, o: &[&str]) -> SceneFile {
    SceneFile::load(path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap()
}

fn bits(planes: &[&Vec<[f32; 3]>]) -> Vec<u32> {
    planes.iter().flat_map(|p| p.iter().flat_map(|c| c.map(f32::to_bits))).collect()
}

fn all_bits(im: &FrameImage) -> Vec<u32> {
    let mut b = bits(&[&im.emission, &im.scattering, &im.multiple_scattering]);
    b.extend(im.beauty.iter().flat_map(|p| p.map(f32::to_bits)));
    b.extend(im.depth.iter().map(|d| d.to_bits()));
    b
}

#[test]
fn manylight_is_bit_identical_on_one_and_two_threads_and_seeded() {
    let dir = common::scratch("manylight_determinism");
    let path = common::small_scene(&dir, "");
    // Small: the per-sample reference below queries every light at every march sample.
    let o = ["render.method=manylight", "volume.g=0.3", "render.spp=2", "camera.resolution=[16, 12]"];
    let scene = load(&path, &o);
    let (a, b) = (render(&scene, 1), render(&scene, 2));
    assert_eq!(all_bits(&a), all_bits(&b));
    assert!(a.scattering.iter().any(|p| p[0] > 0.0), "no scattering");
    assert!(a.multiple_scattering.iter().all(|p| *p == [0.0; 3]));
    let c = render(&load(&path, &[o[0], o[1], o[2], o[3], "render.seed=7"]), 2);
    assert_ne!(bits(&[&a.scattering]), bits(&[&c.scattering]));
    // The camera march is the other methods': with the same seed, emission, alpha and Z are
    // the `reference` method's bit for bit (only the scattering is estimated differently).
    let r = render(&load(&path, &["render.method=reference", "lighting.placement=sample", o[1], o[2], o[3]]), 2);
    assert_eq!(bits(&[&a.emission]), bits(&[&r.emission]));
    assert_eq!(
        a.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
        r.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
    );
    assert!(a.beauty.iter().zip(&r.beauty).all(|(p, q)| p[3].to_bits() == q[3].to_bits()), "alpha differs");
}

#[test]
fn albedo_zero_is_the_emission_only_image() {
    let dir = common::scratch("manylight_albedo0");
    let path = common::small_scene(&dir, "");
    let ml = render(&load(&path, &["render.method=manylight", "volume.albedo=[0.0, 0.0, 0.0]"]), 2);
    let emission_only = render(&load(&path, &["render.method=lgh", "lighting.scattering=false"]), 2);
    assert_eq!(all_bits(&ml), all_bits(&emission_only));
    assert!(ml.emission.iter().any(|p| p[0] > 0.0));
    assert!(ml.scattering.iter().all(|p| *p == [0.0; 3]));
}

/// Against the `reference` method (every emissive voxel a light, exact shadows, its default
/// per-voxel cache) on the small explosion at 32×24, forward scattering g = 0.3. Both are
/// rendered with two seeds; each pair's difference measures its Monte Carlo noise (the
/// reference's comes from the pixel jitter alone), and the averaged many-light image must lie
/// from the averaged reference within 1.3× the noise of the two averages combined,
/// sqrt((σ_ml² + σ_ref²)/2). Measured (2 threads): reference 2×64 spp noise 0.0362 (49 s for
/// both), many-light 2×256 spp noise 0.1831 (luminance relative RMSE of one image; 5 s for
/// both), averages 0.1357 apart against 0.1320 expected (1.03×), mean luminance ratio 0.9960.
#[test]
fn manylight_converges_to_the_reference() {
    let dir = common::scratch("manylight_vs_reference");
    let path = common::small_scene(&dir, "");
    let size = "camera.resolution=[32, 24]";
    let g = "volume.g=0.3";
    let t = std::time::Instant::now();
    let rf = |seed: &str| render(&load(&path, &[size, g, "render.method=reference", "render.spp=64", seed]), 2);
    let (ra, rb) = (rf("render.seed=1"), rf("render.seed=2"));
    let t_ref = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let ml = |seed: &str| render(&load(&path, &[size, g, "render.method=manylight", "render.spp=256", seed]), 2);
    let (ma, mb) = (ml("render.seed=1"), ml("render.seed=2"));
    let t_ml = t.elapsed().as_secs_f64();
    let common::SeedPairs { metrics: m, noise_test: noise_ml, noise_reference: noise_ref, expected } =
        common::compare_seed_pairs((&ma, &mb), (&ra, &rb));
    let share = |im: &FrameImage| {
        im.scattering.iter().map(|p| pyrolight::eval::luminance(*p)).sum::<f64>()
            / im.rgb().iter().map(|p| pyrolight::eval::luminance(*p)).sum::<f64>()
    };
    eprintln!(
        "reference 2×64 spp {t_ref:.1} s, noise {noise_ref:.4}; manylight 2×256 spp {t_ml:.1} s, noise {noise_ml:.4}; \
         averages: luminance relative RMSE {:.4} against {expected:.4} expected from noise ({:.2}×), mean ratio {:.4}; \
         scattering share {:.3}",
        m.rel_rmse_lum,
        m.rel_rmse_lum / expected,
        m.mean_lum_ratio,
        share(&ra)
    );
    assert!(share(&ra) > 0.2, "single scattering must matter here");
    assert!(m.rel_rmse_lum < 1.3 * expected, "{m:?} against {expected} from noise");
    assert!((m.mean_lum_ratio - 1.0).abs() < 3.0 * expected / (768f64).sqrt() + 0.005, "{m:?}");
}
