//! `pyrolight lights FILE|SCENE --usd RIG.usda [--frames SPEC] [--max-lights N] [--shadowed]`:
//! the fire of each frame opened as `render` opens it, one hierarchy level of it kept as a
//! light rig ([`LightRig`]), written as UsdLux and JSON (`output::write_light_rig`).

use std::path::{Path, PathBuf};

use super::farm_args::run_inputs;
use super::lights_args::LightsArgs;
use crate::batch::FrameSpec;
use crate::error::Error;
use crate::lgh::{LightRig, RigLevels};
use crate::lights::emissive_lights;
use crate::output::{self, OutputTarget, RigDescription};
use crate::render::{FrameInputs, Purpose, RenderPlan, Silent};
use crate::scene::{expand_frame_pattern, SceneFile};
use crate::shadow::{escape_transmittance, sphere_directions};
use crate::volume::GridRole;

/// Directions of the smoke's shadowing toward the outside (`--shadowed`).
const SHADOW_DIRECTIONS: usize = 64;

/// The scene of each frame of the rig: the cache path's frame pattern filled in.
fn frame_scenes(args: &LightsArgs, scene: &SceneFile) -> Result<Vec<SceneFile>, Error> {
    let pattern = expand_frame_pattern(&scene.volume.path, 0).is_some();
    match &args.frames {
        None if pattern => Err(Error::Usage(format!(
            "'{}' has a frame pattern: say which frames the rig covers with --frames (e.g. --frames 1-48)",
            scene.volume.path
        ))),
        None => Ok(vec![scene.clone()]),
        Some(_) if !pattern => Err(Error::Usage(format!(
            "--frames needs a cache path with a frame pattern ({{frame:04}} or ####), not '{}'",
            scene.volume.path
        ))),
        Some(spec) => {
            let frames = FrameSpec::parse("--frames", spec).map_err(Error::Usage)?;
            Ok(frames
                .frames()
                .iter()
                .map(|&f| {
                    let mut s = scene.clone();
                    s.volume.path = expand_frame_pattern(&scene.volume.path, f).expect("a pattern");
                    s.frame = Some(f);
                    s
                })
                .collect())
        }
    }
}

/// The JSON written beside the rig: `RIG.json`.
fn json_path(usd: &Path) -> PathBuf {
    usd.with_extension("json")
}

pub fn run(args: &LightsArgs, scene: &SceneFile, usd: &Path) -> Result<(), Error> {
    if args.max_lights == 0 {
        return Err(Error::Usage("--max-lights must be at least 1".into()));
    }
    if expand_frame_pattern(&usd.display().to_string(), 0).is_some() {
        return Err(Error::Usage(format!(
            "--usd '{}' has a frame pattern: one rig holds every frame (its lights time-sampled), name it without one",
            usd.display()
        )));
    }
    let scenes = frame_scenes(args, scene)?;
    let json = json_path(usd);
    let mut inputs = run_inputs(&scenes, &[]);
    inputs.push(args.file.clone());
    let outputs = [
        OutputTarget { key: "--usd", path: usd.to_path_buf() },
        OutputTarget { key: "--usd (JSON)", path: json.clone() },
    ];
    output::check_outputs(&outputs, &inputs)?;
    let mut roles = scene.volume.emission.roles();
    if args.shadowed {
        roles.push(GridRole::Density);
    }
    let RigFrames { frames, voxel, unshadowed } = rig_frames(args, &scenes, &roles)?;
    let h0 = voxel.unwrap_or(1.0);
    let rig = LightRig::assemble(&frames, h0, args.max_lights)
        .map_err(|why| Error::Usage(format!("--max-lights {}: {why}", args.max_lights)))?;
    if !unshadowed.is_empty() {
        err!(
            "pyrolight: warning: --shadowed: frames {} have no density grid to shadow the fire with; the rig is labelled unshadowed",
            unshadowed.iter().map(i64::to_string).collect::<Vec<_>>().join(", ")
        );
    }
    let dark = rig.lights.iter().flat_map(|l| l.samples.iter().flatten()).all(|s| !(s.intensity.max_element() > 0.0));
    if dark {
        err!(
            "pyrolight: warning: the rig of {} has no light: its {} lights are dark in every frame (check the emission grids, volume.emission and, with --shadowed, the density scale)",
            scene.volume.path,
            rig.lights.len()
        );
    }
    let d = RigDescription {
        fps: scene.motion_blur.fps,
        shadowed: args.shadowed && unshadowed.is_empty(),
        source: scene.volume.path.clone(),
        meters_per_unit: scene.volume.preset.meters_per_unit(),
    };
    output::write_light_rig(usd, &json, &rig, &d)?;
    let fire: glam::Vec3 = rig.total_intensity.iter().copied().sum::<glam::Vec3>() / rig.frames.len() as f32;
    out!(
        "wrote {} and {}: {} lights of level {} (spacing {}, radius {}) over {} frames; the fire's mean power 4π·I = ({:.4e}, {:.4e}, {:.4e}) W per channel",
        usd.display(),
        json.display(),
        rig.lights.len(),
        rig.level,
        rig.spacing,
        rig.radius,
        rig.frames.len(),
        4.0 * std::f32::consts::PI * fire.x,
        4.0 * std::f32::consts::PI * fire.y,
        4.0 * std::f32::consts::PI * fire.z
    );
    Ok(())
}

/// The frames of a rig as read: each frame's levels, the voxel size they share, and the frames
/// without density to shadow their lights with.
struct RigFrames {
    frames: Vec<RigLevels>,
    voxel: Option<f32>,
    unshadowed: Vec<i64>,
}

/// Each frame's levels of the rig (the lights of its hierarchy, scaled by their escape through
/// the smoke with `--shadowed`), the voxel size they share, and the frames that had no density
/// to shadow their lights with.
fn rig_frames(args: &LightsArgs, scenes: &[SceneFile], roles: &[GridRole]) -> Result<RigFrames, Error> {
    let directions = sphere_directions(SHADOW_DIRECTIONS);
    let mut frames = Vec::with_capacity(scenes.len());
    let mut voxel: Option<f32> = None;
    // Frames without density to shadow their lights (`--shadowed`).
    let mut unshadowed = Vec::new();
    for s in scenes {
        let inputs = FrameInputs::load_roles(s, roles)?;
        let plan = RenderPlan::lower(&inputs, Purpose::Lights, &Silent)?;
        let lgh = plan.lgh().expect("a lights plan holds the hierarchy's");
        let lights = emissive_lights(&plan.model);
        let h0 = plan.model.voxel_size().unwrap_or(1.0);
        if let Some(v) = voxel.filter(|&v| (v - h0).abs() > 1e-6 * v) {
            return Err(Error::Usage(format!(
                "{}: voxel size {h0} differs from the first frame's {v}: one rig needs one lattice",
                inputs.file
            )));
        }
        voxel = Some(h0);
        let frame = s.frame.or(inputs.file.frame).unwrap_or(0);
        let mut levels = RigLevels::new(frame, lights, h0, &lgh.hierarchy, args.max_lights);
        if args.shadowed {
            let medium = plan.medium;
            if inputs.grids.density().is_none() {
                unshadowed.push(frame);
            }
            levels.scale_intensities(&|_, p| escape_transmittance(&medium, p, &directions));
        }
        frames.push(levels);
        if !args.json {
            err!("rig: read {}", inputs.file);
        }
    }
    Ok(RigFrames { frames, voxel, unshadowed })
}
