//! Frame batches: rendering one frame or a range of frames of a scene and writing each frame's
//! EXR and PNG, with the hierarchy's top level fixed for the whole shot (lgh.md §2: level
//! counts that change between frames flicker). Owns the EXR metadata of a render.

mod frame_batch;

pub use frame_batch::{parse_frames, render_and_write, shot_top_level, FrameOutcome};
