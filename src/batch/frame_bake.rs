//! Baking and writing frames (`pyrolight bake`): a frame lit as `render` lights it, its
//! scattered light written beside the cache's grids in one VDB (`output::write_baked_vdb`),
//! with the settings it was baked with in the file's metadata.

use std::time::Instant;

use super::frame_batch::FrameOutcome;
use super::frame_stats::SettingsSummary;
use crate::error::Error;
use crate::output;
use crate::render::{bake_frame, BakedFrame, Progress};
use crate::scene::SceneFile;

/// What a bake writes besides the grids.
#[derive(Debug, Clone, Copy, Default)]
pub struct BakeOptions {
    /// Save the scatter grid as half floats.
    pub half: bool,
}

fn shot_frame(scene: &SceneFile, bake: &BakedFrame) -> Option<i64> {
    scene.frame.or(bake.file.frame)
}

/// The baked grid's metadata: what made it and how to read it.
fn grid_metadata(scene: &SceneFile, bake: &BakedFrame) -> Vec<(String, String)> {
    let settings = SettingsSummary::of(scene);
    let v = &scene.volume;
    vec![
        ("color_space".into(), format!("{:?}", v.emission.color_space).to_lowercase()),
        ("pyrolight_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("pyrolight_frame".into(), shot_frame(scene, bake).map_or("-".into(), |f| f.to_string())),
        ("pyrolight_source".into(), bake.file.path.display().to_string()),
        ("pyrolight_density_scale".into(), v.density_scale.to_string()),
        ("pyrolight_albedo".into(), format!("{:?}", v.albedo)),
        ("pyrolight_bounces".into(), settings.bounces.to_string()),
        ("pyrolight_volume_transform".into(), serde_json::to_string(&v.transform).unwrap_or_default()),
    ]
}

/// Bakes the frame `scene` describes and writes `scene.output_path()` (atomically).
pub fn bake_and_write(scene: &SceneFile, options: BakeOptions, progress: Progress<'_>) -> Result<FrameOutcome, Error> {
    let bake = bake_frame(scene, progress)?;
    let t = Instant::now();
    let target = scene.output_path();
    let Some(grid) = bake.grid.as_deref() else {
        return Err(Error::Vdb(crate::vdb::VdbError::NothingToRender {
            file: bake.file.clone(),
            detail: "no density or emission grid to bake the light beside".into(),
        }));
    };
    // Every setting as baked, as a scene file would write it.
    let file_meta = vec![("pyrolight_scene".to_string(), scene.recorded_toml())];
    output::write_baked_vdb(
        &target,
        &bake.file,
        grid,
        &bake.scatter,
        options.half,
        grid_metadata(scene, &bake),
        &file_meta,
    )?;
    let mut timings = bake.timings.clone();
    timings.write = t.elapsed().as_secs_f64();
    Ok(FrameOutcome {
        output: target,
        png: None,
        timings,
        frame: shot_frame(scene, &bake),
        lights: bake.lights,
        cache_voxels: bake.scatter.voxels,
    })
}
