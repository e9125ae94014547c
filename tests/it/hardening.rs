//! Hostile but fair inputs (issue: never destroy a user's files, never crash on a valid cache,
//! never print a wrong image silently): every case runs the real binary and checks the exit
//! code, the message, and that no input changed and no file was left behind.

use crate::common;

use crate::common::{listing, stderr};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use pyrolight::vdb::{write_fixture, write_vector_fixture, CacheFile, FixtureGrid};

fn pyrolight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pyrolight"))
}

fn run(args: &[&str], scene: &Path) -> Output {
    pyrolight().arg("render").arg(scene).args(["-q"]).args(args).output().unwrap()
}

fn scene_for(dir: &Path, cache: &str, extra: &str) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [24, 16]\n\n\
             [volume]\npath = \"{cache}\"\ndensity_scale = 4.0\n\n[render]\nspp = 1\n\n{extra}"
        ),
    )
    .unwrap();
    scene
}

fn grid(name: &str, voxel_size: f64, voxels: Vec<([i32; 3], f32)>) -> FixtureGrid {
    FixtureGrid { name: name.into(), voxel_size, voxels, ..Default::default() }
}

#[test]
fn outputs_never_replace_inputs_devices_or_each_other() {
    let dir = common::scratch("hardening_outputs");
    let scene = common::small_scene(&dir, "");
    let cache = dir.join("small.0007.vdb");
    let before = std::fs::read(&cache).unwrap();
    let scene_text = std::fs::read(&scene).unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec!["-o".into(), cache.display().to_string()],
        vec!["--set".into(), "output.png=small.0007.vdb".into()],
        vec!["-o".into(), scene.display().to_string()],
        vec!["-o".into(), "/dev/null".into()],
        vec!["-o".into(), "/dev/full".into()],
        vec!["--set".into(), "output.png=out/small.exr".into()],
        vec!["-o".into(), dir.join("out.png").display().to_string()],
    ];
    for args in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&a, &scene);
        assert_eq!(o.status.code(), Some(5), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("output."), "{args:?}: {}", stderr(&o));
    }
    // A symbolic link named .exr pointing at the cache, and one pointing at a device.
    std::os::unix::fs::symlink(&cache, dir.join("link.exr")).unwrap();
    std::os::unix::fs::symlink("/dev/null", dir.join("null.exr")).unwrap();
    for l in ["link.exr", "null.exr"] {
        let o = run(&["-o", dir.join(l).to_str().unwrap()], &scene);
        assert_eq!(o.status.code(), Some(5), "{l}: {}", stderr(&o));
    }
    // A frame range whose output pattern is the cache pattern destroys nothing.
    let o =
        run(&["--frames", "7", "--set", "volume.path=small.####.vdb", "--set", "output.path=small.####.vdb"], &scene);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    let o = run(
        &[
            "--frames",
            "7",
            "--set",
            "volume.path=small.####.vdb",
            "--set",
            "output.path=small.####.exr",
            "--set",
            "output.png=small.####.vdb",
        ],
        &scene,
    );
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert_eq!(std::fs::read(&cache).unwrap(), before, "the cache is untouched");
    assert_eq!(std::fs::read(&scene).unwrap(), scene_text, "the scene file is untouched");
    for dev in ["/dev/null", "/dev/full"] {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::metadata(dev).unwrap().file_type().is_char_device(), "{dev} is still a device");
    }
    // An output path that is a directory fails at once, before any rendering.
    std::fs::create_dir_all(dir.join("taken.exr")).unwrap();
    let o =
        pyrolight().arg("render").arg(&scene).args(["-o", dir.join("taken.exr").to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(5));
    assert!(stderr(&o).contains("a directory") && !stderr(&o).contains("render:"), "{}", stderr(&o));
    assert_eq!(listing(&dir), ["link.exr", "null.exr", "out", "scene.toml", "small.0007.vdb", "taken.exr"]);
    assert!(listing(&dir.join("out")).is_empty());
}

/// Peak resident memory the render reports on stderr, in MiB.
fn reported_peak_mib(o: &Output) -> f64 {
    let e = stderr(o);
    let tail = e.split("peak memory ").nth(1).unwrap_or_else(|| panic!("no peak memory in: {e}"));
    let mut parts = tail.split_whitespace();
    let v: f64 = parts.next().unwrap().parse().unwrap();
    match parts.next().unwrap().trim_end_matches(',') {
        "KiB" => v / 1024.0,
        "MiB" => v,
        "GiB" => v * 1024.0,
        u => panic!("unit {u}"),
    }
}

