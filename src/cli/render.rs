//! `pyrolight render SCENE.toml [--set key=value]… [--output F] [--res WxH] [--spp N]
//! [--threads N] [--method lgh|reference|pathtrace|manylight] [--placement cache|sample] [--frames SPEC
//! [--shot-frames SPEC] [--frame-offset N] [--skip-existing] [--stats F.jsonl]] [--progress P]`:
//! renders a frame (or a batch, each frame isolated from the others' failures) to EXR (half
//! RGBA beauty, AOVs, metadata) and a PNG preview; prints per-stage timings.

use std::path::PathBuf;

use clap::Args;

use super::batch_observer::ProgressDialect;
use super::farm_args::{run_flags, run_job, set_output, thread_pool, FarmArgs};
use crate::batch::{plan_frames, rendered_outputs, run_inputs, BatchJob, BatchObserver, ShotPlan};
use crate::error::Error;
use crate::lights::emissive_lights;
use crate::output::{self, OutputTarget};
use crate::render::{estimate_reference_cost, FrameInputs, Purpose, RenderPlan, Silent};
use crate::scene::{Method, SceneFile, SceneFlags};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The scene file (TOML; see the README for every key).
    pub scene: PathBuf,
    /// Override any scene key, e.g. `--set volume.density_scale=8` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output EXR path (relative to the current directory).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Resolution, WIDTHxHEIGHT.
    #[arg(long)]
    pub res: Option<String>,
    /// Samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Worker threads (0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// `lgh`, `reference`, `pathtrace` or `manylight`.
    #[arg(long, value_parser = ["lgh", "reference", "pathtrace", "manylight"])]
    pub method: Option<String>,
    /// `cache` or `sample`.
    #[arg(long, value_parser = ["cache", "sample"])]
    pub placement: Option<String>,
    #[command(flatten)]
    pub farm: FarmArgs,
    /// Render even when the estimated memory or time exceeds the limits (render.memory_limit,
    /// render.time_limit).
    #[arg(long)]
    pub force: bool,
}

/// The flags that set scene keys (they win over the file and over `--set`).
fn flags(args: &RenderArgs) -> Result<SceneFlags, Error> {
    let resolution = match &args.res {
        Some(res) => Some(
            res.split_once(['x', 'X'])
                .and_then(|(w, h)| Some([w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?]))
                .ok_or_else(|| Error::Usage(format!("--res: expected WIDTHxHEIGHT, got '{res}'")))?,
        ),
        None => None,
    };
    Ok(SceneFlags {
        resolution,
        spp: args.spp,
        method: args.method.as_deref().map(named),
        placement: args.placement.as_deref().map(named),
        ..run_flags(args.threads, args.force)
    })
}

/// The scene enum a flag's name stands for (clap has checked it is one).
fn named<T: serde::de::DeserializeOwned>(name: &str) -> T {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(name)).expect("a clap value")
}

/// Every output of the run (EXR and PNG of each frame, the stats file) against every input
/// ([`run_inputs`]). See [`output::check_outputs`].
fn check_outputs(args: &RenderArgs, scenes: &[SceneFile], shot_caches: &[PathBuf]) -> Result<(), Error> {
    let inputs = run_inputs(scenes, shot_caches);
    let mut outputs: Vec<OutputTarget> =
        args.farm.stats.iter().map(|p| OutputTarget { key: "--stats", path: p.clone() }).collect();
    outputs.extend(scenes.iter().flat_map(rendered_outputs));
    output::check_outputs(&outputs, &inputs)
}

pub fn run(args: &RenderArgs) -> Result<(), Error> {
    let base = SceneFile::load_with_flags(&args.scene, &args.set, &flags(args)?)?;
    render_scene(args, base, args.farm.dialect().observer().as_ref())
}

/// [`run`] on a scene already read (`args.scene`, `set` and the flags that set scene keys are
/// not read again), telling `observer` of the frames' progress and warnings: the Python
/// module's entry for a frame batch.
pub fn render_scene(args: &RenderArgs, mut base: SceneFile, observer: &dyn BatchObserver) -> Result<(), Error> {
    if let Some(o) = &args.output {
        set_output(&mut base, o)?;
    }
    let farm = &args.farm;
    let chatty = farm.dialect() != ProgressDialect::None;
    let pool = thread_pool(&base)?;
    let outputs = [("output.path", Some(base.output.path.clone())), ("output.png", base.output.png.clone())];
    let ShotPlan { scenes, shot_caches } =
        plan_frames(farm.shot_request(), &mut base, &outputs, &pool, observer, &mut farm.shot_note())?;
    check_outputs(args, &scenes, &shot_caches)?;
    for w in base.warnings() {
        observer.warning(&w);
    }
    if scenes[0].render.method == Method::Reference && chatty {
        // A cache that cannot be read fails its frame below.
        let _ = print_reference_estimate(&scenes[0], pool.current_num_threads());
    }
    run_job(farm, &scenes, BatchJob::Render, &pool, observer)
}

fn print_reference_estimate(scene: &SceneFile, threads: usize) -> Result<(), Error> {
    let inputs = FrameInputs::load(scene)?;
    let plan = RenderPlan::lower(&inputs, Purpose::Image, &Silent)?;
    let n = emissive_lights(&plan.model).len();
    let cost = estimate_reference_cost(&plan, &inputs.grids, n);
    err!(
        "reference: {n} lights with exact shadows, about {cost:.2e} shadow-march samples (~{:.0} s on {threads} threads at 10 ns per sample)",
        cost * 1e-8 / threads as f64,
    );
    Ok(())
}
