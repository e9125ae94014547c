//! Hierarchy build time and memory (res-128 frame 16; a synthetic 1 M-light cloud) and query
//! time per point at α = 1, 2, 4, with the twin's time for scale and the error against it.
//! Run: `cargo bench --bench hierarchy`.

#[path = "support/mod.rs"]
mod support;

use glam::Vec3;
use pyrolight::lgh::{BruteForce, HierarchySettings, LightHierarchy, QueryParams};
use pyrolight::lights::{emissive_lights, PointLight};
use pyrolight::render::FrameInputs;
use pyrolight::sampling::PixelRng;

struct Rng(PixelRng);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0.next_f32()
    }
}

/// 1 M lights in a turbulent ball of radius 1 m on a 1/128 m lattice (a dense fireball).
fn synthetic_cloud(n: usize) -> (Vec<PointLight>, f32) {
    let h0 = 1.0 / 128.0;
    let mut rng = Rng(PixelRng::new(7, 0, 0, 0));
    let mut lights = Vec::with_capacity(n);
    let side = 260i32;
    'outer: for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                let p = (Vec3::new(i as f32, j as f32, k as f32) - Vec3::splat(side as f32 / 2.0)) * h0;
                if p.length() < 1.0 && rng.f() < 0.9 {
                    let e = 1.0 + (p.x * 9.0).sin() * (p.y * 7.0).cos();
                    lights.push(PointLight { position: p, intensity: Vec3::new(1.0, 0.4, 0.05) * e * 1e-6 });
                    if lights.len() == n {
                        break 'outer;
                    }
                }
            }
        }
    }
    (lights, h0)
}

fn one_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(f)
}

fn main() {
    let data = support::shared_data();
    let mut report = String::from("# hierarchy benchmark\n\n## build\n\n| input | lights | levels | 1-thread ms | 2-thread ms | memory MiB |\n|---|---|---|---|---|---|\n");
    // The frame as `render` opens it (the default preset, the cache's voxel placement).
    let scene = support::cache_scene(&data.join("mantaflow128/explosion.0016.vdb"));
    let inputs = FrameInputs::load(&scene).unwrap();
    let (grids, model) = (&inputs.grids, inputs.emission());
    let frame_lights = emissive_lights(&model);
    let h_frame = grids.density().unwrap().transform().voxel_size().x;
    let (cloud, h_cloud) = synthetic_cloud(1_000_000);
    let settings = HierarchySettings::default();
    for (name, lights, h0) in [("res-128 frame 16", &frame_lights, h_frame), ("synthetic 1M cloud", &cloud, h_cloud)] {
        let (t1, _) = support::time_runs(5, || one_thread(|| LightHierarchy::build(lights.clone(), h0, &settings)));
        let (t2, _) = support::time_runs(5, || LightHierarchy::build(lights.clone(), h0, &settings));
        let lgh = LightHierarchy::build(lights.clone(), h0, &settings);
        report += &format!(
            "| {name} | {} | {} | {:.1} | {:.1} | {:.2} |\n",
            lights.len(),
            lgh.top_level() + 1,
            t1 * 1e3,
            t2 * 1e3,
            support::mib(lgh.memory_bytes() as u64)
        );
    }
    report += "\n(Build includes indexing level 0 and cloning the input lights.)\n\n## query (res-128 frame 16, 1000 points inside and around the fire, one thread)\n\n| α | µs / point | lights visited / point | mean rel. error | p99 rel. error |\n|---|---|---|---|---|\n";
    let lgh = LightHierarchy::build(frame_lights.clone(), h_frame, &settings);
    let twin = BruteForce::new(&frame_lights, h_frame);
    let (lo, hi) = grids.density().unwrap().world_bounds().unwrap();
    let mut rng = Rng(PixelRng::new(99, 0, 0, 0));
    let pad = (hi - lo) * 0.5;
    let points: Vec<Vec3> = (0..1000)
        .map(|i| {
            let (a, b) = if i % 2 == 0 { (lo, hi) } else { (lo - pad, hi + pad) };
            a + (b - a) * Vec3::new(rng.f(), rng.f(), rng.f())
        })
        .collect();
    let exact: Vec<Vec3> = points.iter().map(|&x| twin.illumination(x)).collect();
    for alpha in [1.0f32, 2.0, 4.0] {
        let params = QueryParams { alpha, l_min: 0 };
        let (t, _) = support::time_runs(5, || points.iter().map(|&x| lgh.illumination(&params, x)).sum::<Vec3>());
        let mut visited = 0usize;
        for &x in &points {
            lgh.query(&params, x, |_| visited += 1);
        }
        let mut errs: Vec<f32> = points
            .iter()
            .zip(&exact)
            .map(|(&x, e)| (lgh.illumination(&params, x) - *e).abs().max_element() / e.max_element())
            .collect();
        errs.sort_by(f32::total_cmp);
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        report += &format!(
            "| {alpha} | {:.2} | {:.0} | {:.4} | {:.4} |\n",
            t / points.len() as f64 * 1e6,
            visited as f64 / points.len() as f64,
            mean,
            errs[errs.len() * 99 / 100]
        );
    }
    let (t, _) = support::time_runs(3, || points.iter().map(|&x| twin.illumination(x)).sum::<Vec3>());
    report += &format!(
        "| twin ({} lights) | {:.2} | {} | 0 | 0 |\n",
        frame_lights.len(),
        t / points.len() as f64 * 1e6,
        frame_lights.len()
    );
    support::write_report("hierarchy", &report);
}
