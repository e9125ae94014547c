//! Rust-owned sparse grids: the render-ready form of a VDB grid. Owns storage (8³ blocks with a
//! block table), the index↔world transform and lookups (point, trilinear, block maxima). Knows
//! nothing of OpenVDB (it consumes `vdb::RawFloatGrid`) nor of what the values mean.

mod sparse_grid;
mod transform;

pub use sparse_grid::{block_exit, floor_ivec3, local_coord, local_index, Block, SparseGrid, BLOCK_DIM, BLOCK_VOXELS};
pub use transform::{GridTransform, IndexPoint};
