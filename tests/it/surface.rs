//! `[[surface]]`: a ground plane under the fire, lit by the hierarchy through the
//! smoke, against its brute-force twin (`render.method = "reference"`: every voxel light with
//! exact shadows at the surface points) on the plane's pixels; its AOVs (the shadow catcher is
//! shadowed over unshadowed light); the march stopping at the plane; bad surfaces refused.

use crate::common;

use glam::Vec3;
use pyrolight::eval::luminance;
use pyrolight::render::{FrameImage, SurfacePlanes};
use pyrolight::scene::SceneFile;

/// The small explosion (centre (2, 2, 1.5), radius 0.5) over a ground at z = 0.9 seen from
/// above and in front, scattering off (the surface's light is the fire's).
fn ground_scene(name: &str) -> SceneFile {
    let dir = common::scratch(name);
    let scene = common::small_scene(
        &dir,
        "\n[[surface]]\nposition = [2.0, 2.0, 0.9]\nnormal = [0.0, 0.0, 1.0]\nalbedo = [0.6, 0.6, 0.6]\n",
    );
    let text = std::fs::read_to_string(&scene).unwrap().replace(
        "position = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0",
        "position = [2.0, -1.2, 2.2]\nlook_at = [2.0, 2.0, 1.2]\nfov = 50.0",
    );
    std::fs::write(&scene, text).unwrap();
    SceneFile::load(&scene, &["lighting.scattering=false".into(), "render.spp=4".into()]).unwrap()
}

fn planes(image: &FrameImage) -> &SurfacePlanes {
    image.surfaces.as_ref().expect("surface AOVs")
}

/// The shadow catcher's error weighted by the light it scales: Σ E·|c − c_ref| / Σ E·c_ref with
/// E the reference's unshadowed irradiance (luminance), over the pixels where `mask` — where
/// the fire's light is weak (a far ground) a catcher's error scales nothing.
fn weighted_catcher_error(test: &SurfacePlanes, reference: &SurfacePlanes, mask: &[bool]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..mask.len()).filter(|&i| mask[i]) {
        let (c, c_ref) = (test.shadow_catcher[i][0] as f64, reference.shadow_catcher[i][0] as f64);
        let e = luminance(reference.fire_light[i]) / c_ref.max(1e-9);
        num += e * (c - c_ref).abs();
        den += e * c_ref;
    }
    num / den
}

/// Luminance relative RMSE of `test` against `reference` over the pixels where `mask`.
fn masked_rel_rmse(test: &[[f32; 3]], reference: &[[f32; 3]], mask: &[bool]) -> f64 {
    let pairs: Vec<(f64, f64)> = test
        .iter()
        .zip(reference)
        .zip(mask)
        .filter(|(_, &m)| m)
        .map(|((t, r), _)| (luminance(*t), luminance(*r)))
        .collect();
    let mean = pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len() as f64;
    (pairs.iter().map(|(t, r)| (t - r).powi(2)).sum::<f64>() / pairs.len() as f64).sqrt() / mean
}

/// A surface scene rendered by LGH and by its twin (`reference`), compared on the plane's pixels
/// (those that see it lit in both).
struct TwinComparison {
    pixels: usize,
    /// Luminance relative RMSE of `fire_light` and of the beauty.
    fire_light: f64,
    beauty: f64,
    /// The shadow catcher's error weighted by the light it scales, and per pixel.
    catcher: f64,
    plain_catcher: f64,
    /// Σ fire_light (luminance), LGH over the twin.
    ratio: f64,
}

fn against_twin(lgh: SceneFile) -> TwinComparison {
    let mut reference = lgh.clone();
    reference.render.method = pyrolight::scene::Method::Reference;
    let (lgh, reference) = (common::render_on(&lgh, 2).image, common::render_on(&reference, 2).image);
    let (l, r) = (planes(&lgh), planes(&reference));
    let mask: Vec<bool> =
        r.fire_light.iter().zip(&l.fire_light).map(|(a, b)| luminance(*a) > 0.0 && luminance(*b) > 0.0).collect();
    let sum = |p: &[[f32; 3]]| p.iter().zip(&mask).filter(|(_, &m)| m).map(|(v, _)| luminance(*v)).sum::<f64>();
    TwinComparison {
        pixels: mask.iter().filter(|&&m| m).count(),
        fire_light: masked_rel_rmse(&l.fire_light, &r.fire_light, &mask),
        beauty: masked_rel_rmse(&lgh.rgb(), &reference.rgb(), &mask),
        catcher: weighted_catcher_error(l, r, &mask),
        plain_catcher: masked_rel_rmse(&l.shadow_catcher, &r.shadow_catcher, &mask),
        ratio: sum(&l.fire_light) / sum(&r.fire_light),
    }
}

