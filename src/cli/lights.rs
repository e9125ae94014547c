//! `pyrolight lights FILE.vdb|SCENE.toml [--alpha A] [--json]`: what a cache turns into — per
//! hierarchy level its spacing, query radius, light count, total RGB intensity, memory and
//! build time; with `--shadows`, each level's filtered density and shadow-map memory and
//! precompute time; with `--usd`, the fire as a light rig (`light_rig.rs`).
//! The cache is opened as `render` opens it (the default preset, the cache's voxel placement,
//! the lattice origin at the emitting grid), so the hierarchy described is the one rendered.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::lights_args::LightsArgs;
use crate::emission::BlackbodyMode;
use crate::error::Error;
use crate::lgh::{LevelStats, LightHierarchy, QueryParams};
use crate::lights::emissive_lights;
use crate::render::{emissive_voxel_bound, lights_memory_bytes, FrameCost, FrameInputs, Purpose, RenderPlan, Silent};
use crate::scene::{expand_frame_pattern, SceneFile};
use crate::shadow::{ShadowLevelStats, ShadowedLighting};

#[derive(Serialize)]
struct Report {
    file: String,
    frame: Option<i64>,
    alpha: f32,
    load_seconds: f64,
    lights_seconds: f64,
    hierarchy_seconds: f64,
    levels: Vec<LevelRow>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shadows: Option<ShadowReport>,
}

#[derive(Serialize)]
struct ShadowReport {
    density_scale: f32,
    seconds: f64,
    memory_bytes: usize,
    levels: Vec<ShadowLevelStats>,
}

#[derive(Serialize)]
struct LevelRow {
    #[serde(flatten)]
    stats: LevelStats,
    radius: f32,
}

/// The scene keys `render` reads for what these flags set.
const FLAG_KEYS: [(&str, &str); 4] = [
    ("lighting.alpha", "--alpha"),
    ("lighting.top_level", "--top-level"),
    ("volume.emission.intensity", "--intensity"),
    ("volume.density_scale", "--density-scale"),
];

/// The scene `render` would render this cache with, its keys set from the flags (the
/// default preset's grid names and Kelvin mapping, the cache's voxel placement), checked by the
/// rules `render` checks them by ([`SceneFile::validate`]): what `render` refuses (`--alpha 0`
/// or NaN, `--intensity inf`) is a usage error here too, naming the flag.
fn scene_of(args: &LightsArgs) -> Result<SceneFile, Error> {
    let is_scene = args.file.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let mut scene = if is_scene {
        SceneFile::load(&args.file, &[])?
    } else {
        let path = toml::Value::String(args.file.display().to_string());
        SceneFile::parse(&format!("[volume]\npath = {path}\n"), Path::new("pyrolight lights"), &[])?
    };
    for g in &args.grids {
        let (role, name) =
            g.split_once('=').ok_or_else(|| Error::Usage(format!("--grid: expected ROLE=NAME, got '{g}'")))?;
        let slot = match role {
            "density" => &mut scene.volume.grids.density,
            "temperature" => &mut scene.volume.grids.temperature,
            "flame" => &mut scene.volume.grids.flame,
            _ => return Err(Error::Usage(format!("--grid: unknown role '{role}' (density, temperature or flame)"))),
        };
        *slot = Some(name.to_string());
    }
    if let Some(b) = &args.blackbody {
        scene.volume.emission.blackbody = serde_json::from_value::<BlackbodyMode>(serde_json::Value::String(b.clone()))
            .map_err(|_| Error::Usage(format!("--blackbody: expected planck, cycles or normalized, got '{b}'")))?;
    }
    if let Some(i) = args.intensity {
        scene.volume.emission.intensity = i;
    }
    if let Some(d) = args.density_scale {
        scene.volume.density_scale = d;
    }
    if let Some(a) = args.alpha {
        scene.lighting.alpha = a;
    }
    if args.top_level.is_some() {
        scene.lighting.top_level = args.top_level;
    }
    if let Some(l) = args.map_from_level {
        scene.lighting.shadows.map_from_level = l;
    }
    scene.validate().map_err(|e| match FLAG_KEYS.iter().find(|(key, _)| *key == e.key) {
        Some((key, flag)) => Error::Usage(e.message.replacen(key, flag, 1)),
        None => Error::Usage(e.message),
    })?;
    Ok(scene)
}

