//! The illumination stage's levers: each against the `reference` method on a real
//! frame, with the error measured when the lever was chosen (headroom stated); the coarse
//! lattices and merged dim lights bit-identical for any thread count; merged levels keep
//! their totals.

use crate::common;

use glam::DVec3;
use pyrolight::eval::ImageMetrics;
use pyrolight::lgh::LightHierarchy;
use pyrolight::lights::emissive_lights;
use pyrolight::render::FrameImage;
use pyrolight::scene::SceneFile;

fn render(scene: &SceneFile, threads: usize) -> FrameImage {
    common::render_on(scene, threads).image
}

/// res-64 frame 12, dense look, 64×48: every lever's luminance relative RMSE (metrics.md)
/// against the `reference` method with the same placement (the per-voxel cache).
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn every_lever_stays_close_to_the_reference_on_a_real_frame() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("levers_vs_reference");
    let cache = data.join("mantaflow64/explosion.0012.vdb");
    let path =
        common::example_view_scene(&dir, &cache, [64, 48], 8.0, "[lighting]\nbounces = 0\n\n[render]\nspp = 2\n");
    let load = |o: &[&str]| SceneFile::load(&path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let reference = render(&load(&["render.method=reference"]), 2);
    // (lever, overrides, bound). Measured (luminance relative RMSE, metrics.md): every level
    // at every voxel 1.14%, lattice 0.5 1.15%, lattice 1 1.10%, no maps 1.10%, merged dim
    // lights (0.2) 1.09%, defaults 1.10% (with the near field attenuated in the cell and the
    // near shadow's bins marched along their lights' direction: lattice 0.5 1.07%, lattice 1
    // and the defaults 0.74%, with shadow maps 0.63%); bounds 1.5% (≈ 35% headroom: small changes of
    // the method may move these by a few tenths of a point, a broken lever by far more).
    let levers: [(&str, &[&str], f64); 6] = [
        ("every level at every voxel", &["lighting.lattice=0", "lighting.shadows.map_from_level=3"], 0.015),
        ("lattice 0.5", &["lighting.lattice=0.5"], 0.015),
        ("lattice 1", &["lighting.lattice=1"], 0.015),
        ("lattice 1 with shadow maps", &["lighting.shadows.map_from_level=3"], 0.015),
        ("merged dim lights", &["lighting.merge_dim=0.2"], 0.015),
        ("defaults", &[], 0.015),
    ];
    for (name, o, bound) in levers {
        let m = ImageMetrics::of(&render(&load(o), 2), &reference);
        eprintln!("{name}: luminance relative RMSE {:.4}, mean ratio {:.4}", m.rel_rmse_lum, m.mean_lum_ratio);
        assert!(m.rel_rmse_lum < bound, "{name}: {m:?}");
    }
}

/// `lighting.levels` on the res-256 frame 16 (dense look): its 7 levels are capped at 6, so the
/// lighting starts at level 1 on its lattice. The cached fluence against the exact twin at every
/// 4096th voxel (every sixteenth per axis, 73 voxels; the twin takes ~70 s on 2 threads):
/// measured 2.47% (defaults) against 2.29% from level 0 (2.42% and 2.26% at every 216th voxel,
/// `benches/illumination.rs`); bound: within 0.5 points of level 0's error and under 3.5%.
/// The res-64 and res-128 frames keep level 0 (their hierarchies have ≤ 6 levels), so their
/// images are the defaults' before `levels` existed.
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn capped_levels_light_a_fine_simulation_as_the_default_resolution_does() {
    use common::voxel_fluence::{cache_fluence, load, lum_rel_rmse, subsample, twin_fluence};
    let Some(data) = common::shared_data() else { return };
    let cache = data.join("mantaflow256/explosion.0016.vdb");
    let dir = common::scratch("levels_res256");
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[volume]\npath = \"{}\"\ndensity_scale = 8.0\nalbedo = [0.8, 0.8, 0.8]\n\n[lighting]\nbounces = 0\n",
            cache.display()
        ),
    )
    .unwrap();
    let load_scene = |o: &[&str]| SceneFile::load(&path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let defaults = load_scene(&[]);
    let grids = load(&defaults, &cache);
    let points = subsample(grids.density().unwrap(), 16);
    let t = std::time::Instant::now();
    let exact = twin_fluence(&defaults, &grids, &points);
    eprintln!("exact twin at {} voxels: {:.1} s", points.len(), t.elapsed().as_secs_f64());
    let e_defaults = lum_rel_rmse(&cache_fluence(&defaults, &grids, &points), &exact);
    let e_level0 = lum_rel_rmse(&cache_fluence(&load_scene(&["lighting.levels=7"]), &grids, &points), &exact);
    eprintln!("defaults (from level 1) {e_defaults:.4}, from level 0 {e_level0:.4}");
    assert!(e_defaults < e_level0 + 0.005 && e_defaults < 0.035, "{e_defaults} vs {e_level0}");
    assert!(e_defaults != e_level0, "the cap changed the plan");
}

