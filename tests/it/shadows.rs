//! Shadows through pre-filtered density (lgh.md §4, Eq. 5–7) against exact transmittance.
#![allow(clippy::needless_range_loop)]

use crate::common;

use glam::{IVec3, Vec3};
use pyrolight::emission::{EmissionModel, EmissionSettings};
use pyrolight::grid::{GridTransform, SparseGrid, BLOCK_VOXELS};
use pyrolight::lgh::{HierarchySettings, LightHierarchy, QueryParams};
use pyrolight::lights::{emissive_lights, PointLight};
use pyrolight::medium::{Medium, MediumSettings};
use pyrolight::sampling::PixelRng;
use pyrolight::shadow::{
    cone_optical_depth, ExactShadowedTwin, FilterResolution, FilteredDensity, ShadowSettings, ShadowedLighting,
};
use pyrolight::vdb::CacheFile;
use pyrolight::volume::{FrameGrids, GridBinding, GridRole};
use rayon::prelude::*;

fn bundled() -> FrameGrids {
    FrameGrids::load(&CacheFile::new(common::bundled_frame()), &GridBinding::default(), &GridRole::ALL).unwrap()
}

fn integral(g: &SparseGrid) -> f64 {
    let mut s = 0.0f64;
    g.for_each_voxel(|_, v| s += v as f64);
    s * g.transform().voxel_volume() as f64
}

#[test]
fn filtering_preserves_the_integral_of_density() {
    // lgh.md §4 Eq. 5–6: the tent filter has unit weight, so ∫ρ_ℓ = ∫ρ.
    let grids = bundled();
    let density = grids.density().unwrap();
    let total = integral(density);
    for res in [FilterResolution::Reduced, FilterResolution::Full] {
        let fd = FilteredDensity::build(density, 5, res);
        for level in 1..=5 {
            let g = fd.level_grid(level);
            let rel = (integral(g) / total - 1.0).abs();
            assert!(rel < 1e-4, "{res:?} level {level}: {rel}");
            let expect_h = density.transform().voxel_size().x
                * if res == FilterResolution::Full { 1.0 } else { (1 << (level - 1)) as f32 };
            assert!((g.transform().voxel_size().x - expect_h).abs() < 1e-6);
        }
    }
}

/// A slab of constant density `rho` filling index x in [x0, x1] and |y|, |z| ≤ 40 (voxel h).
fn slab(h: f32, rho: f32, x0: i32, x1: i32) -> SparseGrid {
    let mut blocks = Vec::new();
    for bx in (x0 >> 3)..=(x1 >> 3) {
        for by in -6..6 {
            for bz in -6..6 {
                let mut v = vec![0.0f32; BLOCK_VOXELS];
                for i in 0..BLOCK_VOXELS {
                    let c =
                        IVec3::new(bx * 8 + (i as i32 >> 6), by * 8 + ((i as i32 >> 3) & 7), bz * 8 + (i as i32 & 7));
                    if c.x >= x0 && c.x <= x1 && c.y.abs() <= 40 && c.z.abs() <= 40 {
                        v[i] = rho;
                    }
                }
                blocks.push((IVec3::new(bx, by, bz) * 8, v));
            }
        }
    }
    SparseGrid::from_blocks("density", 0.0, GridTransform::uniform(h as f64), blocks)
}

