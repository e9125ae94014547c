//! Render benchmark (one run, ratios comparable): on mantaflow128 frame 16, 960×540, dense look
//! (density ×8, albedo 0.8): the emission-only floor, LGH with the illumination cache (b) and
//! per march sample (a), the precomputation split, and the per-voxel reference; on mantaflow64
//! frame 12 at 160×90: LGH against the per-sample and per-voxel references (time, RMSE).
//! Run: `cargo bench --bench render` (about 10 minutes on 2 cores).

#[path = "support/mod.rs"]
mod support;

use std::time::Instant;

use glam::Vec3;
use pyrolight::grid::local_coord;
use pyrolight::lgh::{HierarchySettings, LightHierarchy, QueryParams};
use pyrolight::lights::emissive_lights;
use pyrolight::render::{render_frame, FrameInputs, LightSource, RenderedFrame, Silent};
use pyrolight::scene::SceneFile;
use pyrolight::shadow::{ExactShadowedTwin, ShadowedLighting};
use rayon::prelude::*;

fn scene(path: &std::path::Path, res: [u32; 2], extra: &[&str]) -> SceneFile {
    let text = format!(
        "[camera]\nresolution = [{}, {}]\n\n[volume]\npath = \"{}\"\ndensity_scale = 8.0\nalbedo = [0.8, 0.8, 0.8]\n\n[lighting]\nbounces = 0\n\n[render]\nspp = 1\n",
        res[0],
        res[1],
        path.display()
    );
    let o: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    SceneFile::parse(&text, std::path::Path::new("bench.toml"), &o).unwrap()
}

fn run(s: &SceneFile) -> (RenderedFrame, f64) {
    let t = Instant::now();
    let f = render_frame(s, &Silent).unwrap();
    (f, t.elapsed().as_secs_f64())
}

fn precompute(f: &RenderedFrame) -> f64 {
    let t = &f.timings;
    t.load + t.lights + t.hierarchy + t.filtered_density + t.shadows + t.illumination
}

fn main() {
    let data = support::shared_data();
    let f128 = data.join("mantaflow128/explosion.0016.vdb");
    let f64_ = data.join("mantaflow64/explosion.0012.vdb");
    let mut r = String::from("# render benchmark (2 threads)\n\n## mantaflow128 frame 16, 960×540, 1 spp, dense look (density ×8, albedo 0.8)\n\n");
    r += "| run | precompute s | render s | total s | notes |\n|---|---|---|---|---|\n";
    let (emission, te) = run(&scene(&f128, [960, 540], &["lighting.scattering=false"]));
    r += &format!(
        "| emission only (floor) | {:.2} | {:.2} | {te:.2} | |\n",
        precompute(&emission),
        emission.timings.render
    );
    let (cache, tc) = run(&scene(&f128, [960, 540], &[]));
    let t = &cache.timings;
    r += &format!(
        "| lgh, (b) illumination cache | {:.2} | {:.2} | {tc:.2} | load {:.3}, lights {:.3}, hierarchy {:.3}, filtered density {:.3}, shadows {:.2}, illumination {:.2} ({} voxels) |\n",
        precompute(&cache), t.render, t.load, t.lights, t.hierarchy, t.filtered_density, t.shadows, t.illumination, cache.cache_voxels
    );
    let (sample, ts) = run(&scene(&f128, [240, 135], &["lighting.placement=sample"]));
    r += &format!(
        "| lgh, (a) per march sample, at 240×135 | {:.2} | {:.2} | {ts:.2} | ×16 pixels → about {:.0} s render at 960×540 |\n",
        precompute(&sample), sample.timings.render, sample.timings.render * 16.0
    );
    r += &format!(
        "\nSelf-lit (b) render / emission-only render: {:.2}×; (b) total / (2 × emission-only total + precompute): {:.2}.\n",
        cache.timings.render / emission.timings.render,
        tc / (2.0 * te + precompute(&cache) - precompute(&emission))
    );

    // Per-voxel reference on res-128: evaluated at every 27th cache voxel (every third voxel on
    // each axis), timed and compared with the LGH value at the same voxels.
    let s = scene(&f128, [960, 540], &[]);
    let inputs = FrameInputs::load(&s).unwrap();
    let (grids, medium, model) = (&inputs.grids, inputs.medium(), inputs.emission());
    let lights = emissive_lights(&model);
    let h0 = model.voxel_size().unwrap();
    let density = grids.density().unwrap();
    let mut points = Vec::new();
    density.for_each_block(|o, _| {
        for i in 0..512 {
            let ijk = o + local_coord(i);
            if ijk.x % 3 == 0 && ijk.y % 3 == 0 && ijk.z % 3 == 0 && density.value(ijk) > 0.0 {
                points.push(density.transform().voxel_centre(ijk));
            }
        }
    });
    let hierarchy = LightHierarchy::build(lights.clone(), h0, &HierarchySettings::default());
    let sl = ShadowedLighting::build(&hierarchy, &medium, QueryParams::default(), s.lighting.shadows, &|_, _| {});
    let twin = ExactShadowedTwin::new(&lights, &medium, h0);
    let t = Instant::now();
    let a: Vec<Vec3> = points.par_iter().map(|&x| LightSource::Lgh(&sl).fluence_moments(x).0).collect();
    let t_lgh = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let b: Vec<Vec3> = points.par_iter().map(|&x| LightSource::Reference(&twin).fluence_moments(x).0).collect();
    let t_ref = t.elapsed().as_secs_f64();
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        num += (*x - *y).length_squared() as f64;
        den += y.length_squared() as f64;
    }
    let scale = cache_voxels_estimate(density) as f64 / points.len() as f64;
    r += &format!(
        "\nPer-voxel reference, res-128 (dense): {} of the voxels with density (every third on each axis): reference {:.1} s, lgh {:.2} s (ratio {:.0}×); relative RMS error of the cached fluence {:.4}; the full reference cache would take about {:.0} min.\n",
        points.len(),
        t_ref,
        t_lgh,
        t_ref / t_lgh,
        (num / den).sqrt(),
        t_ref * scale / 60.0
    );

    // res-64 frame 12 at 160×90: both placements against their own reference.
    r += "\n## mantaflow64 frame 12, 160×90, 1 spp, dense look\n\n| placement | lgh s | reference s | speed ratio | relative RMSE |\n|---|---|---|---|---|\n";
    for placement in ["cache", "sample"] {
        let p = format!("lighting.placement={placement}");
        let (l, tl) = run(&scene(&f64_, [160, 90], &[&p]));
        let (rf, tr) = run(&scene(&f64_, [160, 90], &[&p, "render.method=reference"]));
        r += &format!(
            "| {placement} | {tl:.2} | {tr:.1} | {:.0}× | {:.4} |\n",
            tr / tl,
            l.image.relative_rmse(&rf.image)
        );
    }
    support::write_report("render", &r);
}

/// Voxels the cache evaluates, approximately (those with density).
fn cache_voxels_estimate(d: &pyrolight::grid::SparseGrid) -> usize {
    let mut n = 0;
    d.for_each_voxel(|_, v| n += (v > 0.0) as usize);
    n
}
