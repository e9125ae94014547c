//! A frame's volume data: which VDB grids play which role ([`GridBinding`]) and the loaded,
//! validated sparse grids of one frame ([`FrameGrids`]). Owns grid-name resolution and value
//! validation; knows nothing of optics or lighting.

mod frame_grids;
mod grid_binding;

pub use frame_grids::FrameGrids;
pub use grid_binding::{GridBinding, GridRole};
