//! Motion blur's model of the smoke's motion, below the renderer that samples it: the scene's
//! `[motion_blur]` ([`MotionBlurSettings`]: shutter length and position, frame rate), the
//! velocity's units ([`VelocityUnits`]) and the [`Advection`] of a point by the frame's velocity
//! over a shutter time. Knows grids and velocities; nothing of cameras, lighting or the scene
//! file (the scene assembles its settings, `render` samples its shutter).

mod advection;
mod motion_blur_settings;

pub use advection::{advected_grid, Advection, VelocityUnits, MAX_REACH_VOXELS};
pub use motion_blur_settings::{MotionBlurSettings, ShutterPosition};
