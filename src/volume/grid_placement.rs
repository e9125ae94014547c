//! [`GridPlacement`]: the one place that decides where a cache's voxels are in the shot's world:
//! the file's index → world transform, the half-voxel shift of [`VoxelCenters`], then the
//! [`VolumeTransform`]. Every grid of a frame gets the same placement, so lights, shadows, the
//! camera march and bounds all follow it.

use glam::DAffine3;

use super::volume_transform::placed_world_from_index;
use super::{VolumeTransform, VoxelCenters};
use crate::vdb::{index_box_world_bounds, GridMeta};

/// How a frame's grids are placed in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPlacement {
    pub voxel_centers: VoxelCenters,
    pub world_from_file: DAffine3,
}

impl GridPlacement {
    /// As the file says: voxels at their integer index, no transform.
    pub const FILE: GridPlacement =
        GridPlacement { voxel_centers: VoxelCenters::Index, world_from_file: DAffine3::IDENTITY };

    pub fn new(voxel_centers: VoxelCenters, transform: &VolumeTransform) -> Self {
        GridPlacement { voxel_centers, world_from_file: transform.world_from_local() }
    }

    /// The placement resolved for a file with these grids (`auto` decided) and why.
    pub fn resolve(&self, grids: &[GridMeta]) -> (GridPlacement, &'static str) {
        let (voxel_centers, why) = self.voxel_centers.resolve(grids);
        (GridPlacement { voxel_centers, ..*self }, why)
    }

    /// A grid's index → world matrix (column-major) after this placement (resolved: `auto`
    /// counts as `index`).
    pub fn world_from_index(&self, file_world_from_index: &[f64; 16]) -> [f64; 16] {
        placed_world_from_index(file_world_from_index, self.voxel_centers.index_offset(), &self.world_from_file)
    }

    /// World bounds of the voxels ijk in [min, max] (inclusive; each voxel covers ±½ around its
    /// value's point), after this placement; `None` when min > max.
    pub fn world_bounds(&self, meta: &GridMeta) -> Option<([f64; 3], [f64; 3])> {
        index_box_world_bounds(&self.world_from_index(&meta.world_from_index), meta.index_min, meta.index_max)
    }
}
