//! The unshadowed Lighting Grid Hierarchy against its brute-force twin, on a real frame
//! (lgh.md §2–3). Uses the bundled copy of mantaflow128 frame 16.

use crate::common;

use glam::{DVec3, Vec3};
use pyrolight::emission::{EmissionModel, EmissionSettings};
use pyrolight::lgh::{BruteForce, HierarchySettings, LightHierarchy, QueryParams};
use pyrolight::lights::{emissive_lights, PointLight};
use pyrolight::sampling::PixelRng;
use pyrolight::vdb::CacheFile;
use pyrolight::volume::{FrameGrids, GridBinding, GridRole};

fn frame_lights() -> (Vec<PointLight>, f32, (Vec3, Vec3)) {
    let file = CacheFile::new(common::bundled_frame());
    let grids = FrameGrids::load(&file, &GridBinding::default(), &GridRole::ALL).unwrap();
    let model = EmissionModel::new(&EmissionSettings::default(), &grids, Vec3::splat(0.5));
    let lights = emissive_lights(&model);
    let h0 = grids.density().unwrap().transform().voxel_size().x;
    let bounds = grids.density().unwrap().world_bounds().unwrap();
    (lights, h0, bounds)
}

/// Deterministic points: inside the density bounds and in a shell around them.
fn sample_points(n: usize, (lo, hi): (Vec3, Vec3)) -> Vec<Vec3> {
    let mut rng = PixelRng::new(0x9E3779B9, 0, 0, 0);
    let mut rnd = move || rng.next_f32();
    let pad = (hi - lo) * 0.5;
    (0..n)
        .map(|i| {
            let (a, b) = if i % 2 == 0 { (lo, hi) } else { (lo - pad, hi + pad) };
            a + (b - a) * Vec3::new(rnd(), rnd(), rnd())
        })
        .collect()
}

fn rel_err(a: Vec3, b: Vec3) -> f32 {
    (a - b).abs().max_element() / b.max_element()
}

fn mean_p99(mut v: Vec<f32>) -> (f32, f32) {
    v.sort_by(f32::total_cmp);
    let mean = v.iter().sum::<f32>() / v.len() as f32;
    (mean, v[(v.len() * 99) / 100])
}

#[test]
fn every_level_conserves_total_intensity() {
    let (lights, h0, _) = frame_lights();
    assert_eq!(lights.len(), 39961 - count_below_threshold(), "one light per emissive voxel");
    let lgh = LightHierarchy::build(lights, h0, &HierarchySettings::default());
    let stats = lgh.stats();
    assert!(stats.len() >= 4, "{} levels", stats.len());
    let t0 = DVec3::from_array(stats[0].total_intensity);
    for s in stats {
        let t = DVec3::from_array(s.total_intensity);
        let rel = ((t - t0).abs() / t0).max_element();
        assert!(rel < 1e-5, "level {}: {t} vs {t0} ({rel})", s.level);
    }
    // Each coarser level has fewer lights; the top has only a few.
    for w in stats.windows(2) {
        assert!(w[1].lights < w[0].lights);
    }
    assert!(stats.last().unwrap().lights <= 64, "top level: {} lights", stats.last().unwrap().lights);
}

/// Flame voxels at or below Blender's 0.01 threshold emit nothing (no light).
fn count_below_threshold() -> usize {
    let file = CacheFile::new(common::bundled_frame());
    let grids = FrameGrids::load(&file, &GridBinding::default(), &[GridRole::Flame]).unwrap();
    let mut n = 0;
    grids.get(GridRole::Flame).unwrap().for_each_voxel(|_, v| n += (v <= 0.01) as usize);
    n
}

#[test]
fn cascaded_levels_equal_the_direct_eq1_splat() {
    let (lights, h0, _) = frame_lights();
    let settings = HierarchySettings::default();
    let lgh = LightHierarchy::build(lights.clone(), h0, &settings);
    for level in 1..=lgh.top_level() {
        let direct = LightHierarchy::direct_level(&lights, level, h0, &settings);
        let mut built = lgh.levels()[level].lights().to_vec();
        let mut direct_sorted = direct.clone();
        let key = |l: &PointLight| (l.position.x.to_bits(), l.position.y.to_bits(), l.position.z.to_bits());
        built.sort_by_key(|l| key(l));
        direct_sorted.sort_by_key(|l| key(l));
        assert_eq!(built.len(), direct_sorted.len(), "level {level}");
        for (a, b) in built.iter().zip(&direct_sorted) {
            assert!((a.position - b.position).length() < 1e-4 * h0, "level {level}");
            assert!(((a.intensity - b.intensity).abs() / b.intensity.max_element().max(1e-30)).max_element() < 1e-4);
        }
    }
}

