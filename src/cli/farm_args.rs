//! [`FarmArgs`]: the flags `render` and `bake` share for frame ranges on a farm (`--frames`,
//! `--shot-frames`, `--frame-offset`, `--skip-existing`, `--stats`, `--progress`), and
//! [`plan_frames`], which turns them and the scene into the frames of the run — with the
//! shot's levels fixed for every chunk of it; and the run around them (`-o`, the thread pool,
//! [`run_job`] with what it prints of each frame).

use std::path::{Path, PathBuf};

use clap::Args;

use super::batch_observer::ProgressDialect;
use crate::batch::{
    run_frames, shot_levels, BatchObserver, BatchOptions, FrameEvent, FrameJob, FrameOutcome, FrameSpec,
};
use crate::error::Error;
use crate::render::{format_bytes, peak_memory_bytes};
use crate::scene::{expand_frame_pattern, SceneFile};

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

/// The frames of a run and the inputs its planning read.
pub struct FramePlan {
    /// One scene per frame, in order (a single frame without `--frames`).
    pub scenes: Vec<SceneFile>,
    /// The caches the shot's levels were read from: inputs too, though this task may run none.
    pub shot_caches: Vec<PathBuf>,
}

impl FarmArgs {
    pub fn dialect(&self) -> ProgressDialect {
        ProgressDialect::resolve(self.progress.as_deref(), self.quiet)
    }

    /// Whether this is a batch (`--frames`): failures are per frame.
    pub fn batch(&self) -> bool {
        self.frames.is_some()
    }
}

/// The frames `farm` asks of `base` (whose output keys, `outputs`, must carry a frame pattern
/// in a batch and none in a single run). In a shot of more than one frame the levels are read
/// from every cache of the shot and fixed in `base` and each frame's scene.
pub fn plan_frames(
    farm: &FarmArgs,
    base: &mut SceneFile,
    outputs: &[(&str, Option<String>)],
    pool: &rayon::ThreadPool,
    observer: &dyn BatchObserver,
) -> Result<FramePlan, Error> {
    for (flag, given) in [
        ("--shot-frames", farm.shot_frames.is_some()),
        ("--frame-offset", farm.frame_offset.is_some()),
        ("--skip-existing", farm.skip_existing),
    ] {
        if given && farm.frames.is_none() {
            return Err(Error::Usage(format!("{flag} needs --frames (the frames this task runs)")));
        }
    }
    let offset = farm.frame_offset.unwrap_or(0);
    let chatty = farm.dialect() != ProgressDialect::None;
    let Some(spec) = &farm.frames else {
        if expand_frame_pattern(&base.volume.path, 0).is_some() {
            return Err(Error::Usage(format!(
                "volume.path '{}' has a frame pattern: say which frames to run with --frames (e.g. --frames 16 or --frames 1-48)",
                base.volume.path
            )));
        }
        // An output named with a frame pattern would be written literally, `o.{frame:04}.exr`.
        if let Some((key, path)) = outputs
            .iter()
            .find_map(|(k, p)| p.as_ref().filter(|p| expand_frame_pattern(p, 0).is_some()).map(|p| (k, p)))
        {
            return Err(Error::Usage(format!(
                "{key} '{path}' has a frame pattern: say which frames to run with --frames (e.g. --frames 16)"
            )));
        }
        return Ok(FramePlan { scenes: vec![base.for_single_frame()?], shot_caches: Vec::new() });
    };
    let frames = FrameSpec::parse("--frames", spec).map_err(Error::Usage)?;
    let shot = match &farm.shot_frames {
        Some(s) => FrameSpec::parse("--shot-frames", s).map_err(Error::Usage)?,
        None => frames.clone(),
    };
    let in_shot: rustc_hash::FxHashSet<i64> = shot.frames().iter().copied().collect();
    if let Some(f) = frames.frames().iter().find(|f| !in_shot.contains(f)) {
        return Err(Error::Usage(format!(
            "--frames '{spec}': frame {f} is not in --shot-frames '{}'",
            farm.shot_frames.as_deref().unwrap_or_default()
        )));
    }
    let mut shot_caches = Vec::new();
    if shot.frames().len() > 1 || farm.shot_frames.is_some() {
        let mut levels = pool.install(|| shot_levels(base, shot.frames(), offset, observer))?;
        shot_caches = std::mem::take(&mut levels.caches);
        let (fire, unreadable) = (levels.fire, &levels.unreadable);
        // The scene's `top_level` wins over the shot's own.
        let top = base.lighting.top_level.unwrap_or(levels.top);
        if chatty {
            let left_out = if unreadable.is_empty() {
                String::new()
            } else {
                format!(" (unreadable, left out: {})", join(unreadable))
            };
            err!(
                "shot: {} frames, hierarchy top level {top} and fire level {fire} for all of them{left_out}",
                shot.frames().len()
            );
        }
        base.lighting.top_level = Some(top);
        base.lighting.shot_fire_level = Some(fire);
    }
    let scenes = frames.frames().iter().map(|&f| base.for_shot_frame(f, offset)).collect::<Result<_, _>>()?;
    Ok(FramePlan { scenes, shot_caches })
}

