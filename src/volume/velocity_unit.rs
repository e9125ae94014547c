//! [`VelocityUnit`]: what a velocity grid's values mean (`volume.velocity_unit`), as each
//! simulation tool writes them.

use serde::{Deserialize, Serialize};

/// What a velocity grid's values mean (`volume.velocity_unit`), before `volume.velocity_scale`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityUnit {
    /// World units per second (Houdini, EmberGen, Cycles' default).
    Second,
    /// World units per frame.
    Frame,
    /// Voxels of the velocity grid per frame, along its index axes (Blender Mantaflow's
    /// velocity, measured: see the README).
    VoxelsPerFrame,
}