#[test]
fn voxels_far_apart_cost_memory_of_the_voxels_not_the_box() {
    let dir = common::scratch("hardening_far");
    // Two emissive, dense voxels 10⁶ voxels apart on the diagonal, and 100 000 apart.
    for (name, far) in [("far.vdb", 1_000_000), ("near.vdb", 100_000)] {
        let f = [far, far, far];
        let density = grid("density", 0.05, vec![([40, 40, 30], 0.8), (f, 0.8)]);
        let flame = grid("flame", 0.05, vec![([40, 40, 30], 0.9), (f, 0.9)]);
        write_fixture(&CacheFile::new(dir.join(name)), &[density, flame]).unwrap();
    }
    for name in ["far.vdb", "near.vdb"] {
        let scene = scene_for(&dir, name, "[output]\npath = \"far.exr\"\n");
        let o = pyrolight().arg("render").arg(&scene).arg("-q").output().unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let peak = reported_peak_mib(&o);
        assert!(peak < 100.0, "{name}: peak memory {peak:.1} MiB");
        let o = pyrolight().args(["lights", "--json", "--shadows"]).arg(dir.join(name)).output().unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
    }
}

/// The memory estimate a refused render printed ("would need about 1.2 GiB"), in MiB.
fn estimated_mib(o: &Output) -> f64 {
    let e = stderr(o);
    let tail = e.split("would need about ").nth(1).unwrap_or_else(|| panic!("no estimate in: {e}"));
    pyrolight::render::parse_bytes(tail).unwrap_or_else(|| panic!("no size in: {tail}")) / (1024.0 * 1024.0)
}

#[test]
fn stray_voxels_cost_kilobytes_each_and_the_estimate_bounds_them() {
    let dir = common::scratch("hardening_stray");
    // A small fire in its smoke, and beside it 100 stray voxels of smoke 100 voxels apart.
    let ball = |v: f32| -> Vec<([i32; 3], f32)> {
        let r = -3..=3;
        r.clone()
            .flat_map(|i| r.clone().flat_map(move |j| (-3..=3).map(move |k| ([40 + i, 40 + j, 30 + k], v))))
            .collect()
    };
    let strays: Vec<([i32; 3], f32)> =
        (0..100).map(|n| ([100 + 100 * (n % 10), 100 + 100 * (n / 10), 100], 0.5)).collect();
    let smoke = grid("density", 0.05, ball(0.5));
    let fire = grid("flame", 0.05, ball(0.9));
    write_fixture(&CacheFile::new(dir.join("alone.vdb")), &[smoke.clone(), fire.clone()]).unwrap();
    let stray_smoke = FixtureGrid { voxels: [ball(0.5), strays].concat(), ..smoke };
    write_fixture(&CacheFile::new(dir.join("stray.vdb")), &[stray_smoke, fire]).unwrap();
    let lighting = "[lighting]\nalpha = 1.0\n\n[output]\npath = \"out.exr\"\n";
    let peak = |cache: &str| {
        let o = run(&[], &scene_for(&dir, cache, lighting));
        assert!(o.status.success(), "{cache}: {}", stderr(&o));
        reported_peak_mib(&o)
    };
    let (alone, stray) = (peak("alone.vdb"), peak("stray.vdb"));
    let per_voxel_kib = (stray - alone).max(0.0) * 1024.0 / 100.0;
    // About 160 KiB: a block in each structure that holds the voxel, up to eight where its
    // filtered spread crosses block corners; the march's eight candidate bricks allocated
    // before the empty ones were dropped took about 300.
    assert!(per_voxel_kib < 256.0, "{per_voxel_kib:.1} KiB a stray voxel ({alone:.1} → {stray:.1} MiB)");
    // The estimate, printed where a tiny limit refuses the frame, bounds what the stray voxels
    // took (the frame's estimate leaves out the process's own tens of MiB).
    let o = run(&["--set", "render.memory_limit=0.000001"], &scene_for(&dir, "stray.vdb", lighting));
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("stray voxels"), "{}", stderr(&o));
    let estimate = estimated_mib(&o);
    assert!(estimate >= stray - alone, "estimated {estimate:.1} MiB, the strays took {:.1} MiB", stray - alone);
}

