//! Blender Cycles as the external peer: runs `benches/peers/cycles_ladder.py` in Blender (when
//! `blender` is on the PATH) over a ladder of samples per pixel and keeps the images and times in
//! `target/eval-cache/NAME/`, reused while the arguments are unchanged. Never needed by CI.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::runner::{read_exr_rgb, Look};

/// Cycles' images and times over the ladder.
pub struct CyclesLadder {
    pub version: String,
    /// (spp, seconds, image) per rung.
    pub rungs: Vec<(u32, f64, Vec<[f32; 3]>)>,
}

/// The ladder for `look`, rendered now if missing; `None` when Blender is not installed and
/// nothing is kept.
pub fn ladder(
    root: &Path,
    name: &str,
    cache: &Path,
    look: Look,
    res: [u32; 2],
    bounces: u32,
    spp: &[u32],
) -> Option<CyclesLadder> {
    let dir: PathBuf = root.join("target/eval-cache").join(name);
    let list = spp.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(",");
    // Cycles' default volume step rate (1), as a user renders.
    let args: Vec<String> = vec![
        cache.display().to_string(),
        dir.display().to_string(),
        res[0].to_string(),
        res[1].to_string(),
        format!("{}", look.density_scale),
        format!("{}", look.albedo),
        bounces.to_string(),
        "1.0".into(),
        list,
    ];
    let key = dir.join("args.txt");
    let times = dir.join("times.json");
    let fresh = std::fs::read_to_string(&key).is_ok_and(|k| k == args.join("\n")) && times.is_file();
    if !fresh {
        if Command::new("blender").arg("--version").output().is_err() {
            eprintln!("eval: blender not found; the Cycles peer is left out");
            return None;
        }
        eprintln!("eval: rendering the Cycles ladder {name} with Blender (kept in {})", dir.display());
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let out = Command::new("blender")
            .args(["-b", "--factory-startup", "-t", "2", "--python"])
            .arg(root.join("benches/peers/cycles_ladder.py"))
            .arg("--")
            .args(&args)
            .output()
            .unwrap();
        assert!(out.status.success() && times.is_file(), "blender: {}", String::from_utf8_lossy(&out.stderr));
        std::fs::write(&key, args.join("\n")).unwrap();
    }
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&times).unwrap()).unwrap();
    let rungs = t["rungs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let spp = r["spp"].as_u64().unwrap() as u32;
            let (_, _, image) = read_exr_rgb(&dir.join(format!("cycles_{spp}.exr")));
            (spp, r["seconds"].as_f64().unwrap(), image)
        })
        .collect();
    Some(CyclesLadder { version: t["blender"].as_str().unwrap_or("?").to_string(), rungs })
}
