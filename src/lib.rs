//! pyrolight: renders self-illuminating explosions from OpenVDB caches with the Lighting Grid
//! Hierarchy (Yuksel & Yuksel 2017). The modules follow the data flow:
//!
//! `vdb` (the OpenVDB shim, the only module that sees cxx) → `grid` (block-sparse grids) →
//! `volume` (bound, validated grids of a frame) → `medium` and `emission` (optics) and `motion`
//! (the medium advected over a shutter) → `lights` (one light per emissive voxel) → `lgh` (the
//! hierarchy and its twin) → `shadow` (filtered density, shadow maps, exact twin) and `surface`
//! (the planes beside the smoke) → `render` (camera, integrator, illumination cache) →
//! `output` (EXR, PNG) → `batch` (frames of a shot) → `cli` (commands); `eval` (image metrics)
//! sits beside `batch`. `scene` parses scene files into the editable scene (every table's
//! settings), which `render` lowers; `sampling` holds the per-pixel random streams; `error`
//! holds the crate error and the exit codes.

// Negated comparisons (`!(x >= 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over voxels and colour channels that fill several arrays at once.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod cli;
pub mod emission;
pub mod error;
pub mod eval;
pub mod grid;
pub mod lgh;
pub mod lights;
pub mod medium;
pub mod motion;
pub mod output;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shadow;
pub mod surface;
pub mod vdb;
pub mod volume;

pub use error::Error;