#[test]
fn lgh_matches_the_twin_on_a_real_frame() {
    let (lights, h0, bounds) = frame_lights();
    let lgh = LightHierarchy::build(lights.clone(), h0, &HierarchySettings::default());
    let twin = BruteForce::new(&lights, h0);
    let points = sample_points(1000, bounds);
    let exact: Vec<Vec3> = points.iter().map(|&x| twin.illumination(x)).collect();
    // Measured (max-channel relative error, 500 points inside the density bounds and 500 in
    // a shell around them): α=1 mean 3.2% p99 9.2%; α=2 mean 1.2% p99 3.0%; α=4 mean 0.30%
    // p99 1.1%. Asserted with headroom.
    for (alpha, max_mean, max_p99) in [(1.0, 0.04, 0.10), (2.0, 0.015, 0.04), (4.0, 0.004, 0.015)] {
        let params = QueryParams { alpha, l_min: 0 };
        let errs: Vec<f32> =
            points.iter().zip(&exact).map(|(&x, &e)| rel_err(lgh.illumination(&params, x), e)).collect();
        let (mean, p99) = mean_p99(errs);
        eprintln!("alpha {alpha}: mean {mean:.5} p99 {p99:.5}");
        assert!(mean < max_mean && p99 < max_p99, "α={alpha}: mean {mean} p99 {p99}");
    }
    // ℓmin = 1 drops level 0: coarser, but still a faithful estimate away from the fire.
    let params = QueryParams { alpha: 2.0, l_min: 1 };
    let errs: Vec<f32> = points.iter().zip(&exact).map(|(&x, &e)| rel_err(lgh.illumination(&params, x), e)).collect();
    let (mean, p99) = mean_p99(errs);
    eprintln!("alpha 2 lmin 1: mean {mean:.5} p99 {p99:.5}");
    assert!(mean < 0.02 && p99 < 0.05, "ℓmin=1: mean {mean} p99 {p99}"); // measured 1.3%, 3.3%
}

#[test]
fn a_moving_light_changes_illumination_smoothly() {
    // A bright light crosses several level-1 and level-2 cell boundaries among dim lights; at
    // fixed receivers the LGH's frame-to-frame step stays a small multiple of the twin's.
    let h0 = 0.03125f32;
    let mut dim = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                let p = Vec3::new(i as f32, j as f32, k as f32) * h0 + Vec3::splat(1.0);
                dim.push(PointLight { position: p, intensity: Vec3::splat(1e-3) });
            }
        }
    }
    let receivers =
        [Vec3::new(1.15, 1.4, 1.1), Vec3::new(0.8, 1.2, 1.3), Vec3::new(1.6, 1.0, 1.0), Vec3::new(1.2, 1.2, 1.7)];
    let params = QueryParams { alpha: 2.0, l_min: 0 };
    let settings = HierarchySettings { top_level: Some(5), ..Default::default() };
    let steps = 100;
    let start = Vec3::new(1.02, 1.13, 1.07);
    let travel = Vec3::new(5.3, 2.1, 1.7) * h0; // crosses level-1 (2h0) and level-2 (4h0) cells
    let mut prev: Option<(Vec<Vec3>, Vec<Vec3>)> = None;
    let (mut max_ratio, mut max_twin_step) = (0.0f32, 0.0f32);
    let mut lgh_steps = Vec::new();
    for s in 0..=steps {
        let mut lights = dim.clone();
        lights.push(PointLight { position: start + travel * (s as f32 / steps as f32), intensity: Vec3::splat(1.0) });
        let lgh = LightHierarchy::build(lights.clone(), h0, &settings);
        let twin = BruteForce::new(&lights, h0);
        let a: Vec<Vec3> = receivers.iter().map(|&x| lgh.illumination(&params, x)).collect();
        let b: Vec<Vec3> = receivers.iter().map(|&x| twin.illumination(x)).collect();
        if let Some((pa, pb)) = &prev {
            for r in 0..receivers.len() {
                let step_lgh = (a[r] - pa[r]).length() / b[r].length();
                let step_twin = (b[r] - pb[r]).length() / b[r].length();
                lgh_steps.push(step_lgh);
                max_twin_step = max_twin_step.max(step_twin);
                max_ratio = max_ratio.max(step_lgh / step_twin.max(1e-6));
            }
        }
        prev = Some((a, b));
    }
    let max_lgh_step = lgh_steps.iter().cloned().fold(0.0, f32::max);
    eprintln!("max lgh step {max_lgh_step:.5}, max twin step {max_twin_step:.5}, max ratio {max_ratio:.2}");
    assert!(max_lgh_step <= 4.0 * max_twin_step, "lgh step {max_lgh_step} vs twin {max_twin_step}");
}
