//! Shadow precompute time and memory per level (res-128 frame 16 at density ×1 and ×16) and
//! the error of shadowed illumination against the exact twin for the settings tried: the
//! first points of the speed/accuracy chart. Run: `cargo bench --bench shadows`.

#[path = "support/mod.rs"]
mod support;

use std::time::Instant;

use glam::Vec3;
use pyrolight::lgh::{HierarchySettings, LightHierarchy, QueryParams};
use pyrolight::lights::emissive_lights;
use pyrolight::medium::{Medium, MediumSettings};
use pyrolight::render::FrameInputs;
use pyrolight::sampling::PixelRng;
use pyrolight::shadow::{ExactShadowedTwin, FilterResolution, ShadowSettings, ShadowedLighting};
use rayon::prelude::*;

fn main() {
    let data = support::shared_data();
    // The frame as `render` opens it (the default preset, the cache's voxel placement).
    let scene = support::cache_scene(&data.join("mantaflow128/explosion.0016.vdb"));
    let inputs = FrameInputs::load(&scene).unwrap();
    let (grids, model) = (&inputs.grids, inputs.emission());
    let lights = emissive_lights(&model);
    let density = grids.density().unwrap();
    let h0 = density.transform().voxel_size().x;
    let hierarchy = LightHierarchy::build(lights.clone(), h0, &HierarchySettings::default());
    let (lo, hi) = density.world_bounds().unwrap();
    let mut rng = PixelRng::new(0x1234567, 0, 0, 0);
    let mut rnd = move || rng.next_f32();
    let points: Vec<Vec3> = (0..150).map(|_| lo + (hi - lo) * Vec3::new(rnd(), rnd(), rnd())).collect();
    let mut report =
        String::from("# shadows benchmark (res-128 frame 16, 38 390 lights, 150 points in the density bounds)\n");
    let base = ShadowSettings::default();
    let configs: Vec<(&str, ShadowSettings)> = vec![
        ("default (maps ≥3, 16², 48 depth, narrowing 1, step 1 δ)", base),
        ("maps ≥1", ShadowSettings { map_from_level: 1, ..base }),
        ("maps ≥2", ShadowSettings { map_from_level: 2, ..base }),
        ("maps ≥4", ShadowSettings { map_from_level: 4, ..base }),
        ("no maps (cone march everywhere)", ShadowSettings { map_from_level: 99, ..base }),
        ("map 8²", ShadowSettings { map_resolution: 8, ..base }),
        ("map 32²", ShadowSettings { map_resolution: 32, ..base }),
        ("depth 24", ShadowSettings { depth_samples: 24, ..base }),
        ("depth 96", ShadowSettings { depth_samples: 96, ..base }),
        ("narrowing 0 (unfiltered maps)", ShadowSettings { map_narrowing: 0.0, ..base }),
        ("narrowing 2", ShadowSettings { map_narrowing: 2.0, ..base }),
        ("step 0.25 δ", ShadowSettings { step_factor: 0.25, ..base }),
        ("step 0.5 δ", ShadowSettings { step_factor: 0.5, ..base }),
        ("full-resolution ρ_ℓ", ShadowSettings { filter_resolution: FilterResolution::Full, ..base }),
        ("unshadowed", ShadowSettings { enabled: false, ..base }),
    ];
    for scale in [1.0f32, 16.0] {
        let medium = Medium::new(Some(density), MediumSettings { density_scale: scale, ..Default::default() });
        let twin = ExactShadowedTwin::new(&lights, &medium, h0);
        let t = Instant::now();
        let exact: Vec<Vec3> = points.par_iter().map(|&x| twin.illumination(x)).collect();
        let twin_us = t.elapsed().as_secs_f64() / points.len() as f64 * 1e6 * rayon::current_num_threads() as f64;
        report += &format!("\n## density ×{scale}\n\nExact twin: {twin_us:.0} µs per point (one thread).\n\n");
        // Per-level precompute of the default settings.
        let params = QueryParams { alpha: 2.0, l_min: 0 };
        let sl = ShadowedLighting::build(&hierarchy, &medium, params, base, &|_, _| {});
        report += "| level | method | filtered ρ_ℓ KiB | shadow maps KiB | precompute ms |\n|---|---|---|---|---|\n";
        for st in sl.stats() {
            report += &format!(
                "| {} | {} | {:.1} | {:.1} | {:.1} |\n",
                st.level,
                st.method,
                st.filtered_density_bytes as f64 / 1024.0,
                st.shadow_map_bytes as f64 / 1024.0,
                st.precompute_seconds * 1e3
            );
        }
        drop(sl);
        report += "\n| settings | α | precompute s (2 threads) | memory MiB | µs / point (1 thread) | mean rel. error | p99 rel. error |\n|---|---|---|---|---|---|---|\n";
        for (name, settings) in &configs {
            for alpha in [1.0f32, 2.0] {
                if alpha == 1.0 && !name.starts_with("default") {
                    continue;
                }
                let params = QueryParams { alpha, l_min: 0 };
                let t = Instant::now();
                let sl = ShadowedLighting::build(&hierarchy, &medium, params, *settings, &|_, _| {});
                let pre = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let approx: Vec<Vec3> = points.iter().map(|&x| sl.illumination(x)).collect();
                let us = t.elapsed().as_secs_f64() / points.len() as f64 * 1e6;
                let mut errs: Vec<f32> =
                    approx.iter().zip(&exact).map(|(a, e)| (*a - *e).abs().max_element() / e.max_element()).collect();
                errs.sort_by(f32::total_cmp);
                let mean = errs.iter().sum::<f32>() / errs.len() as f32;
                report += &format!(
                    "| {name} | {alpha} | {pre:.2} | {:.1} | {us:.1} | {mean:.4} | {:.4} |\n",
                    support::mib(sl.memory_bytes() as u64),
                    errs[errs.len() * 99 / 100]
                );
            }
        }
    }
    support::write_report("shadows", &report);
}
