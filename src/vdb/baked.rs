//! Baked VDBs: a cache's grids copied whole with a vec3 grid added ([`write_baked`]), and the
//! check that a cache can be copied so ([`check_bake_input`]); shim failures become errors that
//! name the input (file, frame, grid) or the output.

use std::path::Path;

use super::bridge::ffi;
use super::{list_grids, path_str, CacheFile, VdbError};

/// A vec3 grid to write beside the grids of a cache ([`write_baked`]): 8³ blocks in the index
/// space of the cache's grid `transform_of`.
#[derive(Debug, Clone, Default)]
pub struct BakedGrid {
    pub name: String,
    pub transform_of: String,
    /// Block origins (multiples of 8) and their 512 vectors in OpenVDB's voxel order
    /// (x*64 + y*8 + z); zero vectors are left inactive.
    pub blocks: Vec<([i32; 3], Vec<[f32; 3]>)>,
    /// Saved as half floats.
    pub half: bool,
    /// String metadata of the grid.
    pub metadata: Vec<(String, String)>,
}

/// The grid a shim message is about: the first `'…'` after "grid ".
fn grid_in_message(what: &str) -> Option<&str> {
    let rest = what.split_once("grid '")?.1;
    rest.split_once('\'').map(|(name, _)| name)
}

/// Maps a shim failure reading `input` for a bake to an error naming the input (and the grid
/// the message names, else `fallback_grid`), or `None` when it is not about the input.
fn bake_input_error(input: &CacheFile, fallback_grid: Option<&str>, e: &cxx::Exception) -> Option<VdbError> {
    let what = e.what();
    let about_input = ["corrupt: ", "grid_missing: ", "truncated: ", "bad_values: ", "missing: "];
    if !about_input.iter().any(|p| what.starts_with(p)) {
        return None;
    }
    let grid = grid_in_message(what).or(fallback_grid).unwrap_or("").to_string();
    let detail = what.split_once(": ").map_or(what, |(_, d)| d).to_string();
    let file = input.clone();
    Some(match what.split_once(": ").map_or("", |(k, _)| k) {
        "missing" => VdbError::Missing { file },
        "truncated" => VdbError::Truncated { file, detail },
        "bad_values" => VdbError::BadValues {
            file,
            grid,
            detail: format!(
                "{}; bake copies every grid of the cache and writes none a host cannot use: remove the grid or \
                 repair the cache",
                detail.split_once("': ").map_or(detail.as_str(), |(_, d)| d)
            ),
        },
        "grid_missing" => VdbError::GridMissing { file, grid, available: String::new() },
        _ => VdbError::Corrupt { file, detail },
    })
}

/// Checks that every grid of `input` can be copied into a bake whole, as [`write_baked`]
/// copies them: its descriptors within the file, each grid read fully with as many active
/// voxels as its `file_voxel_count` metadata says, and no NaN or infinite value (float, double
/// and vector grids; `pyrolight info` counts a float grid's). Errors name the file, frame and
/// grid.
pub fn check_bake_input(input: &CacheFile) -> Result<(), VdbError> {
    let in_path = path_str(input)?;
    list_grids(input)?;
    ffi::check_bake_input(in_path)
        .map_err(|e| bake_input_error(input, None, &e).unwrap_or_else(|| VdbError::from_shim(input, None, e)))
}

/// Writes `output`: every grid of `input` copied as the file holds it (names, types,
/// transforms and metadata; a grid named as `grid` is replaced), each checked first as
/// [`check_bake_input`] checks it, and `grid`, with the input's file metadata plus
/// `file_meta`. Errors name the input (it cannot be read or copied whole) or the output.
pub fn write_baked(
    input: &CacheFile,
    output: &Path,
    grid: &BakedGrid,
    file_meta: &[(String, String)],
) -> Result<(), VdbError> {
    let in_path = path_str(input)?;
    // The grid descriptors against the file's size (a cut file), before any grid is read.
    list_grids(input)?;
    let out_file = CacheFile { path: output.to_path_buf(), frame: input.frame, memory: None };
    let out_path = path_str(&out_file)?;
    if let Some((_, v)) = grid.blocks.iter().find(|(_, v)| v.len() != 512) {
        return Err(VdbError::Write { file: out_file, detail: format!("a block of {} values, not 512", v.len()) });
    }
    let entries = |m: &[(String, String)]| -> Vec<ffi::MetaEntry> {
        m.iter().map(|(k, v)| ffi::MetaEntry { key: k.clone(), value: v.clone() }).collect()
    };
    let baked = ffi::BakedVectorGrid {
        name: grid.name.clone(),
        transform_of: grid.transform_of.clone(),
        leaf_origins: grid.blocks.iter().flat_map(|(o, _)| *o).collect(),
        leaf_values: grid.blocks.iter().flat_map(|(_, v)| v.iter().flatten().copied()).collect(),
        half: grid.half,
        metadata: entries(&grid.metadata),
    };
    ffi::write_baked(in_path, out_path, &baked, &entries(file_meta)).map_err(|e| {
        // The input's failures name the input; the rest are the output's.
        bake_input_error(input, Some(&grid.transform_of), &e).unwrap_or_else(|| VdbError::from_shim(&out_file, None, e))
    })
}
