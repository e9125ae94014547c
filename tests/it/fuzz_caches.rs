//! Fuzz-style robustness: 200 randomly cut or byte-flipped copies of a real cache (seeded, so
//! every run tries the same copies) rendered by the real binary. Each must end with exit 0 or a
//! documented code — never a panic (exit 101) or a signal — render no NaN or infinite colour (Z is +∞ by design where nothing is opaque),
//! and leave no file but a complete EXR and PNG (on success) behind.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The documented exit codes a bad cache may produce (README "Exit codes").
const DOCUMENTED: [i32; 5] = [0, 3, 5, 6, 7];
const CASES: usize = 200;

/// SplitMix64: a tiny seeded generator for the corruptions.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The corrupted copy number `i`: even cases cut the file, odd ones flip 1–8 bytes.
fn corrupt(original: &[u8], i: usize, rng: &mut Rng) -> (Vec<u8>, String) {
    let mut bytes = original.to_vec();
    if i.is_multiple_of(2) {
        let len = 1 + rng.below(original.len() - 1);
        bytes.truncate(len);
        (bytes, format!("cut at {len}"))
    } else {
        let n = 1 + rng.below(8);
        let mut what = Vec::new();
        for _ in 0..n {
            let at = rng.below(bytes.len());
            let x = 1 + rng.below(255) as u8;
            bytes[at] ^= x;
            what.push(format!("{at}^{x:#04x}"));
        }
        (bytes, format!("flipped {}", what.join(" ")))
    }
}

fn non_finite_pixels(exr: &Path) -> usize {
    use exr::prelude::*;
    let image = read_all_flat_layers_from_file(exr).unwrap();
    let mut bad = 0;
    for layer in &image.layer_data {
        // Z is +∞ by design where the volume never becomes opaque.
        for ch in layer.channel_data.list.iter().filter(|c| c.name.to_string() != "Z") {
            bad += ch.sample_data.values_as_f32().filter(|v| !v.is_finite()).count();
        }
    }
    bad
}