/// `lighting.coarse_cache`: a first level ℓ ≥ 2 that `levels` raised caches the lighting, single
/// and multiple scattering, on the density filtered to ℓ (1/8^(ℓ−1) of the voxels), and the
/// image stays close to the per-voxel cache's. res-256 frame 16, dense look, from level 2
/// (`levels` 5): measured 0.41% luminance relative RMSE at 96×72, 340 102 → 70 531 cache
/// voxels; bounds 1.5% and a third of the voxels. The coarse cache is bit-identical on one and
/// two threads.
#[test]
fn a_raised_first_level_caches_its_lighting_on_the_filtered_grid() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("coarse_cache");
    let cache = data.join("mantaflow256/explosion.0016.vdb");
    let path = common::example_view_scene(&dir, &cache, [64, 48], 8.0, "[lighting]\nlevels = 5\n\n[render]\nspp = 2\n");
    let scene = |c: bool| SceneFile::load(&path, &[format!("lighting.coarse_cache={c}")]).unwrap();
    let (coarse, fine) = (common::render_on(&scene(true), 2), common::render_on(&scene(false), 2));
    let m = ImageMetrics::of(&coarse.image, &fine.image);
    eprintln!("coarse cache: {} voxels against {}, {m:?}", coarse.cache_voxels, fine.cache_voxels);
    assert!(m.rel_rmse_lum < 0.015, "{m:?}");
    assert!(coarse.image.multiple_scattering.iter().any(|p| p[0] > 0.0), "the passes run on the coarse grid");
    assert!(coarse.cache_voxels > 0 && 3 * coarse.cache_voxels < fine.cache_voxels);
    let one = common::render_on(&scene(true), 1).image;
    let bits = |im: &FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&coarse.image));
}

/// Coarse lattices and merged lights change nothing in the determinism of the image.
#[test]
fn lattices_and_merged_lights_are_bit_identical_on_one_and_two_threads() {
    let dir = common::scratch("lattice_determinism");
    let path = common::small_scene(&dir, "");
    for o in [
        ["lighting.lattice=1", "lighting.merge_dim=0.1"],
        ["lighting.lattice=2", "lighting.l_min=1"],
        // The first level raised by the cap, on its lattice.
        ["lighting.levels=2", "lighting.first_on_lattice=true"],
    ] {
        let scene = SceneFile::load(&path, &o.map(String::from)).unwrap();
        let (a, b) = (render(&scene, 1), render(&scene, 2));
        let bits = |im: &FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "{o:?}");
        assert!(a.scattering.iter().any(|p| p[0] > 0.0));
    }
}

/// lgh.md §7: merging dim lights of the fine levels keeps every level's total (to 1e-5), leaves
/// the coarser levels as they were, and visits fewer lights.
#[test]
fn merging_dim_lights_keeps_every_level_total() {
    let frame = common::bundled_frame();
    let dir = common::scratch("merge_totals");
    let path = dir.join("scene.toml");
    std::fs::write(&path, format!("[volume]\npath = \"{}\"\n", frame.display())).unwrap();
    let plain = SceneFile::load(&path, &[]).unwrap();
    let merging = SceneFile::load(&path, &["lighting.merge_dim=0.2".into(), "lighting.merge_levels=2".into()]).unwrap();
    let inputs = pyrolight::render::FrameInputs::load(&plain).unwrap();
    let model = inputs.emission();
    let lights = emissive_lights(&model);
    let h0 = model.voxel_size().unwrap();
    let a = LightHierarchy::build(lights.clone(), h0, &inputs.hierarchy_settings(&model));
    let b = LightHierarchy::build(lights, h0, &pyrolight::render::hierarchy_settings(&merging, &model));
    assert_eq!(a.top_level(), b.top_level());
    for (la, lb) in a.levels().iter().zip(b.levels()) {
        let total =
            |l: &pyrolight::lgh::LightLevel| l.lights().iter().fold(DVec3::ZERO, |s, p| s + p.intensity.as_dvec3());
        let (ta, tb) = (total(la), total(lb));
        let rel = ((ta - tb).abs() / ta).max_element();
        eprintln!("level {}: {} → {} lights, total off by {rel:.2e}", la.level(), la.lights().len(), lb.lights().len());
        assert!(rel < 1e-5, "level {}: {ta} vs {tb}", la.level());
        if la.level() < 2 {
            assert!(lb.lights().len() < la.lights().len(), "level {} merged nothing", la.level());
        } else {
            assert_eq!(la.lights(), lb.lights(), "level {} must be untouched", la.level());
        }
    }
}

/// The refinement near thin, optically thick sheets (`lighting.refine_depth`) leaves
/// a frame without one bit-identical to the interpolation everywhere (the bundled frame at the
/// dense look, densest voxel σt·h ≈ 0.17), and where one stands out (the same frame at density
/// ×400, σt·h up to ≈ 8) it changes the image and gives the same bits on one and two threads.
#[test]
fn the_sheet_refinement_changes_only_frames_with_sheets_and_keeps_determinism() {
    let dir = common::scratch("sheet_refinement");
    let bits = |im: &FrameImage| im.beauty.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    for (density, has_sheets) in [(8.0, false), (400.0, true)] {
        let path = common::example_view_scene(&dir, &common::bundled_frame(), [16, 12], density, "[render]\nspp = 1\n");
        let load = |o: &[&str]| SceneFile::load(&path, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        let single = ["lighting.bounces=0"];
        let refined = render(&load(&single), 2);
        let interpolated = render(&load(&["lighting.bounces=0", "lighting.refine_depth=0"]), 2);
        assert_eq!(bits(&refined) != bits(&interpolated), has_sheets, "density ×{density}");
        // Threads, where the refinement runs (elsewhere the image is the interpolation's, whose
        // determinism `render::one_and_two_threads_give_bit_identical_pixels` checks).
        if has_sheets {
            assert_eq!(bits(&refined), bits(&render(&load(&single), 1)), "density ×{density}");
        }
    }
}
