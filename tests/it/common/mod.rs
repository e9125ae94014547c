//! Shared test helpers: locating `../shared/data` (skipped when absent on a user's clone,
//! required under CI) and scratch directories.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// `../shared/data` beside the checkout, or `None` (with a note) when it is absent. Under CI
/// (`CI` set) its absence is a failure: CI must run every test.
pub fn shared_data() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {} is missing", dir.display());
    }
    eprintln!("skipping: {} is absent (tests that need the shared caches are skipped)", dir.display());
    None
}

/// The bundled example cache (a copy of mantaflow128 frame 16), always present.
pub fn bundled_frame() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/explosion.0016.vdb")
}

/// A fresh scratch directory under the target directory, unique to `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a small synthetic explosion (a density ball of radius 10 voxels with a flame core,
/// voxel 0.05) to `path`: cheap enough for full renders in tests.
pub fn write_small_explosion(path: &Path) {
    write_small_explosion_as(path, [0; 3]);
}

/// [`write_small_explosion`], with Blender Mantaflow's grid metadata when `base_resolution` is
/// not all zero (so `auto` voxel centres place it as `cell`).
pub fn write_small_explosion_as(path: &Path, base_resolution: [i32; 3]) {
    write_small_explosion_with(path, base_resolution, &[]);
}

/// [`write_small_explosion_as`] with `extra_flame` voxels (index, flame value) added to the
/// flame grid: a stray emissive voxel far from the fire, for example.
pub fn write_small_explosion_with(path: &Path, base_resolution: [i32; 3], extra_flame: &[([i32; 3], f32)]) {
    let (density, mut flame) = small_explosion_voxels();
    flame.extend_from_slice(extra_flame);
    write_smoke_and_flame(path, base_resolution, density, flame);
}

/// [`write_small_explosion`] with its density × `density_factor` in the file (a frame of the
/// same fire in thicker smoke).
pub fn write_small_explosion_scaled(path: &Path, density_factor: f32) {
    let (density, flame) = small_explosion_voxels();
    let density = density.into_iter().map(|(c, v)| (c, v * density_factor)).collect();
    write_smoke_and_flame(path, [0; 3], density, flame);
}

/// The small explosion's smoke lit by `flame` alone (index, flame value): its fire replaced
/// by these voxels.
pub fn write_small_smoke_with_flame(path: &Path, flame: &[([i32; 3], f32)]) {
    write_smoke_and_flame(path, [0; 3], small_explosion_voxels().0, flame.to_vec());
}

/// The small explosion's density and flame voxels (index, value): a ball of smoke of radius
/// 10 voxels around (40, 40, 30), a fire of radius 6 in it.
fn small_explosion_voxels() -> (Vec<([i32; 3], f32)>, Vec<([i32; 3], f32)>) {
    let mut density = Vec::new();
    let mut flame = Vec::new();
    for i in -12..=12 {
        for j in -12..=12 {
            for k in -12..=12 {
                let r = ((i * i + j * j + k * k) as f32).sqrt();
                let c = [i + 40, j + 40, k + 30];
                if r <= 10.0 {
                    let wobble = 1.0 + 0.3 * ((i as f32 * 0.7).sin() * (j as f32 * 0.5).cos());
                    density.push((c, (0.8 * wobble * (1.0 - r / 11.0)).max(0.0)));
                }
                if r <= 6.0 {
                    flame.push((c, 0.9 * (1.0 - r / 7.0)));
                }
            }
        }
    }
    (density, flame)
}

fn write_smoke_and_flame(
    path: &Path,
    base_resolution: [i32; 3],
    density: Vec<([i32; 3], f32)>,
    flame: Vec<([i32; 3], f32)>,
) {
    use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};
    let grids = [
        FixtureGrid {
            name: "density".into(),
            voxel_size: 0.05,
            voxels: density,
            base_resolution,
            ..Default::default()
        },
        FixtureGrid { name: "flame".into(), voxel_size: 0.05, voxels: flame, base_resolution, ..Default::default() },
    ];
    write_fixture(&CacheFile::new(path), &grids).unwrap();
}

/// A scene around the small explosion (centre (2, 2, 1.5)), written beside the cache.
pub fn small_scene(dir: &Path, extra: &str) -> PathBuf {
    write_small_explosion(&dir.join("small.0007.vdb"));
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [48, 32]\n\n\
             [volume]\npath = \"small.0007.vdb\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n\
             [render]\nspp = 2\n\n[output]\npath = \"out/small.exr\"\n{extra}"
        ),
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    scene
}

/// `scene.toml` in `dir`: `cache` seen by the bundled example's camera at `res`, density ×
/// `density_scale`, albedo 0.8, with the TOML `extra` after it (its `[lighting]`, `[render]` …):
/// the view of the tests on real frames.
pub fn example_view_scene(dir: &Path, cache: &Path, res: [u32; 2], density_scale: f32, extra: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(
        &path,
        format!(
            "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nup = [0.0, 0.0, 1.0]\nfov = 40.0\n\
             resolution = {res:?}\n\n[volume]\npath = \"{}\"\ndensity_scale = {density_scale:.1}\n\
             albedo = [0.8, 0.8, 0.8]\n\n{extra}",
            cache.display()
        ),
    )
    .unwrap();
    path
}