pub fn run(args: &LightsArgs) -> Result<(), Error> {
    let scene = scene_of(args)?;
    if let Some(usd) = &args.usd {
        return super::light_rig::run(args, &scene, usd);
    }
    if expand_frame_pattern(&scene.volume.path, 0).is_some() {
        return Err(Error::Usage(format!(
            "'{}' has a frame pattern: `lights` describes one cache (--frames is for --usd)",
            scene.volume.path
        )));
    }
    let t = Instant::now();
    let mut roles = scene.volume.emission.roles();
    if args.shadows {
        roles.push(crate::volume::GridRole::Density);
    }
    let inputs = FrameInputs::load_roles(&scene, &roles)?;
    let (file, grids) = (&inputs.file, &inputs.grids);
    let plan = RenderPlan::lower(&inputs, Purpose::Lights, &Silent)?;
    let lgh_plan = plan.lgh().expect("a lights plan holds the hierarchy's");
    let load_seconds = t.elapsed().as_secs_f64();
    // The lights (one per emissive voxel) and the hierarchy must fit in memory.
    let lights_bytes = lights_memory_bytes(emissive_voxel_bound(grids, &plan.emission_roles));
    let cost = FrameCost { memory: vec![("lights", lights_bytes)], seconds: vec![] };
    plan.limits.check(&file.to_string(), &cost).map_err(Error::Refused)?;
    let t = Instant::now();
    let lights = emissive_lights(&plan.model);
    let h0 = plan.model.voxel_size().unwrap_or(1.0);
    let lights_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    // Every level from level 0: `lights` shows the whole hierarchy, not only the levels a
    // render queries.
    let lgh = LightHierarchy::build(lights, h0, &lgh_plan.hierarchy);
    let hierarchy_seconds = t.elapsed().as_secs_f64();
    let params = QueryParams { alpha: lgh_plan.alpha, l_min: 0 };
    let shadows = if args.shadows {
        let ss = lgh_plan.shadows;
        let medium = plan.medium;
        let t = Instant::now();
        let step = AtomicUsize::new(0);
        let progress = |done: usize, total: usize| {
            let tenth = done * 10 / total.max(1);
            if step.fetch_max(tenth, Ordering::Relaxed) < tenth && !args.json {
                err!("shadow maps: {done}/{total}");
            }
        };
        let sl = ShadowedLighting::build(&lgh, &medium, params, ss, &progress);
        Some(ShadowReport {
            density_scale: medium.settings.density_scale,
            seconds: t.elapsed().as_secs_f64(),
            memory_bytes: sl.memory_bytes(),
            levels: sl.stats().to_vec(),
        })
    } else {
        None
    };
    let report = Report {
        file: file.path.display().to_string(),
        frame: file.frame,
        alpha: params.alpha,
        load_seconds,
        lights_seconds,
        hierarchy_seconds,
        levels: lgh.stats().iter().map(|s| LevelRow { radius: params.alpha * s.spacing, stats: s.clone() }).collect(),
        shadows,
    };
    if args.json {
        out!("{}", serde_json::to_string_pretty(&report).map_err(|e| Error::Internal(e.to_string()))?);
        return Ok(());
    }
    print_report(file, &report);
    Ok(())
}

/// The report as the table `pyrolight lights` prints: a row per level, then the shadows'.
fn print_report(file: &crate::vdb::CacheFile, report: &Report) {
    out!(
        "{file}: α = {}, load {:.1} ms, lights {:.1} ms, hierarchy {:.1} ms",
        report.alpha,
        report.load_seconds * 1e3,
        report.lights_seconds * 1e3,
        report.hierarchy_seconds * 1e3
    );
    out!(
        "  {:>5} {:>9} {:>9} {:>9}  {:<36} {:>10} {:>9}",
        "level",
        "spacing",
        "radius",
        "lights",
        "total intensity (RGB, W/sr)",
        "memory KB",
        "build ms"
    );
    for r in &report.levels {
        let s = &r.stats;
        let ti = s.total_intensity;
        out!(
            "  {:>5} {:>9.5} {:>9.5} {:>9}  {:<36} {:>10.1} {:>9.2}",
            s.level,
            s.spacing,
            r.radius,
            s.lights,
            format!("({:.4e}, {:.4e}, {:.4e})", ti[0], ti[1], ti[2]),
            s.memory_bytes as f64 / 1024.0,
            s.build_seconds * 1e3
        );
    }
    if let Some(sh) = &report.shadows {
        out!(
            "shadows (density ×{}): {:.1} ms, {:.1} MiB",
            sh.density_scale,
            sh.seconds * 1e3,
            sh.memory_bytes as f64 / (1024.0 * 1024.0)
        );
        out!(
            "  {:>5} {:>7} {:>18} {:>15} {:>15}",
            "level",
            "method",
            "filtered ρ_ℓ KB",
            "shadow maps KB",
            "precompute ms"
        );
        for s in &sh.levels {
            out!(
                "  {:>5} {:>7} {:>18.1} {:>15.1} {:>15.2}",
                s.level,
                s.method,
                s.filtered_density_bytes as f64 / 1024.0,
                s.shadow_map_bytes as f64 / 1024.0,
                s.precompute_seconds * 1e3
            );
        }
    }
}