#[test]
fn homogeneous_slab_transmittance() {
    let h = 0.05f32;
    let rho = 2.0f32;
    // Voxels 0..=39: the slab covers x in [−h/2, 39.5h], thickness 40h = 2 world units.
    let g = slab(h, rho, 0, 39);
    let medium = Medium::new(Some(&g), MediumSettings { density_scale: 1.5, ..Default::default() });
    let sigma_t = rho * 1.5;
    let thickness = 40.0 * h;
    // Exact march straight through and obliquely: exp(−σt·d) to 1e-3.
    for (a, b) in
        [(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0)), (Vec3::new(-1.0, -0.5, 0.2), Vec3::new(3.0, 0.7, -0.3))]
    {
        let along = thickness * (b - a).length() / (b.x - a.x);
        let t = medium.transmittance(a, b);
        let expect = (-sigma_t * along).exp();
        assert!((t - expect).abs() < 1e-3, "{t} vs {expect}");
        let tau = medium.optical_depth(a, b);
        assert!((tau / (sigma_t * along) - 1.0).abs() < 1e-3, "τ {tau}");
    }
    // Inside the slab (receiver at depth s): exact τ = σt·(s + h/2).
    let x = Vec3::new(-1.0, 0.0, 0.0);
    let y = Vec3::new(0.6, 0.0, 0.0);
    let tau = medium.optical_depth(x, y);
    assert!((tau / (sigma_t * (0.6 + h / 2.0)) - 1.0).abs() < 1e-3, "{tau}");

    // Filtered lookups converge to the same optical depth where the slab is thick compared with
    // h_ℓ: a light far before the slab, receivers behind it.
    let fd = FilteredDensity::build(&g, 4, FilterResolution::Reduced);
    let light = Vec3::new(-1.5, 0.0, 0.0);
    for level in 0..=4usize {
        let hl = h * (1 << level) as f32;
        for receiver in [Vec3::new(2.5, 0.0, 0.0), Vec3::new(2.3, 0.1, -0.1)] {
            let exact = medium.optical_depth(light, receiver);
            let approx = cone_optical_depth(&fd, &[], 1.5, light, receiver, hl, fd.h0(), 0.5);
            let rel = (approx / exact - 1.0).abs();
            eprintln!("level {level}: rel {rel:.5}");
            // The slab is 40 h thick = 40/2^ℓ h_ℓ: the error shrinks with thickness/h_ℓ. See the
            // issue note for the measured values.
            let bound = if level <= 1 {
                1e-3
            } else if level == 2 {
                3e-3
            } else if level == 3 {
                6e-3
            } else {
                0.02
            };
            assert!(rel < bound, "level {level}: {approx} vs {exact} ({rel})");
        }
    }
}

/// A dense wall 2 voxels thick (optical depth ≥ 5) with a bright light behind it. Measured with
/// the default map narrowing (1 h_ℓ): at most 1.40× exact. Narrowing over 2 h_ℓ leaked 3.6×,
/// marching every level through ρ(x, δ) (no maps) 2.4×, unfiltered maps 1.04× (see the
/// shadow-map and cone-march docs).
#[test]
fn thin_dense_walls_do_not_leak_light() {
    let h = 0.03125f32;
    let rho = 90.0f32; // τ = 2 voxels · h · ρ = 5.6
    let g = slab(h, rho, 20, 21);
    let medium = Medium::new(Some(&g), MediumSettings::default());
    let wall_tau = medium.optical_depth(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.5, 0.0, 0.0));
    assert!(wall_tau >= 5.0, "{wall_tau}");
    // One bright light at the centre of a cluster of dim ones in front of the wall.
    let mut lights = Vec::new();
    for i in 0..6 {
        for j in -3..3 {
            for k in -3..3 {
                let p = Vec3::new(8.0 + i as f32, j as f32, k as f32) * h;
                lights.push(PointLight { position: p, intensity: Vec3::splat(1e-3) });
            }
        }
    }
    lights.push(PointLight { position: Vec3::new(11.0, 0.0, 0.0) * h, intensity: Vec3::splat(10.0) });
    let hierarchy =
        LightHierarchy::build(lights.clone(), h, &HierarchySettings { top_level: Some(4), ..Default::default() });
    let twin = ExactShadowedTwin::new(&lights, &medium, h);
    for alpha in [1.0f32, 2.0] {
        for map_from_level in [0usize, 1, 3] {
            let settings = ShadowSettings { map_from_level, ..Default::default() };
            let sl =
                ShadowedLighting::build(&hierarchy, &medium, QueryParams { alpha, l_min: 0 }, settings, &|_, _| {});
            for d in [3.0f32, 5.0, 10.0, 20.0, 40.0] {
                for off in [0.0f32, 4.0] {
                    let x = Vec3::new(21.5 + d, off, -off) * h;
                    let exact = twin.illumination(x).x;
                    let approx = sl.illumination(x).x;
                    let ratio = approx / exact;
                    assert!(
                        ratio < 1.5 && ratio > 1.0 / 1.5,
                        "α={alpha} maps from {map_from_level}: receiver {d} voxels behind the wall: {approx} vs {exact}"
                    );
                }
            }
        }
    }
}