/// Renders `scene` on a pool of `threads` threads (the image must not depend on it).
pub fn render_on(scene: &pyrolight::scene::SceneFile, threads: usize) -> pyrolight::render::RenderedFrame {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| pyrolight::render::render_frame(scene, &pyrolight::render::Silent).unwrap())
}

/// `pyrolight render SCENE -q` as a process, asserted to succeed (its stderr if not).
pub fn render_quietly(scene: &Path) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .arg("render")
        .arg(scene)
        .arg("-q")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A finished command's stderr as text.
pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Files in `dir`, sorted (names only).
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[path = "../../../benches/support/exr_rgb.rs"]
mod exr_rgb;
#[path = "../../../benches/support/voxel_fluence.rs"]
pub mod voxel_fluence;
#[allow(unused_imports)] // not every test binary reads EXRs back
pub use exr_rgb::read_exr_rgb;

/// Pixel-wise mean of two images' beauty (two seeds' renders averaged).
pub fn average(a: &pyrolight::render::FrameImage, b: &pyrolight::render::FrameImage) -> pyrolight::render::FrameImage {
    let mut avg = a.clone();
    for (p, q) in avg.beauty.iter_mut().zip(&b.beauty) {
        for c in 0..4 {
            p[c] = 0.5 * (p[c] + q[c]);
        }
    }
    avg
}

/// A Monte Carlo method against a noisy reference, each rendered with two seeds (metrics.md
/// noise floor): the metrics of the test pair's average against the reference pair's, each
/// image's noise (luminance relative RMSE between its two seeds over √2), and the RMSE the
/// two averages would show from noise alone, sqrt((σ_test² + σ_ref²)/2).
pub struct SeedPairs {
    pub metrics: pyrolight::eval::ImageMetrics,
    pub noise_test: f64,
    pub noise_reference: f64,
    pub expected: f64,
}

pub fn compare_seed_pairs(
    test: (&pyrolight::render::FrameImage, &pyrolight::render::FrameImage),
    reference: (&pyrolight::render::FrameImage, &pyrolight::render::FrameImage),
) -> SeedPairs {
    use pyrolight::eval::ImageMetrics;
    let noise = |(a, b): (&pyrolight::render::FrameImage, _)| ImageMetrics::of(a, b).rel_rmse_lum / 2f64.sqrt();
    let (noise_test, noise_reference) = (noise(test), noise(reference));
    let metrics = ImageMetrics::of(&average(test.0, test.1), &average(reference.0, reference.1));
    let expected = ((noise_test * noise_test + noise_reference * noise_reference) / 2.0).sqrt();
    SeedPairs { metrics, noise_test, noise_reference, expected }
}

/// The cost estimate of a loaded frame's image, for 1000 lights on 2 threads.
pub fn frame_cost(inputs: &pyrolight::render::FrameInputs<'_>) -> pyrolight::render::FrameCost {
    use pyrolight::render::{estimate_frame_cost, Purpose, RenderPlan, Silent};
    let plan = RenderPlan::lower(inputs, Purpose::Image, &Silent).unwrap();
    estimate_frame_cost(&plan, &inputs.grids, 1000, 2)
}

/// mantaflow64 at the dense look (density ×8, albedo 0.8), single-scattered, from the default
/// camera at 64×36 and 2 spp: the scene text of the cache frame `frame` (a number such as
/// `0012`, or a pattern such as `{frame:04}`) in `data`.
pub fn dense_m64_text(data: &Path, frame: &str) -> String {
    format!(
        "[camera]\nresolution = [64, 36]\n\n[volume]\npath = \"{}/mantaflow64/explosion.{frame}.vdb\"\n\
         density_scale = 8.0\nalbedo = [0.8, 0.8, 0.8]\n\n[lighting]\nbounces = 0\n\n[render]\nspp = 2\n",
        data.display()
    )
}

/// The `reference` image of [`dense_m64_text`] at cache frame `frame`, rendered once per test
/// process for every test that compares against it (the twin takes about 30 s a frame; the same
/// inputs give the same bits on any number of threads,
/// `render::one_and_two_threads_give_bit_identical_pixels`).
pub fn dense_m64_reference(data: &Path, frame: i64) -> Arc<pyrolight::render::FrameImage> {
    type Cell = Arc<OnceLock<Arc<pyrolight::render::FrameImage>>>;
    static IMAGES: Mutex<BTreeMap<i64, Cell>> = Mutex::new(BTreeMap::new());
    let cell = IMAGES.lock().unwrap().entry(frame).or_default().clone();
    cell.get_or_init(|| {
        let path = scratch(&format!("dense_m64_reference_{frame}")).join("scene.toml");
        std::fs::write(&path, dense_m64_text(data, &format!("{frame:04}"))).unwrap();
        let scene = pyrolight::scene::SceneFile::load(&path, &["render.method=reference".into()]).unwrap();
        Arc::new(render_on(&scene, 2).image)
    })
    .clone()
}