#[test]
fn corrupted_caches_never_crash_or_leave_files() {
    let source: PathBuf = match common::shared_data() {
        Some(d) => d.join("mantaflow64/explosion.0012.vdb"),
        None => common::bundled_frame(),
    };
    let original = std::fs::read(&source).unwrap();
    let dir = common::scratch("fuzz_caches");
    let mut rng = Rng(0x5EED_CAFE);
    let cases: Vec<(usize, String)> = (0..CASES)
        .map(|i| {
            let (bytes, what) = corrupt(&original, i, &mut rng);
            let case = dir.join(format!("case{i:03}"));
            std::fs::create_dir_all(&case).unwrap();
            std::fs::write(case.join("cache.vdb"), bytes).unwrap();
            std::fs::write(
                case.join("scene.toml"),
                "[camera]\nresolution = [16, 12]\n[volume]\npath = \"cache.vdb\"\ndensity_scale = 4.0\n\
                 [lighting]\nalpha = 1.0\n[render]\nspp = 1\n[output]\npath = \"out.exr\"\n",
            )
            .unwrap();
            (i, what)
        })
        .collect();
    // Two renders at a time, one thread each.
    let outcomes: Vec<(usize, String, std::process::Output)> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .chunks(CASES / 2)
            .map(|chunk| {
                let dir = &dir;
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|(i, what)| {
                            let case = dir.join(format!("case{i:03}"));
                            let out = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
                                .arg("render")
                                .arg(case.join("scene.toml"))
                                .args(["-q", "--threads", "1"])
                                .output()
                                .unwrap();
                            (*i, what.clone(), out)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let mut rendered = 0;
    let mut by_code = std::collections::BTreeMap::new();
    for (i, what, out) in outcomes {
        let case = dir.join(format!("case{i:03}"));
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code().unwrap_or_else(|| panic!("case {i} ({what}) killed by a signal: {err}"));
        assert!(DOCUMENTED.contains(&code), "case {i} ({what}): exit {code}: {err}");
        *by_code.entry(code).or_insert(0) += 1;
        let mut files: Vec<String> =
            std::fs::read_dir(&case).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        files.sort();
        if code == 0 {
            rendered += 1;
            assert_eq!(files, ["cache.vdb", "out.exr", "out.png", "scene.toml"], "case {i} ({what})");
            assert_eq!(non_finite_pixels(&case.join("out.exr")), 0, "case {i} ({what}): non-finite pixels");
        } else {
            assert!(err.contains("cache.vdb"), "case {i} ({what}): the message names the file: {err}");
            assert_eq!(files, ["cache.vdb", "scene.toml"], "case {i} ({what}): {err}");
        }
    }
    eprintln!("{CASES} corrupted copies of {}: exit codes {by_code:?}", source.display());
    assert!(rendered > 0 && rendered < CASES, "both outcomes occur ({rendered} rendered)");
}

/// Runs `pyrolight ARGS`; returns its exit code, its stderr and its peak resident memory in
/// bytes (the child's own rusage, from wait4).
fn run_measured(args: &[&std::ffi::OsStr]) -> (i32, String, u64) {
    use std::io::Read;
    // Reaped below by wait4, which also gives its rusage.
    #[allow(clippy::zombie_processes)]
    let mut child = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let mut status = 0;
    // SAFETY: plain out-parameters for a child of this process that nothing else waits for.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4");
    assert!(libc::WIFEXITED(status), "killed by a signal: {err}");
    (libc::WEXITSTATUS(status), err, usage.ru_maxrss as u64 * 1024)
}

/// Corrupt lengths and counts: every 32-bit field of the cache's header and
/// metadata (its first KiB) that holds a small number — a string's length, a count — made
/// huge (0xff in its high byte, or 0x7f in its second highest). Once such a claim drove
/// `info` and `render` past 8 GB for 12–25 s before std::bad_alloc; the shim bounds what it
/// allocates by the file's size (cpp/allocation_budget.h), so each copy must be a documented
/// error naming the file, at a peak well under a gigabyte.
#[test]
fn corrupt_lengths_are_refused_within_a_bounded_memory() {
    let source: PathBuf = match common::shared_data() {
        Some(d) => d.join("mantaflow64/explosion.0012.vdb"),
        None => common::bundled_frame(),
    };
    let original = std::fs::read(&source).unwrap();
    let dir = common::scratch("fuzz_lengths");
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nresolution = [16, 12]\n[volume]\npath = \"cache.vdb\"\n[render]\nspp = 1\n[output]\npath = \"out.exr\"\n",
    )
    .unwrap();
    let cache = dir.join("cache.vdb");
    let fields: Vec<usize> = (0..1024.min(original.len() - 4))
        .filter(|&at| (1..=4096).contains(&u32::from_le_bytes(original[at..at + 4].try_into().unwrap())))
        .collect();
    assert!(fields.len() >= 20, "the header holds lengths: {}", fields.len());
    let (mut refused, mut worst) = (0, (0u64, String::new()));
    for &at in &fields {
        for (byte, value) in [(3, 0xff), (2, 0x7f)] {
            let mut bytes = original.clone();
            bytes[at + byte] = value;
            std::fs::write(&cache, &bytes).unwrap();
            let what = format!("byte {} = {value:#04x}", at + byte);
            let info = vec![std::ffi::OsStr::new("info"), cache.as_os_str()];
            let render = vec!["render".as_ref(), scene.as_os_str(), "-q".as_ref()];
            // `render` reads through the same shim calls: every fourth field is enough.
            let runs = if at % 4 == 0 && byte == 3 { vec![info, render] } else { vec![info] };
            for args in runs {
                let (code, err, peak) = run_measured(&args);
                assert!(DOCUMENTED.contains(&code), "{what}, {:?}: exit {code}: {err}", args[0]);
                if code != 0 {
                    refused += 1;
                    assert!(err.contains("cache.vdb"), "{what}: the message names the file: {err}");
                    assert!(!err.contains("bad_alloc"), "{what}: the claim is refused before memory runs out: {err}");
                }
                if peak > worst.0 {
                    worst = (peak, format!("{what}, {:?}", args[0]));
                }
            }
            let _ = std::fs::remove_file(dir.join("out.exr"));
            let _ = std::fs::remove_file(dir.join("out.png"));
        }
    }
    eprintln!(
        "{} corrupt lengths: {refused} runs refused; highest peak {} MiB ({})",
        fields.len() * 2,
        worst.0 >> 20,
        worst.1
    );
    assert!(refused > fields.len(), "most such claims are errors ({refused})");
    assert!(worst.0 < 768 << 20, "peak memory {} MiB at {}", worst.0 >> 20, worst.1);
}
