//! Rendering and writing frames.

use std::path::PathBuf;
use std::time::Instant;

use crate::error::Error;
use crate::lgh::LightHierarchy;
use crate::lights::emissive_lights;
use crate::output::{self, AtomicFile, ExrMetadata, ExrPlanes, OutputTarget};
use crate::render::{fire_optical_depth, render_frame, FrameInputs, Progress, RenderedFrame, StageTimings};
use crate::scene::SceneFile;

use super::frame_stats::SettingsSummary;

/// What rendering one frame produced.
pub struct FrameOutcome {
    /// The EXR (or the baked VDB).
    pub output: PathBuf,
    pub png: Option<PathBuf>,
    pub timings: StageTimings,
    pub frame: Option<i64>,
    /// Level-0 lights and voxels of the illumination cache (of the baked grid, for a bake).
    pub lights: usize,
    pub cache_voxels: usize,
}

/// The levels of a whole shot (lgh.md §2: fixed for the shot).
#[derive(Debug, Clone, PartialEq)]
pub struct ShotLevels {
    /// The hierarchy's top level: the largest natural top level of the frames (the first
    /// level whose grid spans at most two cells over each frame's emissive extent).
    pub top: usize,
    /// The fire's top level: the largest of the frames' `LightHierarchy::fire_top_level`,
    /// where `lighting.levels` counts down from (a stray voxel raises `top`, not this).
    pub fire: usize,
    /// The fire's optical depth per voxel: the largest of the frames' `fire_optical_depth`, so
    /// that the levels cap stops at the same level in every frame of the shot.
    pub fire_depth: f32,
    /// Frames whose cache could not be read, left out of both.
    pub unreadable: Vec<i64>,
    /// The cache of every shot frame, in frame order: inputs of the run, which no output
    /// may replace.
    pub caches: Vec<PathBuf>,
}

/// The levels of a whole shot ([`ShotLevels`]). The emission grids and the density are read
/// (the fire's optical depth needs both). A frame whose cache cannot be read is left out (it
/// fails on its own when rendered) and returned, so that every chunk of a shot with the same
/// unreadable frames agrees. A scene error (no frame pattern) fails the whole shot. The caches
/// are read on the caller's threads, each once, and `progress` hears of each ("reading the
/// shot's caches"): a long shot's preflight says what it is doing.
pub fn shot_levels(
    scene: &SceneFile,
    frames: &[i64],
    cache_offset: i64,
    progress: Progress<'_>,
) -> Result<ShotLevels, Error> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    // The shot's caches only: a camera file need not cover frames this task does not render.
    let shot: Vec<SceneFile> =
        frames.iter().map(|&f| scene.shot_frame_paths(f, cache_offset)).collect::<Result<_, _>>()?;
    let luminance = scene.volume.emission.color_space.luminance_weights();
    let done = AtomicUsize::new(0);
    const STAGE: &str = "reading the shot's caches";
    progress.progress(STAGE, 0, shot.len());
    // (natural top, fire top, fire depth) per frame, None if unreadable; in frame order whatever
    // the threads.
    let levels: Vec<Option<(usize, usize, f32)>> = shot
        .par_iter()
        .map(|s| {
            let levels = FrameInputs::load_roles(s, &s.volume.roles()).ok().map(|inputs| {
                let model = inputs.emission();
                let medium = inputs.medium();
                let h0 = model.voxel_size().unwrap_or(medium.voxel_size());
                let lights = emissive_lights(&model);
                (
                    LightHierarchy::natural_top_level(&lights, h0),
                    LightHierarchy::fire_top_level(&lights, h0, luminance),
                    fire_optical_depth(&lights, &medium, h0, luminance),
                )
            });
            progress.progress(STAGE, done.fetch_add(1, Ordering::Relaxed) + 1, shot.len());
            levels
        })
        .collect();
    let (mut top, mut fire, mut fire_depth) = (0, 0, 0.0f32);
    let mut unreadable = Vec::new();
    for (&f, l) in frames.iter().zip(&levels) {
        match l {
            Some((t, fi, d)) => (top, fire, fire_depth) = (top.max(*t), fire.max(*fi), fire_depth.max(*d)),
            None => unreadable.push(f),
        }
    }
    Ok(ShotLevels { top, fire, fire_depth, unreadable, caches: shot.iter().map(SceneFile::volume_path).collect() })
}

/// The shot frame a render is of: the batch's frame, else the one in the cache's name.
fn shot_frame(scene: &SceneFile, frame: &RenderedFrame) -> Option<i64> {
    scene.frame.or(frame.file.frame)
}

