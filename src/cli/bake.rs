//! `pyrolight bake SCENE.toml -o OUT.vdb [--set key=value]… [--half] [--threads N] [--frames SPEC
//! [--shot-frames SPEC] [--frame-offset N] [--skip-existing] [--stats F.jsonl]] [--progress P]`:
//! lights each frame as `render` does and writes a VDB holding the cache's grids as read plus
//! the scattered light as the vec3 grid `scatter` (README: "Baking the light for another
//! renderer").

use std::path::PathBuf;

use clap::Args;

use super::farm_args::{run_flags, run_job, set_output, thread_pool, FarmArgs};
use crate::batch::{plan_frames, run_inputs, BakeOptions, BatchJob, BatchObserver, ShotPlan};
use crate::error::Error;
use crate::output::{self, OutputTarget};
use crate::scene::SceneFile;

#[derive(Args, Debug)]
pub struct BakeArgs {
    /// The scene file (TOML; see the README for every key).
    pub scene: PathBuf,
    /// The VDB to write (a frame pattern for --frames: `out.####.vdb`).
    #[arg(long, short, required = true)]
    pub output: PathBuf,
    /// Override any scene key, e.g. `--set volume.density_scale=8` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Save the `scatter` grid as half floats (the copied grids keep their own precision).
    #[arg(long)]
    pub half: bool,
    /// Worker threads (0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Bake even when the estimated memory or time exceeds the limits.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub farm: FarmArgs,
}

/// The outputs (each frame's VDB, the stats file) against every input ([`run_inputs`]). See
/// [`output::check_outputs`].
fn check_outputs(args: &BakeArgs, scenes: &[SceneFile], shot_caches: &[PathBuf]) -> Result<(), Error> {
    let inputs = run_inputs(scenes, shot_caches);
    let mut outputs: Vec<OutputTarget> =
        args.farm.stats.iter().map(|p| OutputTarget { key: "--stats", path: p.clone() }).collect();
    for s in scenes {
        outputs.push(OutputTarget { key: "bake -o", path: s.output_path() });
    }
    output::check_outputs(&outputs, &inputs)
}

pub fn run(args: &BakeArgs) -> Result<(), Error> {
    let base = SceneFile::load_with_flags(&args.scene, &args.set, &run_flags(args.threads, args.force))?;
    bake_scene(args, base, args.farm.dialect().observer().as_ref())
}

/// [`run`] on a scene already read (`args.scene`, `set`, `threads` and `force` are not read
/// again), telling `observer` of the frames' progress and warnings: the Python module's entry.
pub fn bake_scene(args: &BakeArgs, mut base: SceneFile, observer: &dyn BatchObserver) -> Result<(), Error> {
    crate::render::check_bake_method(&base)?;
    set_output(&mut base, &args.output)?;
    // A bake writes no image (an empty preview path: none).
    base.output.png = Some(String::new());
    let farm = &args.farm;
    let pool = thread_pool(&base)?;
    let outputs = [("-o", Some(base.output.path.clone()))];
    let ShotPlan { scenes, shot_caches } =
        plan_frames(farm.shot_request(), &mut base, &outputs, &pool, observer, &mut farm.shot_note())?;
    check_outputs(args, &scenes, &shot_caches)?;
    for w in base.warnings() {
        observer.warning(&w);
    }
    run_job(farm, &scenes, BatchJob::Bake(BakeOptions { half: args.half }), &pool, observer)
}