#[test]
fn a_deep_image_too_large_for_memory_is_refused_before_work() {
    let dir = common::scratch("hardening_deep");
    let scene = common::small_scene(&dir, "");
    let t = std::time::Instant::now();
    let o = run(&["--res", "4096x4096", "--set", "output.deep_samples=1024", "--set", "render.memory_limit=8"], &scene);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("deep image") && stderr(&o).contains("GiB"), "{}", stderr(&o));
    assert!(t.elapsed().as_secs_f64() < 20.0, "refused only after {:?}", t.elapsed());
    // Without the deep image the same frame fits (its estimate, printed under a tiny limit).
    let o = run(&["--res", "4096x4096", "--set", "render.memory_limit=0.000001"], &scene);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(!stderr(&o).contains("deep image") && estimated_mib(&o) < 8.0 * 1024.0, "{}", stderr(&o));
    assert!(listing(&dir.join("out")).is_empty());
}

#[test]
fn a_huge_active_tile_is_refused_with_numbers_not_a_crash() {
    let dir = common::scratch("hardening_tile");
    // One active 4096³ tile of flame (68 G voxels) in a file of a few KB.
    let flame = FixtureGrid {
        name: "flame".into(),
        voxel_size: 0.05,
        tiles: vec![([0, 0, 0], 0.5)],
        tile_size: 4096,
        ..Default::default()
    };
    let density = grid("density", 0.05, vec![([1, 1, 1], 0.5)]);
    let cache = dir.join("tile.vdb");
    write_fixture(&CacheFile::new(&cache), &[density, flame]).unwrap();
    assert!(std::fs::metadata(&cache).unwrap().len() < 100_000);
    let o = pyrolight().args(["info", "--json"]).arg(&cache).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = scene_for(&dir, "tile.vdb", "[output]\npath = \"tile.exr\"\n");
    let o = run(&[], &scene);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("GiB") || stderr(&o).contains("TiB"), "{}", stderr(&o));
    let o = pyrolight().args(["lights"]).arg(&cache).output().unwrap();
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert_eq!(listing(&dir), ["scene.toml", "tile.vdb"]);
}

#[test]
fn runaway_settings_are_refused_before_work_with_the_estimate() {
    let dir = common::scratch("hardening_runaway");
    let scene = common::small_scene(&dir, "");
    let cases: [&[&str]; 3] = [
        &["--res", "16384x16384", "--set", "render.memory_limit=8"],
        &["--set", "render.step=1e-9"],
        &["--spp", "4294967295"],
    ];
    for args in cases {
        let t = std::time::Instant::now();
        let o = run(args, &scene);
        assert_eq!(o.status.code(), Some(6), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("refused") && e.contains("about") && e.contains("--force"), "{args:?}: {e}");
        assert!(t.elapsed().as_secs_f64() < 20.0, "{args:?} refused only after {:?}", t.elapsed());
    }
    assert!(listing(&dir.join("out")).is_empty());
}

#[test]
fn wrong_or_missing_grids_are_named() {
    let dir = common::scratch("hardening_grids");
    let ball = |v: f32| -> Vec<([i32; 3], f32)> {
        let mut out = Vec::new();
        for i in -3..=3 {
            for j in -3..=3 {
                for k in -3..=3 {
                    out.push(([40 + i, 40 + j, 30 + k], v));
                }
            }
        }
        out
    };
    // NaN background of the density grid.
    let mut d = grid("density", 0.05, ball(0.5));
    d.background = f32::NAN;
    write_fixture(&CacheFile::new(dir.join("nanbg.vdb")), &[d, grid("flame", 0.05, ball(0.9))]).unwrap();
    // A vec3 grid named density.
    write_vector_fixture(&CacheFile::new(dir.join("vec3_density.vdb")), "density").unwrap();
    // No grids at all; no flame; no density.
    write_fixture(&CacheFile::new(dir.join("empty.vdb")), &[]).unwrap();
    write_fixture(&CacheFile::new(dir.join("smoke.vdb")), &[grid("density", 0.05, ball(0.5))]).unwrap();
    write_fixture(&CacheFile::new(dir.join("fire.vdb")), &[grid("flame", 0.05, ball(0.9))]).unwrap();
    // A flame value so large that the emission overflows 32-bit floats.
    write_fixture(
        &CacheFile::new(dir.join("hot.vdb")),
        &[grid("density", 0.05, ball(0.5)), grid("flame", 0.05, ball(1e30))],
    )
    .unwrap();
    let expect = |cache: &str, code: i32, words: &[&str]| {
        let scene = scene_for(&dir, cache, "[output]\npath = \"out.exr\"\n");
        let o = run(&[], &scene);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(code), "{cache}: {e}");
        for w in words {
            assert!(e.contains(w), "{cache}: '{w}' not in: {e}");
        }
        if code != 0 {
            assert!(!dir.join("out.exr").exists() && !dir.join("out.png").exists(), "{cache}: output left");
        }
        let _ = std::fs::remove_file(dir.join("out.exr"));
        let _ = std::fs::remove_file(dir.join("out.png"));
    };
    expect("nanbg.vdb", 3, &["nanbg.vdb", "'density'", "background"]);
    expect("vec3_density.vdb", 3, &["'density'", "vec3s", "float"]);
    expect("empty.vdb", 3, &["empty.vdb", "nothing to render", "density"]);
    expect("smoke.vdb", 0, &["warning", "smoke.vdb", "no flame grid", "flame, flames, fire"]);
    expect("fire.vdb", 0, &["warning", "fire.vdb", "no density grid", "emission only"]);
    expect("hot.vdb", 7, &["not a finite value", "overflows"]);
}

