//! A frame's volume data: which VDB grids play which role ([`GridBinding`]), where the voxels
//! are in the shot's world ([`GridPlacement`]: [`VoxelCenters`] and [`VolumeTransform`]) and the
//! loaded, validated sparse grids of one frame ([`FrameGrids`]), velocity included ([`VelocitySource`]). Owns grid-name resolution,
//! placement and value validation; knows nothing of optics or lighting.

mod frame_grids;
mod grid_binding;
mod grid_placement;
mod velocity_binding;
mod velocity_unit;
mod volume_transform;
pub(crate) mod voxel_centers;

pub use frame_grids::FrameGrids;
pub use grid_binding::{AliasTable, GridBinding, GridRole};
pub use grid_placement::GridPlacement;
pub use velocity_binding::{VelocitySource, VELOCITY_ALIASES};
pub use velocity_unit::VelocityUnit;
pub use volume_transform::{Scale, VolumeTransform};
pub use voxel_centers::{blender_mantaflow_evidence, VoxelCenters};