/// Every file a run reads, which no output may replace: each frame's scene file, camera file
/// and cache ([`SceneFile::input_files`]), and the shot's caches read only for its levels.
pub fn run_inputs(scenes: &[SceneFile], shot_caches: &[PathBuf]) -> Vec<PathBuf> {
    let mut inputs: Vec<PathBuf> = scenes.iter().flat_map(SceneFile::input_files).collect();
    inputs.extend(shot_caches.iter().cloned());
    inputs
}

/// `--threads` and `--force` as scene overrides (`render.threads`; both limits lifted).
pub fn push_run_overrides(o: &mut Vec<String>, threads: Option<usize>, force: bool) {
    if let Some(n) = threads {
        o.push(format!("render.threads={n}"));
    }
    if force {
        o.push("render.memory_limit=0".into());
        o.push("render.time_limit=0".into());
    }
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
    job: FrameJob,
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
fn report_event(scene: &SceneFile, event: FrameEvent<'_>, batch: bool) {
    let frame = scene.frame.map(|f| format!("frame {f}: ")).unwrap_or_default();
    match event {
        FrameEvent::Skipped(why) => err!("{frame}skipped: {why}"),
        FrameEvent::Incomplete(why) => err!("{why}; making it again"),
        // A single run's error is the command's own (printed once, by main).
        FrameEvent::Failed(e) if batch => err!("pyrolight: error: {frame}{e}"),
        FrameEvent::Failed(_) => {}
        FrameEvent::Rendered(outcome) => report_frame(&frame, outcome),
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

/// Frames as a spec (`1-3, 7`): consecutive runs as ranges, at most [`MAX_LISTED_RUNS`] of
/// them and then how many frames are left unnamed.
fn join(frames: &[i64]) -> String {
    let mut runs: Vec<(i64, i64)> = Vec::new();
    for &f in frames {
        match runs.last_mut() {
            Some((_, last)) if last.checked_add(1) == Some(f) => *last = f,
            _ => runs.push((f, f)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(MAX_LISTED_RUNS)
        .map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") })
        .collect();
    if runs.len() > MAX_LISTED_RUNS {
        let named: u64 = runs[..MAX_LISTED_RUNS].iter().map(|(a, b)| b.abs_diff(*a) + 1).sum();
        parts.push(format!("and {} more frames", frames.len() as u64 - named));
    }
    parts.join(", ")
}

const MAX_LISTED_RUNS: usize = 12;

#[cfg(test)]
mod tests {
    #[test]
    fn frame_lists_read_as_ranges() {
        assert_eq!(super::join(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(
            super::join(&[i64::MAX - 1, i64::MAX, i64::MIN]),
            format!("{}-{}, {}", i64::MAX - 1, i64::MAX, i64::MIN)
        );
        let sparse: Vec<i64> = (0..100).map(|i| i * 2).collect();
        assert_eq!(super::join(&sparse), "0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, and 88 more frames");
    }
}