#[test]
fn frame_patterns_need_frames_and_frames_are_named_as_given() {
    let dir = common::scratch("hardening_frames");
    let scene = common::small_scene(&dir, "");
    let o = run(&["--set", "volume.path=small.{frame:04}.vdb", "-o", "x.exr"], &scene);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--frames"), "{}", stderr(&o));
    let out = dir.join("out/f.####.exr");
    let o = run(&["--frames=-3", "--set", "volume.path=small.####.vdb", "-o", out.to_str().unwrap()], &scene);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("small.-003.vdb (frame -3)"), "{}", stderr(&o));
    // A padding no file system can name is a scene error (exit 4, the key named) or,
    // from -o, a usage error (exit 2) — never a panic; a width that is not digits is refused.
    let frames = ["--frames", "7", "--set", "volume.path=small.{frame:04}.vdb"];
    for (set, key) in [
        ("output.path=out/o.{frame:0999999999}.exr", "output.path"),
        ("output.path=out/o.%0999999999d.exr", "output.path"),
        ("output.png=out/o.{frame:x}.png", "output.png"),
    ] {
        let o = run(&[&frames[..], &["--set", set]].concat(), &scene);
        assert_eq!(o.status.code(), Some(4), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(key) && !stderr(&o).contains("panicked"), "{set}: {}", stderr(&o));
    }
    let hashes = dir.join(format!("out/o.{}.exr", "#".repeat(70_000)));
    let o = run(&[&frames[..], &["-o", hashes.to_str().unwrap()]].concat(), &scene);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("pads to 70000 digits"), "{}", &stderr(&o)[..200.min(stderr(&o).len())]);
    assert_eq!(listing(&dir.join("out")), Vec::<String>::new(), "nothing written");
    // An output pattern without --frames is refused as the cache's is, not written literally.
    let o = run(&["--set", "output.path=out/o.{frame:04}.exr"], &scene);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("output.path 'out/o.{frame:04}.exr' has a frame pattern"), "{}", stderr(&o));
    let o = run(&["--method", "bogus"], &scene);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = run(&["--placement", "everywhere"], &scene);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn l_min_above_the_top_level_is_a_warning() {
    let dir = common::scratch("hardening_lmin");
    let scene = common::small_scene(&dir, "");
    let o = run(&["--set", "lighting.l_min=25"], &scene);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning") && stderr(&o).contains("l_min 25"), "{}", stderr(&o));
}

