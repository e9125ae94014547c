//! [`run_frames`]: the loop of a batch — for each frame, skip it if its outputs are complete
//! (`--skip-existing`), else render (or bake, [`BatchJob`]) and write it, isolated from the other frames' failures;
//! record each in the stats file; fold the outcomes into one exit code ([`BatchReport`]). It
//! tells its caller what happened per frame ([`BatchEvent`]) and prints nothing: the CLI says it.

use std::path::{Path, PathBuf};

use super::frame_bake::{bake_and_write, BakeOptions};
use super::frame_batch::{render_and_write, FrameOutcome};
use super::frame_stats::{FrameStats, StatsFile};
use crate::error::{exit_code, Error};
use crate::render::Observer;
use crate::scene::SceneFile;

/// The renderer's observer plus the frame boundaries of a batch.
pub trait BatchObserver: Observer {
    /// Frame `index` of `count` (0-based) starts.
    fn begin_frame(&self, index: usize, count: usize, frame: Option<i64>);
    /// The frame that began last is over: `outcome` is `done`, `skipped` or `failed`.
    fn end_frame(&self, outcome: &str);
}

/// What a batch makes of each frame.
#[derive(Debug, Clone, Copy, Default)]
pub enum BatchJob {
    /// An image: EXR and PNG preview (`render`).
    #[default]
    Render,
    /// A baked VDB at the scene's output path (`bake`).
    Bake(BakeOptions),
}

/// What a batch does besides rendering.
#[derive(Debug, Clone, Copy, Default)]
pub struct BatchOptions<'a> {
    /// Skip a frame whose outputs are complete (its EXR, PNG and deep EXR, if wanted; or its
    /// baked VDB).
    pub skip_existing: bool,
    /// The `--stats` file, rewritten after every frame.
    pub stats: Option<&'a Path>,
    pub job: BatchJob,
}

/// One frame's end, for the caller to report.
pub enum BatchEvent<'e> {
    /// Not rendered: its outputs are complete (why).
    Skipped(String),
    /// `--skip-existing` found one of its outputs incomplete (why): it is rendered again.
    Incomplete(String),
    Rendered(&'e FrameOutcome),
    Failed(&'e Error),
}

/// What a batch did.
pub struct BatchReport {
    pub total: usize,
    /// The frames that failed, in order, with their errors.
    pub failures: Vec<(Option<i64>, Error)>,
}

impl BatchReport {
    /// The batch's result: `Ok` when no frame failed; a single render's own error; else
    /// [`Error::FramesFailed`] with every frame failing the same way carrying that way's code
    /// (a wrong path for the whole shot reads as exit 3), and "some frames failed" otherwise.
    pub fn into_result(mut self, batch: bool) -> Result<(), Error> {
        if self.failures.is_empty() {
            return Ok(());
        }
        if !batch && self.total == 1 {
            return Err(self.failures.remove(0).1);
        }
        let first = self.failures[0].1.exit_code();
        let same = self.failures.len() == self.total && self.failures.iter().all(|(_, e)| e.exit_code() == first);
        Err(Error::FramesFailed {
            failed: self.failures.iter().map(|(f, _)| f.unwrap_or_default()).collect(),
            total: self.total,
            code: if same { first } else { exit_code::FRAMES_FAILED },
        })
    }
}

/// Renders `scenes` in order on the current thread pool. A frame that fails does not stop the
/// others; a stats file that cannot be written stops the batch (its error is returned).
pub fn run_frames(
    scenes: &[SceneFile],
    options: BatchOptions<'_>,
    observer: &dyn BatchObserver,
    on_event: &mut dyn FnMut(&SceneFile, BatchEvent<'_>),
) -> Result<BatchReport, Error> {
    let mut stats = options.stats.map(StatsFile::new);
    let mut failures = Vec::new();
    for (i, scene) in scenes.iter().enumerate() {
        observer.begin_frame(i, scenes.len(), scene.frame);
        if options.skip_existing {
            match existing_outputs(scene, options.job) {
                Existing::Complete(why) => {
                    observer.end_frame("skipped");
                    on_event(scene, BatchEvent::Skipped(why));
                    if let Some(s) = &mut stats {
                        s.push(&FrameStats::new(scene, "skipped"))?;
                    }
                    continue;
                }
                Existing::Incomplete(why) => on_event(scene, BatchEvent::Incomplete(why)),
                Existing::Absent => {}
            }
        }
        let outcome = match options.job {
            BatchJob::Render => render_and_write(scene, observer),
            BatchJob::Bake(bake) => bake_and_write(scene, bake, observer),
        };
        observer.end_frame(if outcome.is_ok() { "done" } else { "failed" });
        match outcome {
            Ok(o) => {
                on_event(scene, BatchEvent::Rendered(&o));
                if let Some(s) = &mut stats {
                    s.push(&FrameStats::rendered(scene, &o))?;
                }
            }
            Err(e) => {
                on_event(scene, BatchEvent::Failed(&e));
                if let Some(s) = &mut stats {
                    s.push(&FrameStats::failed(scene, &e))?;
                }
                failures.push((scene.frame, e));
            }
        }
    }
    Ok(BatchReport { total: scenes.len(), failures })
}

/// For `--skip-existing`: whether this frame's outputs are already complete, each checked
/// whole (its EXR reads fully, its PNG, if one is wanted, decodes fully, its deep EXR, if one
/// is wanted, holds every chunk; or its baked VDB reads whole). A wanted output that is absent
/// makes the frame absent.
fn existing_outputs(scene: &SceneFile, job: BatchJob) -> Existing {
    let exr = scene.output_path();
    if !exr.exists() {
        return Existing::Absent;
    }
    if let BatchJob::Bake(_) = job {
        return match crate::output::check_complete_bake(&exr) {
            Ok(()) => Existing::Complete(format!("{} is complete", exr.display())),
            Err(why) => Existing::Incomplete(why),
        };
    }
    if let Err(why) = crate::output::check_complete_exr(&exr) {
        return Existing::Incomplete(format!("{}: {why}", exr.display()));
    }
    let others: [(Option<PathBuf>, CompleteCheck); 2] = [
        (scene.png_path(), crate::output::check_complete_png),
        (scene.deep_path(), crate::output::check_complete_deep_exr),
    ];
    let wanted: Vec<_> = others.into_iter().filter_map(|(p, check)| p.map(|p| (p, check))).collect();
    if wanted.iter().any(|(p, _)| !p.exists()) {
        return Existing::Absent;
    }
    for (path, check) in &wanted {
        if let Err(why) = check(path) {
            return Existing::Incomplete(format!("{}: {why}", path.display()));
        }
    }
    Existing::Complete(format!("{} is complete", exr.display()))
}

/// Whether an existing output is whole (`Ok`) or why not.
type CompleteCheck = fn(&Path) -> Result<(), String>;

enum Existing {
    Absent,
    Complete(String),
    Incomplete(String),
}