fn metadata(scene: &SceneFile, frame: &RenderedFrame) -> ExrMetadata {
    let settings = SettingsSummary::of(scene);
    let mut text = vec![
        ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("source".to_string(), frame.file.path.display().to_string()),
        ("frame".to_string(), shot_frame(scene, frame).map_or("-".to_string(), |f| f.to_string())),
        ("method".to_string(), settings.method),
        ("placement".to_string(), settings.placement),
        ("alpha".to_string(), scene.lighting.alpha.to_string()),
        ("spp".to_string(), scene.render.spp.to_string()),
        ("lights".to_string(), frame.lights.to_string()),
        // Every setting as rendered, as a scene file would write it.
        ("scene".to_string(), scene.recorded_toml()),
    ];
    for (name, secs) in frame.timings.rows() {
        if name != "write" {
            text.push((format!("time/{}", name.replace(' ', "_")), format!("{secs:.4}")));
        }
    }
    // The frame's camera (the camera file's at this frame), for comp to place the render in 3D.
    let camera = crate::render::Camera::new(&scene.camera);
    ExrMetadata {
        chromaticities: scene.volume.emission.color_space.chromaticities(),
        pixel_aspect: scene.camera.pixel_aspect,
        text,
        camera: Some((camera.world_to_camera().to_cols_array(), camera.world_to_ndc().to_cols_array())),
    }
}

/// The files [`write_rendered`] writes for `scene` — the EXR, the PNG preview and the deep EXR
/// where the scene asks for them — named by their keys, for `output::check_outputs`.
pub fn rendered_outputs(scene: &SceneFile) -> Vec<OutputTarget> {
    let mut outputs = vec![OutputTarget { key: "output.path", path: scene.output_path() }];
    outputs.extend(scene.png_path().map(|path| OutputTarget { key: "output.png", path }));
    outputs.extend(scene.deep_path().map(|path| OutputTarget { key: "output.deep_samples", path }));
    outputs
}

/// Renders the frame `scene` describes and writes its EXR, PNG and deep EXR (each atomically).
pub fn render_and_write(scene: &SceneFile, progress: Progress<'_>) -> Result<FrameOutcome, Error> {
    write_rendered(scene, render_frame(scene, progress)?)
}

/// Writes a rendered frame's EXR, PNG and deep EXR where `scene` names them (each atomically;
/// all complete before any replaces its target): what `pyrolight render` writes of it.
pub fn write_rendered(scene: &SceneFile, mut frame: RenderedFrame) -> Result<FrameOutcome, Error> {
    let t = Instant::now();
    // The deep samples move into the writer's image (no copy of what may be gigabytes).
    let deep = frame.image.deep.take();
    let img = &frame.image;
    let exr = scene.output_path();
    let png = scene.png_path();
    let planes = ExrPlanes {
        width: img.width as usize,
        height: img.height as usize,
        beauty: &img.beauty,
        aovs: scene.output.aovs.then_some((
            &img.emission[..],
            &img.scattering[..],
            &img.multiple_scattering[..],
            &img.depth[..],
        )),
        motion: img.motion.as_deref(),
        surfaces: img.surfaces.as_ref(),
    };
    // Both files are complete before either replaces its target.
    let exr_file = AtomicFile::new(&exr)?;
    output::write_exr(
        exr_file.tmp_path(),
        planes,
        scene.output.half,
        scene.output.compression,
        &metadata(scene, &frame),
    )?;
    let png_file = match &png {
        Some(p) => {
            let f = AtomicFile::new(p)?;
            output::write_png(f.tmp_path(), img.width, img.height, &img.rgb(), scene.output.exposure)?;
            Some(f)
        }
        None => None,
    };
    let deep_file = match (scene.deep_path(), deep) {
        (Some(p), Some(deep)) => {
            let f = AtomicFile::new(&p)?;
            output::write_deep_exr(f.tmp_path(), img.width, img.height, deep, metadata(scene, &frame))
                .map_err(|detail| Error::Output { path: p.display().to_string(), detail })?;
            Some(f)
        }
        _ => None,
    };
    exr_file.commit()?;
    if let Some(f) = png_file {
        f.commit()?;
    }
    if let Some(f) = deep_file {
        f.commit()?;
    }
    let shot = shot_frame(scene, &frame);
    let mut timings = frame.timings;
    timings.write = t.elapsed().as_secs_f64();
    Ok(FrameOutcome { output: exr, png, timings, frame: shot, lights: frame.lights, cache_voxels: frame.cache_voxels })
}