#[test]
fn a_signal_during_the_write_leaves_no_temporary_file() {
    let dir = common::scratch("hardening_signal");
    // Emission only at a large size: rendering is quick, the float EXR write takes a while.
    let scene = common::small_scene(&dir, "[lighting]\nscattering = false\n");
    let out = dir.join("out");
    let mut interrupted = 0;
    for (n, sig) in [(0, "TERM"), (1, "INT"), (2, "TERM")] {
        let mut child = pyrolight()
            .arg("render")
            .arg(&scene)
            .args([
                "-q",
                "--res",
                "1600x1000",
                "--spp",
                "1",
                "--set",
                "output.half=false",
                "--set",
                "output.compression=zips",
            ])
            .args(["-o", out.join(format!("s{n}.exr")).to_str().unwrap()])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for a temporary file to appear, then signal.
        let t = std::time::Instant::now();
        let mut seen = false;
        while t.elapsed().as_secs() < 60 {
            if listing(&out).iter().any(|f| f.starts_with(&format!(".s{n}.exr.tmp-"))) {
                seen = true;
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        assert!(seen, "no temporary file seen");
        Command::new("kill").args([&format!("-{sig}"), &child.id().to_string()]).status().unwrap();
        let o = child.wait_with_output().unwrap();
        let want = if sig == "TERM" { 143 } else { 130 };
        let left = listing(&out);
        assert!(left.iter().all(|f| !f.contains(".tmp-")), "left behind: {left:?}");
        if o.status.code() == Some(want) {
            interrupted += 1;
            assert!(!left.contains(&format!("s{n}.exr")), "{left:?}");
        } else {
            // The write finished before the signal arrived: then both files are complete.
            assert_eq!(o.status.code(), Some(0), "{:?}: {}", o.status, stderr(&o));
            assert!(left.contains(&format!("s{n}.exr")) && left.contains(&format!("s{n}.png")), "{left:?}");
        }
    }
    assert!(interrupted >= 1, "no run was interrupted during its write");
}

/// A render whose stderr reader has gone away (a pipe into `head`, a wrapper that exited) still
/// stops on SIGTERM with 143: the handler's message cannot be written, and that must not keep
/// the process running (it used to: the message's panic killed the signal thread).
#[test]
fn a_signal_stops_a_render_whose_stderr_is_closed() {
    let dir = common::scratch("hardening_signal_closed_stderr");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        format!("[volume]\npath = \"{}\"\n\n[render]\nmethod = \"reference\"\n", common::bundled_frame().display()),
    )
    .unwrap();
    let mut child = pyrolight()
        .arg("render")
        .arg(&scene)
        .args(["--res", "32x24", "-o"])
        .arg(dir.join("out.exr"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Read the first line (the reference's estimate), then close the reading end, as
    // `pyrolight render … 2>&1 | head -1` does: every later write to stderr fails.
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    std::io::BufRead::read_line(&mut err, &mut first).unwrap();
    assert!(first.starts_with("reference:"), "{first}");
    drop(err);
    // The reference of the bundled frame takes minutes: it is running when the signal arrives.
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(child.try_wait().unwrap().is_none(), "the render ended before the signal");
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t.elapsed().as_secs() > 20 {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    if status.is_none() {
        let _ = child.kill();
    }
    assert_eq!(status.and_then(|s| s.code()), Some(143), "still running 20 s after SIGTERM");
    assert!(!dir.join("out.exr").exists());
}

/// `pyrolight info … | head -1`: a reader that has gone ends the process quietly with 141
/// (128 + SIGPIPE), not with a panic's backtrace.
#[test]
fn a_closed_stdout_pipe_ends_a_command_quietly_with_141() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .arg("info")
        .arg(common::bundled_frame())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end before the command has read the cache and printed anything.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// An error message to a closed stderr is dropped; the exit code still says what happened.
#[test]
fn a_closed_stderr_keeps_the_exit_code() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .args(["info", "/no/such/file.0001.vdb"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    assert_eq!(child.wait().unwrap().code(), Some(3));
}

/// Seconds in a refusal's "would take about 43.4 s" (any unit `format_seconds` prints).
fn refused_seconds(o: &Output) -> f64 {
    let e = stderr(o);
    let rest = e.split("would take about ").nth(1).unwrap_or_else(|| panic!("no estimate: {e}"));
    let mut words = rest.split_whitespace();
    let value: f64 = words.next().unwrap().parse().unwrap();
    let unit = words.next().unwrap();
    value
        * match unit.trim_end_matches(',') {
            "s" => 1.0,
            "min" => 60.0,
            "h" => 3600.0,
            "days" => 86400.0,
            "years" => 3.156e7,
            u => panic!("unit {u}: {e}"),
        }
}

/// The path tracer's estimate follows the collisions its paths make (pilot
/// paths before the frame), so `render.time_limit` refuses a density no path gets through;
/// once said `--force`, such a render still stops at once on a signal (its free paths
/// advance even where σ̄ is beyond a float's precision, which once hung it).
#[test]
fn the_path_tracer_estimate_follows_the_density_and_a_signal_stops_it() {
    let dir = common::scratch("hardening_pathtrace");
    let scene = common::small_scene(&dir, "");
    let pt = ["--method", "pathtrace", "--spp", "4", "--set", "render.time_limit=1e-12"];
    let estimate = |scale: &str| {
        let o = run(&[&pt[..], &["--set", &format!("volume.density_scale={scale}")]].concat(), &scene);
        assert_eq!(o.status.code(), Some(6), "{scale}: {}", stderr(&o));
        assert!(stderr(&o).contains("path tracing"), "{}", stderr(&o));
        refused_seconds(&o)
    };
    let (thin, dense, denser) = (estimate("1"), estimate("1e3"), estimate("1e5"));
    assert!(thin < dense && 20.0 * dense < denser, "×1 {thin} s, ×1e3 {dense} s, ×1e5 {denser} s");
    // At the default limit (24 h), 1e30 is refused before any work.
    let o = run(&["--method", "pathtrace", "--set", "volume.density_scale=1e30"], &scene);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("years"), "{}", stderr(&o));
    let mut child = pyrolight()
        .arg("render")
        .arg(&scene)
        .args(["-q", "--force", "--method", "pathtrace", "--set", "volume.density_scale=1e30"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "the render ended before the signal");
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t.elapsed().as_secs() > 20 {
            let _ = child.kill();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(status.and_then(|s| s.code()), Some(130), "still running 20 s after SIGINT");
    assert!(listing(&dir.join("out")).is_empty());
}

/// `lights` checks its flags by the rules `render` checks the same
/// settings by (it printed NaN and infinite tables with exit 0), `info` shows a background
/// `render` refuses, and no stage time is negative (`-0.00 s`).
#[test]
fn lights_refuses_what_render_refuses_and_info_shows_a_bad_background() {
    let dir = common::scratch("hardening_lights_flags");
    let scene = common::small_scene(&dir, "");
    let cache = dir.join("small.0007.vdb");
    for (flag, value, key) in [
        ("--alpha", "0", "lighting.alpha"),
        ("--alpha", "NaN", "lighting.alpha"),
        ("--intensity", "inf", "volume.emission.intensity"),
        ("--top-level", "31", "lighting.top_level"),
        ("--density-scale", "-1", "volume.density_scale"),
    ] {
        let o = pyrolight().arg("lights").arg(&cache).arg(format!("{flag}={value}")).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("{flag}: ")), "{flag} {value}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{flag} {value}: no table");
        let o = run(&["--set", &format!("{key}={}", value.to_lowercase())], &scene);
        assert_eq!(o.status.code(), Some(4), "render refuses {key} = {value} too: {}", stderr(&o));
    }
    let o = pyrolight().arg("lights").arg(&cache).args(["--alpha", "3"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // A NaN background: `render` refuses the grid, `info` says so beside its row.
    let nan = dir.join("nan_background.vdb");
    let mut g = grid("density", 0.1, vec![([0, 0, 0], 1.0)]);
    g.background = f32::NAN;
    write_fixture(&CacheFile::new(&nan), &[g]).unwrap();
    let o = pyrolight().arg("info").arg(&nan).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && out.contains("background: NaN"), "{out}{}", stderr(&o));
    let o = pyrolight()
        .args(["render", "-q"])
        .arg(&scene)
        .args(["--set", &format!("volume.path={}", nan.display())])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("background value is NaN"), "{}", stderr(&o));
    // Every stage time of a scattering frame is ≥ 0 and not −0.
    let s = pyrolight::scene::SceneFile::load(&scene, &[]).unwrap();
    let timings = common::render_on(&s, 1).timings;
    for (stage, secs) in timings.rows() {
        assert!(secs >= 0.0 && secs.is_sign_positive(), "{stage}: {secs}");
    }
}

/// Settings the method ignores are said once per run, before the frames (judged once,
/// in the scene), not once per frame of a batch.
#[test]
fn an_ignored_setting_is_warned_once_per_batch() {
    let dir = common::scratch("hardening_warn_once");
    let scene = common::small_scene(&dir, "[lighting]\nbounces = 2\n");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &scene,
        text.replace("small.0007.vdb", "small.{frame:04}.vdb").replace("out/small.exr", "out/s.####.exr"),
    )
    .unwrap();
    std::fs::copy(dir.join("small.0007.vdb"), dir.join("small.0008.vdb")).unwrap();
    std::fs::copy(dir.join("small.0007.vdb"), dir.join("small.0009.vdb")).unwrap();
    for (method, phrase) in [
        (&["--method", "manylight"][..], "lighting.bounces is ignored"),
        (&["--placement", "sample", "--res", "8x6"][..], "lighting.bounces needs lighting.placement"),
    ] {
        let o = run(&[method, &["--frames", "7-9"]].concat(), &scene);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(stderr(&o).matches(phrase).count(), 1, "{method:?}: {}", stderr(&o));
    }
    let o = run(&["--frames", "7-9"], &scene);
    assert!(!stderr(&o).contains("warning"), "the defaults warn of nothing: {}", stderr(&o));
}
