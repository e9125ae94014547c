//! The frame wing: a frame's inputs loaded once, the per-method pipeline that lowers them into
//! lights, hierarchy, shadows and lighting and renders or bakes the frame, its cost estimate and
//! the observer the stages report to. Owns the order of the stages; writes no files.

pub(crate) mod frame_cost;
pub(crate) mod frame_inputs;
pub(crate) mod frame_plan;
pub(crate) mod level_policy;
pub(crate) mod lit_frame;
pub(crate) mod pipeline;
pub(crate) mod shutter_energy;
