//! Test fixtures: VDB files of float and vec3s grids written from Rust data (the integration
//! tests, benchmarks and the failure cases make their own caches). Public only with the cargo
//! feature `fixtures`, which the tests and benchmarks enable.

use super::bridge::ffi;
use super::{path_str, CacheFile, VdbError};

/// A float grid to write as a test fixture.
#[derive(Debug, Clone, Default)]
pub struct FixtureGrid {
    pub name: String,
    pub background: f32,
    pub voxel_size: f64,
    /// Give the grid a frustum (non-linear) transform.
    pub frustum: bool,
    pub voxels: Vec<([i32; 3], f32)>,
    /// Active tiles (origin a multiple of `tile_size`), all of edge `tile_size` (8, 128 or 4096).
    pub tiles: Vec<([i32; 3], f32)>,
    pub tile_size: i32,
    /// Non-zero: write Blender Mantaflow's per-grid metadata (`file_base_resolution` = this,
    /// `file_voxel_size`), so the file looks like a Mantaflow cache.
    pub base_resolution: [i32; 3],
}

/// Writes float grids to a VDB file (used by tests to make their own fixtures).
pub fn write_fixture(file: &CacheFile, grids: &[FixtureGrid]) -> Result<(), VdbError> {
    write_fixture_with_vectors(file, grids, &[])
}

/// Writes float and vec3s grids to one VDB file (fixtures with a velocity).
pub fn write_fixture_with_vectors(
    file: &CacheFile,
    grids: &[FixtureGrid],
    vectors: &[VectorFixtureGrid],
) -> Result<(), VdbError> {
    let path = path_str(file)?;
    let specs: Vec<ffi::FloatGridSpec> = grids
        .iter()
        .map(|g| ffi::FloatGridSpec {
            name: g.name.clone(),
            background: g.background,
            voxel_size: g.voxel_size,
            frustum: g.frustum,
            voxel_coords: g.voxels.iter().flat_map(|(c, _)| *c).collect(),
            voxel_values: g.voxels.iter().map(|(_, v)| *v).collect(),
            tile_origins: g.tiles.iter().flat_map(|(c, _)| *c).collect(),
            tile_values: g.tiles.iter().map(|(_, v)| *v).collect(),
            tile_size: if g.tile_size == 0 { 8 } else { g.tile_size },
            base_resolution: g.base_resolution,
        })
        .collect();
    let vector_specs: Vec<ffi::VectorGridSpec> = vectors
        .iter()
        .map(|g| ffi::VectorGridSpec {
            name: g.name.clone(),
            voxel_size: g.voxel_size,
            staggered: g.staggered,
            voxel_coords: g.voxels.iter().flat_map(|(c, _)| *c).collect(),
            voxel_values: g.voxels.iter().flat_map(|(_, v)| *v).collect(),
        })
        .collect();
    ffi::write_grids(path, &specs, &vector_specs).map_err(|e| VdbError::from_shim(file, None, e))
}

/// A vec3s grid to write as a test fixture.
#[derive(Debug, Clone, Default)]
pub struct VectorFixtureGrid {
    pub name: String,
    pub voxel_size: f64,
    /// OpenVDB's `staggered` class (a MAC grid).
    pub staggered: bool,
    pub voxels: Vec<([i32; 3], [f32; 3])>,
}

/// Writes a file holding one vec3s grid with one voxel (fixture for the wrong-type tests).
pub fn write_vector_fixture(file: &CacheFile, name: &str) -> Result<(), VdbError> {
    let grid = VectorFixtureGrid {
        name: name.into(),
        voxel_size: 1.0,
        voxels: vec![([1, 2, 3], [1.0, 0.0, 0.0])],
        ..Default::default()
    };
    write_vector_fixtures(file, &[grid])
}

/// Writes vec3s grids to a VDB file.
pub fn write_vector_fixtures(file: &CacheFile, grids: &[VectorFixtureGrid]) -> Result<(), VdbError> {
    write_fixture_with_vectors(file, &[], grids)
}