/// The small ball's ground sits 0.1 below its smoke, in the fine levels' near field: measured
/// fire_light 3.1%, beauty 0.68%, weighted shadow catcher 1.7%.
const FIRE_LIGHT_BOUND_BALL: f64 = 0.05;

#[test]
fn the_ground_is_lit_as_its_twin_lights_it() {
    let scene = ground_scene("surface_twin");
    let all = scene.camera.resolution[0] as usize * scene.camera.resolution[1] as usize;
    let TwinComparison { pixels, fire_light, beauty, catcher, .. } = against_twin(scene);
    assert!(pixels > all / 4, "the ground fills the lower image ({pixels} pixels)");
    eprintln!(
        "plane pixels {pixels}: fire_light {fire_light:.4}, beauty {beauty:.4}, shadow catcher (weighted) {catcher:.4}"
    );
    assert!(fire_light < FIRE_LIGHT_BOUND_BALL && beauty < 0.02, "fire_light {fire_light}, beauty {beauty}");
    assert!(catcher < FIRE_LIGHT_BOUND_BALL, "shadow catcher {catcher}");
}

#[test]
fn the_surface_aovs_and_the_march_agree() {
    let scene = ground_scene("surface_aovs");
    let image = common::render_on(&scene, 2).image;
    let p = planes(&image);
    let albedo = 0.6f32;
    let (mut seen, mut shadowed) = (0, 0);
    for i in 0..image.beauty.len() {
        let (s, e, c) = (Vec3::from(p.surface[i]), Vec3::from(p.fire_light[i]), Vec3::from(p.shadow_catcher[i]));
        // surface = ρ/π · E (Lambertian), exactly, sample by sample, so in the mean too.
        assert!((s - e * albedo / std::f32::consts::PI).abs().max_element() <= 1e-5 * e.max_element().max(1e-3));
        assert!(c.min_element() >= 0.0 && c.max_element() <= 1.0, "{c}");
        if e.max_element() > 0.0 {
            seen += 1;
            // Where the smoke is not in front, beauty = the surface's radiance (alpha 0).
            if image.beauty[i][3] == 0.0 {
                let b = Vec3::new(image.beauty[i][0], image.beauty[i][1], image.beauty[i][2]);
                assert!((b - s).abs().max_element() <= 1e-5 * s.max_element().max(1e-6), "{b} vs {s}");
            }
            if c.x < 0.9 {
                shadowed += 1;
            }
        } else {
            assert_eq!(c, Vec3::ONE, "no light, no shadow");
        }
    }
    assert!(seen > 0 && shadowed > 0, "the ground is seen ({seen}) and the smoke shadows some of it ({shadowed})");
    // Without the surface, the same pixels see the background: the march is unchanged above it.
    let mut bare = scene.clone();
    bare.surface.clear();
    let bare = common::render_on(&bare, 2).image;
    assert!(bare.surfaces.is_none());
    for i in 0..image.beauty.len() {
        if p.fire_light[i] == [0.0; 3] && p.surface[i] == [0.0; 3] {
            assert_eq!(image.beauty[i], bare.beauty[i], "pixel {i} sees no surface: unchanged");
        }
    }
}

