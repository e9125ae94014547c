//! Helpers shared by the bench binaries: timing, memory, the shared data path, reports.
#![allow(dead_code)]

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
