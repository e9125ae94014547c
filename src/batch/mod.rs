//! Frame batches: rendering (or baking) one frame or a range of frames of a scene and writing
//! each frame's EXR and PNG (or baked VDB), with the hierarchy's top level fixed for the whole
//! shot (lgh.md §2: level counts that change between frames flicker). Owns the EXR metadata of
//! a render, frame specs ([`FrameSpec`]), shot planning ([`plan_frames`]: one scene per frame
//! of a run), the loop of a batch with its failure isolation and exit code ([`run_frames`]) and
//! the per-frame stats of a batch ([`StatsFile`]).

mod batch_run;
mod frame_bake;
mod frame_batch;
mod frame_spec;
mod frame_stats;
mod shot_plan;

pub use batch_run::{run_frames, BatchEvent, BatchJob, BatchObserver, BatchOptions, BatchReport};
pub use frame_bake::{bake_and_write, BakeOptions};
pub use frame_batch::{render_and_write, rendered_outputs, shot_levels, write_rendered, FrameOutcome, ShotLevels};
pub use frame_spec::FrameSpec;
pub use frame_stats::{FrameStats, StatsFile};
pub use shot_plan::{plan_frames, run_inputs, ShotPlan, ShotRequest};