#[test]
fn bad_surfaces_are_refused_naming_the_key() {
    let dir = common::scratch("surface_bad");
    for (extra, key) in [
        ("[[surface]]\nposition = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 0.0]\n", "surface[0].normal"),
        (
            "[[surface]]\nposition = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nalbedo = [2.0, 0.5, 0.5]\n",
            "surface[0].albedo",
        ),
        ("[[surface]]\nposition = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nsize = [1.0, -1.0]\n", "surface[0].size"),
        ("[[surface]]\nnormal = [0.0, 0.0, 1.0]\n", "position"),
    ] {
        let scene = common::small_scene(&dir, extra);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight")).arg("render").arg(&scene).output().unwrap();
        assert_eq!(o.status.code(), Some(4), "{extra}: {}", common::stderr(&o));
        assert!(common::stderr(&o).contains(key), "{extra}: {}", common::stderr(&o));
        assert!(!dir.join("out/small.exr").exists(), "nothing written");
    }
}

/// mantaflow128 frame 16 (the bundled frame) over a ground at z = 0.3, just under its smoke,
/// from the example's camera, scattering off.
fn bundled_ground(name: &str) -> SceneFile {
    let dir = common::scratch(name);
    let scene = common::example_view_scene(
        &dir,
        &common::bundled_frame(),
        [64, 48],
        8.0,
        "[render]\nspp = 4\n\n[[surface]]\nposition = [2.0, 2.0, 0.3]\nnormal = [0.0, 0.0, 1.0]\n",
    );
    SceneFile::load(&scene, &["lighting.scattering=false".into()]).unwrap()
}

#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn a_ground_under_a_real_frame_is_lit_as_its_twin_lights_it() {
    let TwinComparison { pixels, fire_light, beauty, catcher, plain_catcher, ratio } =
        against_twin(bundled_ground("surface_real_twin"));
    eprintln!(
        "real frame, plane pixels {pixels}: fire_light {fire_light:.4} (mean ratio {ratio:.4}), beauty {beauty:.4}, \
         shadow catcher weighted {catcher:.4}, per pixel {plain_catcher:.4}"
    );
    // Measured at the defaults (surface_alpha 4, surface_near_shadow 2, stride 4): fire_light
    // 1.86%, beauty 0.26%; the catcher per pixel 20%, from the far ground where the coarse
    // levels' filtered shadows leak (0.6 against 0.45) and the light is under 1% of the peak.
    assert!(fire_light < 0.02 && beauty < 0.01, "fire_light {fire_light}, beauty {beauty}");
    assert!((ratio - 1.0).abs() < 0.01, "mean ratio {ratio}");
    assert!(catcher < 0.03, "weighted shadow catcher {catcher}");
}

#[test]
fn the_exr_carries_the_surface_aovs_and_the_camera() {
    let dir = common::scratch("surface_exr");
    let scene = common::small_scene(&dir, "\n[[surface]]\nposition = [2.0, 2.0, 0.9]\nnormal = [0.0, 0.0, 1.0]\n");
    common::render_quietly(&scene);
    let meta = exr::meta::MetaData::read_from_file(dir.join("out/small.exr"), false).unwrap();
    let header = &meta.headers[0];
    let names: Vec<String> = header.channels.list.iter().map(|c| c.name.to_string()).collect();
    for c in ["surface.R", "fire_light.G", "shadow_catcher.B", "R", "A"] {
        assert!(names.iter().any(|n| n == c), "{c} in {names:?}");
    }
    // worldToCamera (Imath row vectors): the camera's position goes to the origin and the
    // point it looks at to +Z (OpenEXR's camera space); worldToNDC puts it at (½, ½).
    let m = |a: [f32; 16]| glam::Mat4::from_cols_array(&a);
    let to_camera = m(header.own_attributes.world_to_camera.expect("worldToCamera"));
    let to_ndc = m(header.own_attributes.world_to_normalized_device.expect("worldToNDC"));
    let (eye, target) = (Vec3::new(2.0, -1.0, 1.5), Vec3::new(2.0, 2.0, 1.5));
    assert!(to_camera.project_point3(eye).length() < 1e-5);
    let t = to_camera.project_point3(target);
    assert!(t.x.abs() < 1e-5 && t.y.abs() < 1e-5 && (t.z - 3.0).abs() < 1e-4, "{t}");
    let ndc = to_ndc.project_point3(target);
    assert!((ndc.x - 0.5).abs() < 1e-5 && (ndc.y - 0.5).abs() < 1e-5, "{ndc}");
}
