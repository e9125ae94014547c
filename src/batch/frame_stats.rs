//! [`StatsFile`]: the machine-readable record of a batch (`render --stats FILE.jsonl`), one JSON
//! line per frame ([`FrameStats`]): frame, cache, status (`ok`, `failed`, `skipped`) and error,
//! seconds per stage, lights, illumination-cache voxels, peak memory, a settings summary, every
//! resolved setting (`scene`) and the version. The whole file is rewritten atomically after
//! every frame, so a batch killed at any moment leaves the lines of its finished frames and
//! never a partial line.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::Error;
use crate::output::write_atomically;
use crate::render::StageTimings;
use crate::scene::SceneFile;

/// The settings that change an image, as recorded with each frame.
#[derive(Debug, Clone, Serialize)]
pub struct SettingsSummary {
    pub method: String,
    pub placement: String,
    pub alpha: f32,
    pub l_min: usize,
    /// `lighting.lattice` (0 = every level at every voxel).
    pub lattice: f32,
    pub spp: u32,
    pub resolution: [u32; 2],
    pub top_level: Option<usize>,
    /// `lighting.bounces` (multiple-scattering passes).
    pub bounces: usize,
    pub density_scale: f32,
    pub albedo: [f32; 3],
    /// `[motion_blur]` when it blurs (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion_blur: Option<crate::motion::MotionBlurSettings>,
}

impl SettingsSummary {
    pub fn of(scene: &SceneFile) -> Self {
        SettingsSummary {
            method: scene.render.method.name().to_string(),
            placement: format!("{:?}", scene.lighting.placement).to_lowercase(),
            alpha: scene.lighting.alpha,
            l_min: scene.lighting.l_min,
            lattice: scene.lighting.lattice,
            spp: scene.render.spp,
            resolution: scene.camera.resolution,
            top_level: scene.lighting.top_level,
            bounces: scene.lighting.bounces,
            density_scale: scene.volume.density_scale,
            albedo: scene.volume.albedo,
            motion_blur: scene.motion_blur.blurs().then_some(scene.motion_blur),
        }
    }
}

/// One frame's line.
#[derive(Debug, Clone, Serialize)]
pub struct FrameStats {
    pub frame: Option<i64>,
    pub cache: PathBuf,
    pub output: PathBuf,
    /// `ok`, `failed` or `skipped` (`--skip-existing` found a complete output).
    pub status: &'static str,
    pub error: Option<String>,
    pub exit_code: Option<i32>,
    pub timings: Option<StageTimings>,
    pub lights: Option<usize>,
    pub cache_voxels: Option<usize>,
    pub peak_memory_bytes: Option<f64>,
    pub settings: SettingsSummary,
    /// Every setting of the frame as rendered (the scene file, its presets and overrides
    /// resolved; the shot's top level filled in).
    pub scene: SceneFile,
    pub version: &'static str,
}

impl FrameStats {
    /// A line for `scene` with `status`; the caller fills in what the frame produced.
    pub fn new(scene: &SceneFile, status: &'static str) -> Self {
        FrameStats {
            frame: scene.frame,
            cache: scene.volume_path(),
            output: scene.output_path(),
            status,
            error: None,
            exit_code: None,
            timings: None,
            lights: None,
            cache_voxels: None,
            peak_memory_bytes: crate::render::peak_memory_bytes(),
            settings: SettingsSummary::of(scene),
            scene: scene.clone(),
            version: env!("CARGO_PKG_VERSION"),
        }
    }

    /// The line of a frame rendered and written: its timings, lights and cache voxels.
    pub fn rendered(scene: &SceneFile, outcome: &super::FrameOutcome) -> Self {
        FrameStats {
            timings: Some(outcome.timings.clone()),
            lights: Some(outcome.lights),
            cache_voxels: Some(outcome.cache_voxels),
            ..FrameStats::new(scene, "ok")
        }
    }

    /// The line of a frame that failed: its error and exit code.
    pub fn failed(scene: &SceneFile, error: &Error) -> Self {
        FrameStats {
            error: Some(error.to_string()),
            exit_code: Some(error.exit_code()),
            ..FrameStats::new(scene, "failed")
        }
    }
}

/// The stats of a batch so far, rewritten to its file after every frame.
pub struct StatsFile {
    path: PathBuf,
    lines: Vec<String>,
}

impl StatsFile {
    pub fn new(path: &Path) -> Self {
        StatsFile { path: path.to_path_buf(), lines: Vec::new() }
    }

    /// Adds a frame's line and rewrites the file (atomically).
    pub fn push(&mut self, stats: &FrameStats) -> Result<(), Error> {
        self.lines.push(serde_json::to_string(stats).map_err(|e| Error::Internal(e.to_string()))?);
        let text = self.lines.join("\n") + "\n";
        write_atomically(&self.path, |p| std::fs::write(p, &text).map_err(|e| e.to_string()))
    }
}
