//! Shots on a render farm: frame specs and path tokens through the CLI, per-frame
//! isolation and its exit codes, chunks of a shot lighting the same, `--skip-existing`,
//! `--stats`, the progress dialects, and a signal in the middle of a batch. Every case runs the
//! real binary.

use crate::common;

use crate::common::{listing, stderr};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn pyrolight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pyrolight"))
}

fn render(scene: &Path, args: &[&str]) -> Output {
    pyrolight().arg("render").arg(scene).args(args).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The small scene as a sequence: `small.{frame:04}.vdb` → `out/small.####.exr`, with the
/// cache copied to each of `frames`. Tiny resolution and one sample: renders in milliseconds.
fn sequence(name: &str, frames: &[i64], extra: &str) -> (PathBuf, PathBuf) {
    let dir = common::scratch(name);
    let scene = common::small_scene(&dir, extra);
    let text = std::fs::read_to_string(&scene).unwrap();
    let text = text
        .replace("small.0007.vdb", "small.{frame:04}.vdb")
        .replace("out/small.exr", "out/small.####.exr")
        .replace("resolution = [48, 32]", "resolution = [24, 16]")
        .replace("spp = 2", "spp = 1");
    std::fs::write(&scene, text).unwrap();
    for &f in frames {
        if f != 7 {
            std::fs::copy(dir.join("small.0007.vdb"), dir.join(format!("small.{f:04}.vdb"))).unwrap();
        }
    }
    if !frames.contains(&7) {
        std::fs::remove_file(dir.join("small.0007.vdb")).unwrap();
    }
    (dir, scene)
}

fn exrs(dir: &Path) -> Vec<String> {
    listing(&dir.join("out")).into_iter().filter(|f| f.ends_with(".exr")).collect()
}

#[test]
fn one_missing_frame_fails_alone_and_stats_say_so() {
    let (dir, scene) = sequence("farm_missing", &[1, 2, 4, 5], "");
    // A corrupt cache too: frame 4 is cut to its first bytes.
    let four = dir.join("small.0004.vdb");
    let bytes = std::fs::read(&four).unwrap();
    std::fs::write(&four, &bytes[..bytes.len() / 3]).unwrap();
    let stats = dir.join("stats.jsonl");
    let o = render(&scene, &["-q", "--frames", "1-5", "--stats", stats.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(8), "{err}");
    assert_eq!(exrs(&dir), ["small.0001.exr", "small.0002.exr", "small.0005.exr"], "{err}");
    assert!(err.contains("pyrolight: error: frame 3: ") && err.contains("small.0003.vdb (frame 3)"), "{err}");
    assert!(err.contains("pyrolight: error: frame 4: ") && err.contains("small.0004.vdb (frame 4)"), "{err}");
    assert!(err.contains("2 of 5 frames failed: 3, 4"), "{err}");
    // One JSON line per frame, in order, with the status and what the frame produced.
    let text = std::fs::read_to_string(&stats).unwrap();
    let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5, "{text}");
    let status: Vec<&str> = lines.iter().map(|l| l["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["ok", "ok", "failed", "failed", "ok"]);
    let ok = &lines[0];
    assert_eq!(ok["frame"], 1);
    assert!(ok["cache"].as_str().unwrap().ends_with("small.0001.vdb"));
    assert!(ok["lights"].as_u64().unwrap() > 0 && ok["cache_voxels"].as_u64().unwrap() > 0, "{ok}");
    assert!(ok["timings"]["render"].as_f64().unwrap() > 0.0 && ok["timings"]["write"].as_f64().unwrap() > 0.0);
    assert!(ok["peak_memory_bytes"].as_f64().unwrap() > 1e6);
    assert_eq!(ok["settings"]["spp"], 1);
    assert_eq!(ok["settings"]["resolution"], serde_json::json!([24, 16]));
    assert_eq!(ok["settings"]["method"], "lgh");
    // The whole resolved scene too: what the summary leaves out is there.
    assert_eq!(ok["settings"]["bounces"], 2);
    assert_eq!(ok["settings"]["density_scale"], 4.0);
    assert_eq!(ok["scene"]["volume"]["albedo"], serde_json::json!([0.8, 0.8, 0.8]));
    assert_eq!(ok["scene"]["lighting"]["lattice_ms"], 1.0);
    assert!(ok["scene"]["volume"]["path"].as_str().unwrap().ends_with("small.0001.vdb"));
    assert_eq!(ok["version"], env!("CARGO_PKG_VERSION"));
    assert!(lines[2]["error"].as_str().unwrap().contains("small.0003.vdb"));
    assert_eq!(lines[2]["exit_code"], 3);
    // Every frame failing the same way exits with that failure's own code.
    let o = render(&scene, &["-q", "--frames", "20-21"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 of 2 frames failed: 20, 21"), "{}", stderr(&o));
    // Settings errors still fail before any frame.
    std::fs::remove_dir_all(dir.join("out")).unwrap();
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let o = render(&scene, &["-q", "--frames", "1-5", "--set", "render.spp=0"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let o = render(&scene, &["-q", "--frames", "1-5", "-o", dir.join("nowhere/x.####.exr").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert!(exrs(&dir).is_empty());
}

#[test]
fn frame_specs_tokens_and_offsets_through_the_cli() {
    let (dir, scene) = sequence("farm_specs", &[-2, -1, 7, 8, 10], "");
    // A bad spec is a usage error naming it.
    for spec in ["5-1", "1-5:0", "1-5x0", "a", "1,,2"] {
        let o = render(&scene, &["-q", "--frames", spec]);
        assert_eq!(o.status.code(), Some(2), "{spec}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("--frames '{spec}'")), "{spec}: {}", stderr(&o));
    }
    // A list with negatives, a step and a duplicate; Houdini and printf tokens.
    let out = dir.join("out/tok.%04d.exr");
    let o = render(
        &scene,
        &["-q", "--frames", "-2--1,7-10x3,7", "--set", "volume.path=small.$F4.vdb", "-o", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<String> = exrs(&dir);
    assert_eq!(names, ["tok.-001.exr", "tok.-002.exr", "tok.0007.exr", "tok.0010.exr"]);
    assert_eq!(stderr(&o).matches("wrote").count(), 4, "the duplicate 7 renders once");
    // Shot frames 1001-1002 read caches 7 and 8: outputs carry the shot frame.
    let o = render(&scene, &["-q", "--frames", "1001-1002", "--frame-offset", "-994", "--set", "output.png=\"\""]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("out/small.1001.exr").is_file() && dir.join("out/small.1002.exr").is_file());
    let o = render(&scene, &["-q", "--frames", "1003", "--frame-offset", "-994"]);
    assert_eq!(o.status.code(), Some(3));
    assert!(stderr(&o).contains("small.0009.vdb (frame 9)"), "the cache is named by its own frame: {}", stderr(&o));
    // Chunk frames must lie in the shot.
    let o = render(&scene, &["-q", "--frames", "7-8", "--shot-frames", "8-10"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("frame 7 is not in --shot-frames"), "{}", stderr(&o));
}

/// Every channel's samples of an EXR, as bits (half or float).
fn pixel_bits(path: &Path) -> Vec<(String, Vec<u32>)> {
    use exr::prelude::*;
    let image = read_all_flat_layers_from_file(path).unwrap();
    let mut out = Vec::new();
    for layer in &image.layer_data {
        for ch in &layer.channel_data.list {
            let bits: Vec<u32> = match &ch.sample_data {
                FlatSamples::F16(v) => v.iter().map(|h| h.to_bits() as u32).collect(),
                FlatSamples::F32(v) => v.iter().map(|f| f.to_bits()).collect(),
                FlatSamples::U32(v) => v.clone(),
            };
            out.push((ch.name.to_string(), bits));
        }
    }
    out
}

/// The hierarchy top level a render reports (`shot: … hierarchy top level N …`).
fn reported_top(o: &Output) -> usize {
    let e = stderr(o);
    let at = e.find("hierarchy top level ").unwrap_or_else(|| panic!("{e}"));
    e[at..].split_whitespace().nth(3).unwrap().parse().unwrap()
}

/// Renders the mantaflow64 frames `shot` as one batch into `whole/`, then as `chunks` (each
/// with `--shot-frames shot`) into `chunks/` and alone (without it) into `alone/`; returns the
/// top levels (whole, each chunk, each chunk alone).
fn render_shot(dir: &Path, data: &Path, shot: &str, chunks: &[&str]) -> (usize, Vec<usize>, Vec<usize>) {
    let scene = dir.join("shot.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nresolution = [32, 24]\n\n[volume]\npath = \"{}/mantaflow64/explosion.####.vdb\"\n\
             density_scale = 4.0\nalbedo = [0.8, 0.8, 0.8]\n\n[render]\nspp = 1\n\n\
             [output]\npath = \"whole/e.####.exr\"\npng = \"\"\nhalf = false\n",
            data.display()
        ),
    )
    .unwrap();
    for d in ["whole", "chunks", "alone"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    let whole = render(&scene, &["--progress", "plain", "--frames", shot]);
    assert!(whole.status.success(), "{}", stderr(&whole));
    let (mut with_shot, mut alone) = (Vec::new(), Vec::new());
    for chunk in chunks {
        for (out, tops, extra) in
            [("chunks", &mut with_shot, vec!["--shot-frames", shot]), ("alone", &mut alone, vec![])]
        {
            let o = dir.join(out).join("e.####.exr");
            let o = pyrolight()
                .arg("render")
                .arg(&scene)
                .args(["--progress", "plain", "--frames", chunk, "-o", o.to_str().unwrap()])
                .args(extra)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            tops.push(reported_top(&o));
        }
    }
    (reported_top(&whole), with_shot, alone)
}

#[test]
fn chunks_of_a_shot_light_the_same_as_the_whole_shot() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("farm_chunks");
    let (whole, chunks, alone) = render_shot(&dir, &data, "10-14", &["10-11", "12-14"]);
    assert_eq!(chunks, [whole, whole]);
    eprintln!("frames 10-14: top level {whole}; chunks alone {alone:?}");
    for f in 10..=14 {
        let name = format!("e.{f:04}.exr");
        let (a, b) = (pixel_bits(&dir.join("whole").join(&name)), pixel_bits(&dir.join("chunks").join(&name)));
        assert_eq!(a.len(), 14, "R G B A, 9 AOV channels (emission, scattering, multiple_scattering) and Z");
        assert!(a == b, "frame {f}: chunked pixels differ from the whole shot's");
    }
}

#[test]
fn a_chunk_alone_would_pop_at_the_boundary() {
    // Frames 5–6 alone need top level 3, frames 7–8 level 4: without --shot-frames the first
    // chunk lights differently from the whole shot; with it, identically.
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("farm_chunks_pop");
    let (whole, chunks, alone) = render_shot(&dir, &data, "5-8", &["5-6", "7-8"]);
    assert_eq!((whole, chunks.clone(), alone.clone()), (4, vec![4, 4], vec![3, 4]));
    for f in 5..=8 {
        let name = format!("e.{f:04}.exr");
        let whole = pixel_bits(&dir.join("whole").join(&name));
        assert!(whole == pixel_bits(&dir.join("chunks").join(&name)), "frame {f}");
        assert_eq!(whole == pixel_bits(&dir.join("alone").join(&name)), f >= 7, "frame {f} alone");
    }
}

#[test]
fn skip_existing_skips_complete_exrs_and_renders_truncated_ones() {
    let (dir, scene) = sequence("farm_skip", &[7, 8], "");
    let o = render(&scene, &["-q", "--frames", "7-8"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (good, cut) = (dir.join("out/small.0007.exr"), dir.join("out/small.0008.exr"));
    let whole = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &whole[..whole.len() - 100]).unwrap();
    assert!(pyrolight::output::check_complete_exr(&good).is_ok());
    assert!(pyrolight::output::check_complete_exr(&cut).is_err(), "a truncated EXR is not complete");
    let before = std::fs::metadata(&good).unwrap().modified().unwrap();
    let stats = dir.join("stats.jsonl");
    let o = render(&scene, &["-q", "--frames", "7-8", "--skip-existing", "--stats", stats.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("frame 7: skipped") && !err.contains("frame 7: wrote"), "{err}");
    assert!(err.contains("small.0008.exr: incomplete") && err.contains("frame 8: wrote"), "{err}");
    assert_eq!(std::fs::metadata(&good).unwrap().modified().unwrap(), before, "frame 7 untouched");
    assert_eq!(std::fs::read(&cut).unwrap().len(), whole.len());
    assert!(pyrolight::output::check_complete_exr(&cut).is_ok());
    let text = std::fs::read_to_string(&stats).unwrap();
    assert!(text.lines().next().unwrap().contains("\"status\":\"skipped\""), "{text}");
    // A missing preview is rendered again too.
    std::fs::remove_file(dir.join("out/small.0007.png")).unwrap();
    let o = render(&scene, &["-q", "--frames", "7-8", "--skip-existing"]);
    assert!(stderr(&o).contains("frame 7: wrote") && stderr(&o).contains("frame 8: skipped"), "{}", stderr(&o));
}

#[test]
fn skip_existing_checks_the_deep_exr_and_the_preview_whole() {
    let (dir, scene) = sequence("farm_skip_deep", &[7], "deep_samples = 4\n");
    let (exr, png, deep) =
        (dir.join("out/small.0007.exr"), dir.join("out/small.0007.png"), dir.join("out/small.0007.deep.exr"));
    let args = ["-q", "--frames", "7", "--skip-existing"];
    let o = render(&scene, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = std::fs::read(&deep).unwrap();
    assert!(pyrolight::output::check_complete_deep_exr(&deep).is_ok(), "a whole deep EXR is complete");
    // Cut anywhere, or never finished (OpenEXR fills the offset table last), it is not.
    let cut = dir.join("cut.deep.exr");
    for len in [whole.len() - 1, whole.len() * 3 / 4, whole.len() / 2, 400] {
        std::fs::write(&cut, &whole[..len]).unwrap();
        assert!(pyrolight::output::check_complete_deep_exr(&cut).is_err(), "cut at {len} of {}", whole.len());
    }
    let meta = exr::meta::MetaData::read_from_file(&deep, false).unwrap();
    let chunks = meta.headers[0].chunk_count;
    let mut unfinished = whole.clone();
    let table_start = find_offset_table(&whole, chunks);
    for b in &mut unfinished[table_start + 8 * (chunks - 1)..table_start + 8 * chunks] {
        *b = 0;
    }
    std::fs::write(&cut, &unfinished).unwrap();
    assert!(pyrolight::output::check_complete_deep_exr(&cut).is_err(), "a zero offset");
    std::fs::remove_file(&cut).unwrap();
    assert!(stderr(&render(&scene, &args)).contains("frame 7: skipped"), "whole: skipped");
    // A truncated deep EXR, then a truncated preview: the frame is made again, whole.
    let png_whole = std::fs::read(&png).unwrap();
    for (path, bytes) in [(&deep, &whole), (&png, &png_whole)] {
        std::fs::write(path, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let o = render(&scene, &args);
        let e = stderr(&o);
        assert!(o.status.success(), "{e}");
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(e.contains(&format!("{name}: ")) && e.contains("making it again"), "{name}: {e}");
        assert!(e.contains("frame 7: wrote") && !e.contains("frame 7: skipped"), "{name}: {e}");
        assert_eq!(std::fs::read(path).unwrap().len(), bytes.len(), "{name} remade whole");
    }
    assert!(pyrolight::output::check_complete_deep_exr(&deep).is_ok());
    assert!(pyrolight::output::check_complete_png(&png).is_ok() && pyrolight::output::check_complete_exr(&exr).is_ok());
}

/// Where a one-part EXR's offset table of `chunks` entries starts: the first entry points just
/// past the table (OpenEXR writes the chunks in order after it).
fn find_offset_table(bytes: &[u8], chunks: usize) -> usize {
    (0..bytes.len() - 8)
        .find(|&at| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) == (at + 8 * chunks) as u64)
        .expect("an offset table")
}

#[test]
fn progress_dialects() {
    let (_dir, scene) = sequence("farm_progress", &[7, 8], "");
    let o = render(&scene, &["--frames", "7-8", "--progress", "openjd"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let percents: Vec<u32> =
        out.lines().filter_map(|l| l.strip_prefix("openjd_progress: ")).map(|p| p.parse().unwrap()).collect();
    assert!(percents.windows(2).all(|w| w[0] < w[1]), "increasing: {percents:?}");
    assert_eq!((percents[0], *percents.last().unwrap()), (0, 100), "{percents:?}");
    assert!(percents.contains(&50), "frame 7 ends at 50%: {percents:?}");
    for needle in
        ["openjd_status: frame 7: render", "openjd_status: frame 8: illumination", "openjd_status: frame 8: done"]
    {
        assert!(out.contains(needle), "{needle}: {out}");
    }
    assert!(out.lines().all(|l| l.starts_with("openjd_")), "stdout is only the protocol: {out}");
    // A failed frame says so; the batch still reaches 100%.
    let o = render(&scene, &["--frames", "7-9", "--progress", "openjd"]);
    assert_eq!(o.status.code(), Some(8), "{}", stderr(&o));
    assert!(stdout(&o).contains("openjd_status: frame 9: failed") && stdout(&o).ends_with("openjd_progress: 100\n"));
    let o = render(&scene, &["--frames", "7-8", "--progress", "plain"]);
    assert!(stderr(&o).contains("frame 8: render: 2/2") && stdout(&o).is_empty(), "{}", stderr(&o));
    // -q and none print no progress; not a terminal: auto is plain.
    let o = render(&scene, &["--frames", "7-8", "-q"]);
    assert!(!stderr(&o).contains("render: ") && stdout(&o).is_empty(), "{}", stderr(&o));
    let o = render(&scene, &["--frames", "7-8"]);
    assert!(stderr(&o).contains("frame 7: render: "), "{}", stderr(&o));
}

#[test]
fn sigterm_mid_batch_keeps_finished_frames_and_no_partial_file() {
    // Emission only at a large float EXR: each frame takes a while, mostly writing.
    let (dir, scene) = sequence("farm_sigterm", &[1, 2, 3], "[lighting]\nscattering = false\n");
    let out = dir.join("out");
    let mut child = pyrolight()
        .arg("render")
        .arg(&scene)
        .args(["-q", "--frames", "1-3", "--res", "2000x1400", "--set", "output.half=false"])
        .args(["--set", "output.compression=zips"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while t.elapsed().as_secs() < 120 && !listing(&out).contains(&"small.0001.png".to_string()) {
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before frame 1 was written");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let o = child.wait_with_output().unwrap();
    let left = listing(&out);
    assert_eq!(o.status.code(), Some(143), "{} {left:?}", stderr(&o));
    assert!(left.iter().all(|f| !f.contains(".tmp-")), "left behind: {left:?}");
    assert!(pyrolight::output::check_complete_exr(&out.join("small.0001.exr")).is_ok(), "{left:?}");
    assert!(!left.contains(&"small.0003.exr".to_string()), "{left:?}");
    for f in left.iter().filter(|f| f.ends_with(".exr")) {
        assert!(pyrolight::output::check_complete_exr(&out.join(f)).is_ok(), "{f} is partial");
    }
}

#[test]
fn a_48_frame_batch_peaks_at_its_largest_frame() {
    // Memory is released between frames: the peak of a 48-frame batch is that of its largest
    // frame rendered alone, within 10%. The stats' peak (VmHWM) is cumulative; the frame at
    // which the batch's peak last rose, and the frame with the most cache voxels, are rendered
    // alone (same shot, hence the same top level) for the bound.
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("farm_memory");
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let scene = dir.join("shot.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nresolution = [32, 24]\n\n[volume]\npath = \"{}/mantaflow64/explosion.####.vdb\"\n\
             density_scale = 4.0\n\n[render]\nspp = 1\n\n[output]\npath = \"out/e.####.exr\"\npng = \"\"\n",
            data.display()
        ),
    )
    .unwrap();
    let read_stats = |p: &Path| -> Vec<serde_json::Value> {
        std::fs::read_to_string(p).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
    };
    let stats = dir.join("batch.jsonl");
    let o = render(&scene, &["-q", "--frames", "1-48", "--stats", stats.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = read_stats(&stats);
    assert_eq!(lines.len(), 48);
    let peak = |l: &serde_json::Value| l["peak_memory_bytes"].as_f64().unwrap();
    let batch_peak = peak(&lines[47]);
    let rose_last = lines.iter().find(|l| peak(l) >= batch_peak).unwrap()["frame"].as_i64().unwrap();
    let most_voxels =
        lines.iter().max_by_key(|l| l["cache_voxels"].as_u64().unwrap()).unwrap()["frame"].as_i64().unwrap();
    let mut largest: f64 = 0.0;
    for f in [rose_last, most_voxels] {
        let one = dir.join(format!("frame{f}.jsonl"));
        let out = dir.join("out/alone.####.exr");
        let f = f.to_string();
        let args = ["-q", "--frames", &f, "--shot-frames", "1-48", "--stats", one.to_str().unwrap()];
        let o = render(&scene, &[&args[..], &["-o", out.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        largest = largest.max(peak(&read_stats(&one)[0]));
    }
    let mib = |b: f64| b / (1 << 20) as f64;
    eprintln!(
        "48 frames: peak {:.1} MiB; alone: frames {rose_last} and {most_voxels} peak {:.1} MiB",
        mib(batch_peak),
        mib(largest)
    );
    // 10% and 8 MiB of slack for the allocator's fragmentation across 48 frames (frames of
    // ~50 MiB: measured 52–57 MiB against 50 MiB alone); a leak of a frame's data would be
    // 48 × several MiB.
    let slack = 1.1 * largest + 8.0 * (1 << 20) as f64;
    assert!(batch_peak <= slack, "batch {:.1} MiB > 1.1 × {:.1} MiB + 8 MiB", mib(batch_peak), mib(largest));
}

/// Every file a run opens is an input no output may replace — the caches of
/// the frames it renders, the caches of the `--shot-frames` it only reads for the levels, and
/// the camera file. Caches named `*.exr` with an offset once let frame 11's image overwrite the
/// cache of shot frame 12, exit 0.
#[test]
fn no_output_replaces_a_cache_of_the_shot_or_the_camera_file() {
    let (dir, scene) = sequence("farm_inputs", &[10, 11, 12], "");
    for f in 10..=12 {
        std::fs::rename(dir.join(format!("small.{f:04}.vdb")), dir.join(format!("small.{f:04}.exr"))).unwrap();
    }
    let cache = |f: i64| std::fs::read(dir.join(format!("small.{f:04}.exr"))).unwrap();
    let before: Vec<Vec<u8>> = (10..=12).map(cache).collect();
    let set = ["--set", "volume.path=small.{frame:04}.exr", "--set", "output.png=\"\""];
    let out = dir.join("small.{frame:04}.exr");
    let o = render(
        &scene,
        &[
            &set[..],
            &["-q", "--frames", "11", "--shot-frames", "10-12", "--frame-offset=-1"],
            &["-o", out.to_str().unwrap()],
        ]
        .concat(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(5), "{err}");
    assert!(err.contains("never writes over its inputs") && err.contains("small.0011.exr"), "{err}");
    // Without the offset frame 11 would write its own cache: refused the same way.
    let o = render(
        &scene,
        &[&set[..], &["-q", "--frames", "12", "--shot-frames", "10-12"], &["-o", out.to_str().unwrap()]].concat(),
    );
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert_eq!((10..=12).map(cache).collect::<Vec<_>>(), before, "no cache was touched");
    // The camera file is an input too (here a JSON file named as the stats file).
    std::fs::write(
        dir.join("cam.jsonl"),
        r#"{ "frames": [ { "frame": 10, "position": [2.0, -1.0, 1.5], "look_at": [2.0, 2.0, 1.5] },
                      { "frame": 11, "position": [2.0, -1.0, 1.5], "look_at": [2.0, 2.0, 1.5] } ] }"#,
    )
    .unwrap();
    let camera = std::fs::read(dir.join("cam.jsonl")).unwrap();
    let stats = dir.join("cam.jsonl");
    let o = render(
        &scene,
        &[&set[..], &["-q", "--frames", "10-11", "--set", "camera.file=cam.jsonl", "--stats", stats.to_str().unwrap()]]
            .concat(),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(5), "{err}");
    assert!(err.contains("--stats") && err.contains("never writes over its inputs"), "{err}");
    assert_eq!(std::fs::read(dir.join("cam.jsonl")).unwrap(), camera);
    assert!(exrs(&dir).is_empty());
}

/// A farm task of a long shot starts at once and says what it reads. The
/// preflight (frame specs, the shot's levels, every output against every input) was quadratic
/// in the frame count and silent: 600 frames took 10 s before the first frame. Here a
/// 3000-frame shot whose caches are one small cache linked 3000 times: the plain dialect
/// reports the caches read, and the outputs are checked against all of them (frame 2999
/// reads cache 3000 and would write cache 2999, which shot frame 2998 reads).
#[test]
fn a_long_shot_reports_its_preflight_and_checks_every_cache() {
    let (dir, scene) = sequence("farm_long_shot", &[7], "");
    let source = dir.join("small.0007.vdb");
    for f in 1..=3000 {
        std::os::unix::fs::symlink(&source, dir.join(format!("c.{f:04}.exr"))).unwrap();
    }
    let set = ["--set", "volume.path=c.{frame:04}.exr", "--set", "output.png=\"\""];
    let o = render(
        &scene,
        &[&set[..], &["--progress", "plain", "--frames", "1", "--shot-frames", "1-3000", "--frame-offset=1"]].concat(),
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("reading the shot's caches: 0/3000") && err.contains("reading the shot's caches: 3000/3000"),
        "{err}"
    );
    assert!(err.contains("shot: 3000 frames"), "{err}");
    let o = render(
        &scene,
        &[
            &set[..],
            &[
                "-q",
                "--frames",
                "2999",
                "--shot-frames",
                "1-2999",
                "--frame-offset=1",
                "-o",
                dir.join("c.{frame:04}.exr").to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert!(stderr(&o).contains("c.2999.exr") && stderr(&o).contains("never writes over its inputs"), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(dir.join("c.2999.exr")).unwrap().file_type().is_symlink());
}
