//! [`FarmArgs`]: the flags `render` and `bake` share for frame ranges on a farm (`--frames`,
//! `--shot-frames`, `--frame-offset`, `--skip-existing`, `--stats`, `--progress`), as the
//! [`ShotRequest`] that [`plan_frames`](crate::batch::plan_frames) turns into the frames of the
//! run; and the run around them (`-o`, the thread pool, [`run_job`] with what it prints of each
//! frame).

use std::path::{Path, PathBuf};

use clap::Args;

use super::batch_observer::ProgressDialect;
pub use crate::batch::run_inputs;
use crate::batch::{run_frames, BatchEvent, BatchJob, BatchObserver, BatchOptions, FrameOutcome, ShotRequest};
use crate::error::Error;
use crate::render::{format_bytes, peak_memory_bytes};
use crate::scene::{SceneFile, SceneFlags};

#[derive(Args, Debug)]
pub struct FarmArgs {
    /// Frames to run: N, A-B, A-B:STEP, A-BxSTEP or lists (1,5,10-20); negative frames
    /// allowed. `volume.path` and the outputs need a frame pattern ({frame:04}, ####, $F4,
    /// %04d). A frame that fails does not stop the others (exit 8 at the end).
    #[arg(long, allow_hyphen_values = true)]
    pub frames: Option<String>,
    /// The whole shot these frames belong to (same syntax): the hierarchy's top level comes
    /// from all of its caches, so that every chunk of the shot lights the same.
    #[arg(long, allow_hyphen_values = true, value_name = "SPEC")]
    pub shot_frames: Option<String>,
    /// Cache frame = shot frame + N (outputs keep the shot frame).
    #[arg(long, allow_hyphen_values = true, value_name = "N")]
    pub frame_offset: Option<i64>,
    /// Skip a frame whose outputs are complete (read whole); a truncated one is made again.
    #[arg(long)]
    pub skip_existing: bool,
    /// Write one JSON line per frame (status, timings, lights, memory, settings) to FILE,
    /// rewritten atomically after each frame.
    #[arg(long, value_name = "FILE.jsonl")]
    pub stats: Option<PathBuf>,
    /// Progress: auto (a bar on a terminal, plain otherwise), bar, plain, openjd, none.
    #[arg(long, value_parser = ["auto", "bar", "plain", "openjd", "none"])]
    pub progress: Option<String>,
    /// Print no progress (timings are still printed): --progress none.
    #[arg(long, short)]
    pub quiet: bool,
}

impl FarmArgs {
    pub fn dialect(&self) -> ProgressDialect {
        ProgressDialect::resolve(self.progress.as_deref(), self.quiet)
    }

    /// Whether this is a batch (`--frames`): failures are per frame.
    pub fn batch(&self) -> bool {
        self.frames.is_some()
    }

    /// The frames these flags ask for, for [`plan_frames`](crate::batch::plan_frames).
    pub fn shot_request(&self) -> ShotRequest<'_> {
        ShotRequest {
            frames: self.frames.as_deref(),
            shot_frames: self.shot_frames.as_deref(),
            frame_offset: self.frame_offset,
            skip_existing: self.skip_existing,
        }
    }

    /// Where [`plan_frames`](crate::batch::plan_frames) says what it fixed for the shot: on
    /// stderr unless progress is off.
    pub fn shot_note(&self) -> impl FnMut(&str) {
        let chatty = self.dialect() != ProgressDialect::None;
        move |line: &str| {
            if chatty {
                err!("{line}");
            }
        }
    }
}

/// `--threads` and `--force` as scene flags (`render.threads`; both limits lifted).
pub fn run_flags(threads: Option<usize>, force: bool) -> SceneFlags {
    SceneFlags { threads, lift_limits: force, ..SceneFlags::default() }
}

/// `-o PATH` as the run's output path (absolute; a frame pattern only as the syntax allows).
pub fn set_output(base: &mut SceneFile, o: &Path) -> Result<(), Error> {
    base.output.path = std::path::absolute(o).unwrap_or_else(|_| o.to_path_buf()).display().to_string();
    match crate::scene::frame_pattern_problem(&base.output.path) {
        Some(problem) => Err(Error::Usage(format!("-o '{}': {problem}", o.display()))),
        None => Ok(()),
    }
}

/// The run's thread pool (`render.threads`; 0: every core).
pub fn thread_pool(base: &SceneFile) -> Result<rayon::ThreadPool, Error> {
    rayon::ThreadPoolBuilder::new().num_threads(base.render.threads).build().map_err(|e| Error::Internal(e.to_string()))
}

/// Runs `job` over the planned `scenes` on `pool` (skipping, stats and isolation as the farm
/// flags ask), prints each frame's end, and folds the outcomes into the run's result.
pub fn run_job(
    farm: &FarmArgs,
    scenes: &[SceneFile],
    job: BatchJob,
    pool: &rayon::ThreadPool,
    observer: &dyn BatchObserver,
) -> Result<(), Error> {
    let batch = farm.batch();
    let options = BatchOptions { skip_existing: farm.skip_existing, stats: farm.stats.as_deref(), job };
    let report =
        pool.install(|| run_frames(scenes, options, observer, &mut |scene, event| report_event(scene, event, batch)))?;
    report.into_result(batch)
}

/// What a run prints of a frame's end (on stderr; stdout stays free for pipes).
fn report_event(scene: &SceneFile, event: BatchEvent<'_>, batch: bool) {
    let frame = scene.frame.map(|f| format!("frame {f}: ")).unwrap_or_default();
    match event {
        BatchEvent::Skipped(why) => err!("{frame}skipped: {why}"),
        BatchEvent::Incomplete(why) => err!("{why}; making it again"),
        // A single run's error is the command's own (printed once, by main).
        BatchEvent::Failed(e) if batch => err!("pyrolight: error: {frame}{e}"),
        BatchEvent::Failed(_) => {}
        BatchEvent::Rendered(outcome) => report_frame(&frame, outcome),
    }
}

/// The lines of a frame written: its files, and its stage timings with the peak memory.
fn report_frame(frame: &str, outcome: &FrameOutcome) {
    let t = &outcome.timings;
    let total: f64 = t.rows().iter().map(|r| r.1).sum();
    let line: Vec<String> = t.rows().iter().map(|(n, s)| format!("{n} {s:.2} s")).collect();
    err!(
        "{frame}wrote {}{}",
        outcome.output.display(),
        outcome.png.as_ref().map(|p| format!(" and {}", p.display())).unwrap_or_default()
    );
    let peak = peak_memory_bytes().map(|b| format!(", peak memory {}", format_bytes(b))).unwrap_or_default();
    err!("{frame}timings: {} (total {total:.2} s){peak}", line.join(", "));
}