#[test]
fn shadow_data_is_identical_with_one_and_two_threads() {
    let grids = bundled();
    let medium = Medium::new(grids.density(), MediumSettings { density_scale: 4.0, ..Default::default() });
    let model = EmissionModel::new(&EmissionSettings::default(), &grids, Vec3::ONE);
    let h0 = medium.voxel_size();
    let points: Vec<Vec3> = (0..300).map(|i| Vec3::new(1.3 + 0.005 * i as f32, 1.8 + 0.002 * i as f32, 1.2)).collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
            let lgh = LightHierarchy::build(emissive_lights(&model), h0, &HierarchySettings::default());
            let sl =
                ShadowedLighting::build(&lgh, &medium, QueryParams::default(), ShadowSettings::default(), &|_, _| {});
            let mut bits: Vec<u32> = Vec::new();
            for l in 1..=sl.filtered().unwrap().top_level() {
                sl.filtered().unwrap().level_grid(l).for_each_voxel(|_, v| bits.push(v.to_bits()));
            }
            let values: Vec<[u32; 3]> =
                points.par_iter().map(|&x| sl.illumination(x).to_array().map(f32::to_bits)).collect();
            (bits, values, lgh.levels().iter().map(|l| l.lights().to_vec()).collect::<Vec<_>>())
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0, b.0, "filtered densities differ");
    assert_eq!(a.1, b.1, "shadowed illumination differs");
    assert_eq!(a.2, b.2, "hierarchy lights differ");
}

fn rel_err(a: Vec3, b: Vec3) -> f32 {
    (a - b).abs().max_element() / b.max_element()
}

#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn shadowed_lgh_matches_the_exact_twin_on_a_real_frame() {
    let grids = bundled();
    let model = EmissionModel::new(&EmissionSettings::default(), &grids, Vec3::ONE);
    let lights = emissive_lights(&model);
    let density = grids.density().unwrap();
    let h0 = density.transform().voxel_size().x;
    let hierarchy = LightHierarchy::build(lights.clone(), h0, &HierarchySettings::default());
    let (lo, hi) = density.world_bounds().unwrap();
    let mut rng = PixelRng::new(0x1234567, 0, 0, 0);
    let mut rnd = move || rng.next_f32();
    let points: Vec<Vec3> = (0..200).map(|_| lo + (hi - lo) * Vec3::new(rnd(), rnd(), rnd())).collect();
    // (density scale, α, max mean, max p99) of the max-channel relative error at 200 points in
    // the density bounds, default shadow settings. Measured: ×1 α=1 6.7% / 12.0%, α=2 2.0% /
    // 3.8%; ×4 α=1 12.3% / 19.5%, α=2 2.8% / 6.9%; ×16 α=1 6.5% / 16.9%, α=2 3.7% / 13.2%.
    let cases = [
        (1.0f32, 1.0f32, 0.085f32, 0.15f32),
        (1.0, 2.0, 0.025, 0.05),
        (4.0, 1.0, 0.15, 0.24),
        (4.0, 2.0, 0.035, 0.09),
        (16.0, 1.0, 0.08, 0.22),
        (16.0, 2.0, 0.055, 0.15),
    ];
    let mut exact_by_scale = std::collections::HashMap::new();
    for &(scale, alpha, max_mean, max_p99) in &cases {
        let medium = Medium::new(Some(density), MediumSettings { density_scale: scale, ..Default::default() });
        let exact: &Vec<Vec3> = exact_by_scale.entry(scale.to_bits()).or_insert_with(|| {
            let twin = ExactShadowedTwin::new(&lights, &medium, h0);
            points.par_iter().map(|&x| twin.illumination(x)).collect()
        });
        let sl = ShadowedLighting::build(
            &hierarchy,
            &medium,
            QueryParams { alpha, l_min: 0 },
            ShadowSettings { map_from_level: 3, ..Default::default() },
            &|_, _| {},
        );
        let mut errs: Vec<f32> = points.par_iter().zip(exact).map(|(&x, &e)| rel_err(sl.illumination(x), e)).collect();
        errs.sort_by(f32::total_cmp);
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        let p99 = errs[errs.len() * 99 / 100];
        eprintln!("density x{scale} alpha {alpha}: mean {mean:.4} p99 {p99:.4}");
        assert!(mean < max_mean && p99 < max_p99, "×{scale} α={alpha}: mean {mean} p99 {p99}");
    }
}
