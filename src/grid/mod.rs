//! Rust-owned sparse grids: the render-ready form of a VDB grid. Owns storage (8³ blocks found
//! through a sparse two-level index), the index arithmetic they share, the index↔world transform, lookups (point, trilinear,
//! block maxima, empty cells), vector grids as three components (cell-centred or staggered), grids packed eight
//! values a voxel for lookups that read them together, the per-block
//! majorants that tracking walks, and sets of voxels. Knows nothing of
//! OpenVDB (it consumes `vdb::RawFloatGrid`) nor of what the values mean.

mod block_index;
mod dense_brick;
mod index_math;
mod majorant_grid;
mod packed_grid;
mod sparse_grid;
mod sparse_index;
mod transform;
mod velocity_grid;
mod voxel_set;

pub use block_index::BlockIndex;
pub use dense_brick::DenseBrick;
pub use index_math::{
    block_exit, box_corners, box_exit, corner_offset, floor_ivec3, local_coord, local_index, neighbour_offset,
    straddled_axes, trilinear, BLOCK_DIM, BLOCK_SHIFT, BLOCK_VOXELS,
};
pub use majorant_grid::{MajorantGrid, MajorantSource};
pub use packed_grid::{Lanes, Packed, PackedGrid, PACKED_CHANNELS};
pub use sparse_grid::{Block, SparseGrid};
pub use sparse_index::{Lookup, SparseIndex, SparseIndexBuilder, REGION_DIM, REGION_SHIFT};
pub use transform::{GridTransform, IndexPoint};
pub use velocity_grid::VelocityGrid;
pub use voxel_set::VoxelSet;
