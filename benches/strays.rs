//! Stray voxels' memory: mantaflow64 frame 12 alone, then with N density voxels of 0.5 a
//! thousand voxels apart beside it (a cube lattice starting past the domain), each rendered
//! by a `pyrolight render` process (64×48, 1 spp, density ×4, albedo 0.8, the defaults) and
//! baked by a `pyrolight bake` process: peak memory from `--stats` and `/usr/bin/time`'s
//! maximum resident size, the frame's estimate (printed where a tiny `render.memory_limit`
//! refuses it), and the wall time. Per stray voxel: (peak − peak alone) / N.
//!
//! Writes `target/bench-reports/strays.md`. Run: `cargo bench --bench strays` (N = 200 and
//! 2000; `STRAYS=20000` for one more row, minutes of illumination).

#[path = "support/mod.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use pyrolight::vdb::{read_float_grids, write_fixture, CacheFile, FixtureGrid};

/// The frame's float grids as fixtures (every stored voxel that is not the background), with
/// `strays` density voxels of 0.5 added.
fn write_cache(source: &Path, out: &Path, strays: usize) {
    let names: Vec<String> = ["density", "flame", "temperature"].iter().map(|s| s.to_string()).collect();
    let raw = read_float_grids(&CacheFile::new(source), &names).unwrap();
    let side = (strays as f64).cbrt().ceil() as i32;
    let grids: Vec<FixtureGrid> = raw
        .iter()
        .map(|g| {
            let mut voxels: Vec<([i32; 3], f32)> = Vec::new();
            for (leaf, values) in g.leaf_origins.iter().zip(g.leaf_values.chunks(512)) {
                for (n, &v) in values.iter().enumerate() {
                    if v != g.background {
                        let l = [(n >> 6) as i32, ((n >> 3) & 7) as i32, (n & 7) as i32];
                        voxels.push(([leaf[0] + l[0], leaf[1] + l[1], leaf[2] + l[2]], v));
                    }
                }
            }
            if g.name == "density" {
                voxels.extend((0..strays as i32).map(|n| {
                    let (i, j, k) = (n % side, (n / side) % side, n / (side * side));
                    ([100 + 1000 * i, 1000 * j, 1000 * k], 0.5)
                }));
            }
            let voxel_size = g.world_from_index[0];
            FixtureGrid { name: g.name.clone(), background: g.background, voxel_size, voxels, ..Default::default() }
        })
        .collect();
    write_fixture(&CacheFile::new(out), &grids).unwrap();
}

/// Peak MiB (`--stats`), maximum resident MiB and seconds of one process.
fn measure(mut cmd: Command, stats: &Path) -> (f64, f64, f64) {
    let _ = std::fs::remove_file(stats);
    let time_file = stats.with_extension("time");
    let mut timed = Command::new("/usr/bin/time");
    timed.arg("-f").arg("%M").arg("-o").arg(&time_file).arg(cmd.get_program()).args(cmd.get_args());
    cmd = timed;
    let t = Instant::now();
    let out = cmd.output().unwrap();
    let seconds = t.elapsed().as_secs_f64();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let line = std::fs::read_to_string(stats).unwrap();
    let v: serde_json::Value = serde_json::from_str(line.lines().last().unwrap()).unwrap();
    let peak = v["peak_memory_bytes"].as_f64().unwrap() / (1024.0 * 1024.0);
    let rss_kib: f64 = std::fs::read_to_string(&time_file).unwrap().trim().parse().unwrap();
    (peak, rss_kib / 1024.0, seconds)
}

/// The estimate printed where a tiny memory limit refuses the frame, in MiB.
fn estimate(scene: &Path) -> f64 {
    let out = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .arg("render")
        .arg(scene)
        .args(["-q", "--set", "render.memory_limit=0.000001", "-o"])
        .arg(scene.with_extension("exr"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    let tail = e.split("would need about ").nth(1).unwrap_or_else(|| panic!("no estimate in: {e}"));
    pyrolight::render::parse_bytes(tail).unwrap_or_else(|| panic!("no size in: {tail}")) / (1024.0 * 1024.0)
}

fn main() {
    let data = support::shared_data();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-strays");
    std::fs::create_dir_all(&dir).unwrap();
    let source = data.join("mantaflow64/explosion.0012.vdb");
    let mut counts = vec![0usize, 200, 2000];
    if let Some(n) = std::env::var("STRAYS").ok().and_then(|s| s.parse().ok()) {
        counts.push(n);
    }
    let mut report = String::from(
        "# Stray voxels' memory\n\nmantaflow64 frame 12 (64×48, 1 spp, density ×4, albedo 0.8) with N density voxels of 0.5 \
         1000 voxels apart; `cargo bench --bench strays`. Peak: the frame's `--stats` peak; RSS: `/usr/bin/time`'s \
         maximum resident size; per stray: (peak − peak with none) / N.\n\n\
         | N | render peak MiB | render RSS MiB | estimate MiB | KiB a stray (render) | render s | bake peak MiB | KiB a stray (bake) | bake s |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    let mut alone: Option<(f64, f64)> = None;
    for &n in &counts {
        let cache: PathBuf = dir.join(format!("strays_{n}.vdb"));
        write_cache(&source, &cache, n);
        let scene = dir.join(format!("strays_{n}.toml"));
        let text = format!(
            "[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 40.0\nresolution = [64, 48]\n\n\
             [volume]\npath = \"{}\"\ndensity_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[render]\nspp = 1\n\n\
             [output]\nhalf = false\n",
            cache.display()
        );
        std::fs::write(&scene, text).unwrap();
        let stats = dir.join(format!("strays_{n}.jsonl"));
        let mut render = Command::new(env!("CARGO_BIN_EXE_pyrolight"));
        render.arg("render").arg(&scene).args(["-q", "--force", "-o"]).arg(dir.join(format!("strays_{n}.exr")));
        render.arg("--stats").arg(&stats);
        let (r_peak, r_rss, r_s) = measure(render, &stats);
        let mut bake = Command::new(env!("CARGO_BIN_EXE_pyrolight"));
        bake.arg("bake").arg(&scene).args(["-q", "--force", "-o"]).arg(dir.join(format!("strays_{n}.bake.vdb")));
        bake.arg("--stats").arg(&stats);
        let (b_peak, _, b_s) = measure(bake, &stats);
        let est = estimate(&scene);
        let (r0, b0) = *alone.get_or_insert((r_peak, b_peak));
        let per = |peak: f64, base: f64| {
            if n == 0 {
                "—".to_string()
            } else {
                format!("{:.0}", (peak - base) * 1024.0 / n as f64)
            }
        };
        report.push_str(&format!(
            "| {n} | {r_peak:.0} | {r_rss:.0} | {est:.0} | {} | {r_s:.1} | {b_peak:.0} | {} | {b_s:.1} |\n",
            per(r_peak, r0),
            per(b_peak, b0)
        ));
        println!("{n} strays done");
    }
    support::write_report("strays", &report);
}
