//! Helpers shared by the bench binaries: timing, memory, the shared data path, reports.
#![allow(dead_code)]

pub mod exr_rgb;
pub mod voxel_fluence;

use std::path::{Path, PathBuf};
use std::time::Instant;

/// `../shared/data`, or exits with a note (benchmarks need the real caches).
pub fn shared_data() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !dir.is_dir() {
        eprintln!("benchmark needs {}", dir.display());
        std::process::exit(0);
    }
    dir
}

/// Median and minimum seconds of `runs` calls of `f`.
pub fn time_runs<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            std::hint::black_box(f());
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

/// A field of /proc/self/status in bytes (VmHWM = peak resident, VmRSS = current).
pub fn proc_status_bytes(field: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with(field))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// Prints the report and writes it to `target/bench-reports/NAME.md`.
pub fn write_report(name: &str, text: &str) {
    println!("{text}");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-reports");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("{name}.md")), text);
}

pub fn mib(b: u64) -> f64 {
    b as f64 / (1024.0 * 1024.0)
}

/// The benches' scene: the camera of the illumination benchmarks on `cache`, dense look
/// (density ×8, albedo 0.8), at `res` and `spp`.
pub fn dense_scene_text(cache: &Path, res: [u32; 2], spp: u32) -> String {
    format!(
        "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nup = [0.0, 0.0, 1.0]\nfov = 40.0\n\
         resolution = [{}, {}]\n\n[volume]\npath = \"{}\"\ndensity_scale = 8.0\nalbedo = [0.8, 0.8, 0.8]\n\n\
         [render]\nspp = {spp}\n",
        res[0],
        res[1],
        cache.display()
    )
}

/// A scene with nothing but its cache (every other key at its default): a frame opened as
/// `render` opens it, through `FrameInputs`.
pub fn cache_scene(cache: &Path) -> pyrolight::scene::SceneFile {
    let path = toml::Value::String(cache.display().to_string());
    pyrolight::scene::SceneFile::parse(&format!("[volume]\npath = {path}\n"), Path::new("bench.toml"), &[]).unwrap()
}

/// [`dense_scene_text`] parsed with the `extra` overrides.
pub fn dense_scene(cache: &Path, res: [u32; 2], spp: u32, extra: &[&str]) -> pyrolight::scene::SceneFile {
    let o: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    pyrolight::scene::SceneFile::parse(&dense_scene_text(cache, res, spp), Path::new("bench.toml"), &o).unwrap()
}

/// The `pyrolight render` process every benchmark runs: quiet, the limits lifted (`--force`),
/// its EXR at `exr`, its `--stats` line at `stats`, each override a `--set`.
pub fn render_command(scene: &Path, exr: &Path, stats: &Path, overrides: &[&str]) -> std::process::Command {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_pyrolight"));
    cmd.arg("render").arg(scene).arg("-q").arg("--force").arg("-o").arg(exr).arg("--stats").arg(stats);
    for o in overrides {
        cmd.arg("--set").arg(o);
    }
    cmd
}

/// Renders `scene_text` (written to `dir`) with a `pyrolight render` process and its `--set`
/// `overrides`; returns the frame's `--stats` line.
pub fn render_process(dir: &Path, scene_text: &str, overrides: &[&str]) -> serde_json::Value {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text).unwrap();
    let stats = dir.join("stats.jsonl");
    let _ = std::fs::remove_file(&stats);
    let mut cmd = render_command(&scene, &dir.join("out.exr"), &stats, overrides);
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(std::fs::read_to_string(&stats).unwrap().lines().last().unwrap()).unwrap()
}

/// The evaluation's camera on `cache` at `res`, density scale `density` and grey `albedo`, float
/// output, with `render` (a `[render]` table's lines, or "") appended.
pub fn look_scene_text(cache: &Path, res: [u32; 2], density: f32, albedo: f32, render: &str) -> String {
    format!(
        "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nup = [0.0, 0.0, 1.0]\nfov = 40.0\n\
         resolution = [{}, {}]\n\n[volume]\npath = \"{}\"\ndensity_scale = {density:.1}\n\
         albedo = [{albedo:.1}, {albedo:.1}, {albedo:.1}]\n\n{render}[output]\nhalf = false\n",
        res[0],
        res[1],
        cache.display(),
    )
}

/// [`render_process`]: its image (RGB) and the render stage's seconds.
pub fn render_rgb(dir: &Path, text: &str, overrides: &[&str]) -> (Vec<[f32; 3]>, f64) {
    let stats = render_process(dir, text, overrides);
    let seconds = stats["timings"]["render"].as_f64().unwrap_or(f64::NAN);
    (exr_rgb::read_exr_rgb(&dir.join("out.exr")).2, seconds)
}
