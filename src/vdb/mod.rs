//! The C++ boundary — OpenVDB (reading caches; writing bakes, `baked`), and OpenEXR's deep
//! images (`deep_exr`): the only module that sees cxx (`bridge`). It owns turning shim results
//! and exceptions into typed errors that name the file, frame and grid, and hands the rest of
//! the crate plain Rust data ([`GridMeta`], [`RawFloatGrid`]; a vector grid as three). What a
//! bake or a deep EXR holds is `crate::output`'s; building render data structures is
//! `crate::grid`'s. The test fixtures (`fixtures`) are public with the cargo feature `fixtures`.

mod baked;
mod bridge;
mod deep_exr;
mod memory_grids;
// The failure cases (`crate::eval`) write their caches with it in every build.
#[cfg_attr(not(feature = "fixtures"), allow(dead_code))]
pub(crate) mod fixtures;

use std::fmt;
use std::path::{Path, PathBuf};

pub use baked::{check_bake_input, write_baked, BakedGrid};
use bridge::ffi;
pub use bridge::ffi::GridMeta;
pub use deep_exr::{read_deep_exr, write_deep_exr, DeepImage};
#[cfg(feature = "fixtures")]
pub use fixtures::{
    write_fixture, write_fixture_with_vectors, write_vector_fixture, write_vector_fixtures, FixtureGrid,
    VectorFixtureGrid,
};
pub use memory_grids::{index_box_world_bounds, DenseCopy, DenseGrid, MemoryGrids, MemorySource};

/// A cache file as users see it in messages: its path and, where the name carries one
/// (`explosion.0016.vdb`), its frame number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CacheFile {
    pub path: PathBuf,
    pub frame: Option<i64>,
    /// Grids held in memory that stand for the file (`path` then only names them).
    pub memory: Option<MemorySource>,
}

impl CacheFile {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        let path = path.into();
        let frame = frame_number_of(&path);
        CacheFile { path, frame, memory: None }
    }

    /// A cache of a known frame (a frame range names its frames; no guess from the name).
    pub fn with_frame(path: impl Into<PathBuf>, frame: i64) -> Self {
        CacheFile { path: path.into(), frame: Some(frame), memory: None }
    }

    /// This cache read from `memory` instead of its file.
    pub fn in_memory(self, memory: Option<MemorySource>) -> Self {
        CacheFile { memory, ..self }
    }
}

impl fmt::Display for CacheFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(n) = self.frame {
            write!(f, " (frame {n})")?;
        }
        Ok(())
    }
}

/// The frame number in a cache file name: the trailing run of digits of the stem when it
/// follows a `.` or `_` separator, with an optional `-` sign directly after the separator, or
/// the whole stem when it is all digits (`explosion.0016.vdb` → 16, `fire_12.vdb` → 12,
/// `explosion.-003.vdb` → −3, `0042.vdb` → 42). Digits elsewhere in the name are not a frame
/// (`vec3_density.vdb`, `explosion_v2.vdb` → none).
pub fn frame_number_of(path: &Path) -> Option<i64> {
    let stem = path.file_stem()?.to_str()?;
    let digits_start = stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if digits_start == stem.len() {
        return None;
    }
    let head = &stem[..digits_start];
    let (head, sign) = match head.strip_suffix('-') {
        Some(h) if h.ends_with(['.', '_']) => (h, -1),
        _ => (head, 1),
    };
    if !(head.is_empty() && sign == 1 || head.ends_with(['.', '_'])) {
        return None;
    }
    stem[digits_start..].parse::<i64>().ok().map(|n| sign * n)
}

/// Why a cache could not be read. Every variant names the file (and frame); grid-level
/// variants name the grid.
#[derive(Debug, thiserror::Error)]
pub enum VdbError {
    #[error("{file}: file not found")]
    Missing { file: CacheFile },
    #[error("{file}: not an OpenVDB file: {detail}")]
    NotVdb { file: CacheFile, detail: String },
    #[error("{file}: truncated: {detail}")]
    Truncated { file: CacheFile, detail: String },
    #[error("{file}: corrupt: {detail}")]
    Corrupt { file: CacheFile, detail: String },
    /// `available`: the file's grids as [`grid_list`] names them.
    #[error("{file}: no grid named '{grid}' ({available})")]
    GridMissing { file: CacheFile, grid: String, available: String },
    #[error("{file}: grid '{grid}' is not a float grid: {detail}")]
    NotFloat { file: CacheFile, grid: String, detail: String },
    #[error("{file}: grid '{grid}' is not a vector grid: {detail}")]
    NotVector { file: CacheFile, grid: String, detail: String },
    #[error("{file}: grid '{grid}' has a non-linear transform, which pyrolight does not support: {detail}")]
    NonLinear { file: CacheFile, grid: String, detail: String },
    #[error("{file}: grid '{grid}': {detail}")]
    BadValues { file: CacheFile, grid: String, detail: String },
    #[error("{file}: nothing to render: {detail}")]
    NothingToRender { file: CacheFile, detail: String },
    #[error("{file}: cannot write: {detail}")]
    Write { file: CacheFile, detail: String },
}

impl VdbError {
    /// Maps a shim exception ("<kind>: <message>") to a variant.
    fn from_shim(file: &CacheFile, grid: Option<&str>, e: cxx::Exception) -> Self {
        let what = e.what();
        let (kind, detail) = what.split_once(": ").unwrap_or(("corrupt", what));
        let file = file.clone();
        let detail = detail.to_string();
        let grid_name = grid.unwrap_or("").to_string();
        match kind {
            "missing" => VdbError::Missing { file },
            "not_vdb" => VdbError::NotVdb { file, detail },
            "truncated" => VdbError::Truncated { file, detail },
            "grid_missing" => VdbError::GridMissing { file, grid: grid_name, available: String::new() },
            "not_float" => VdbError::NotFloat { file, grid: grid_name, detail },
            "not_vector" => VdbError::NotVector { file, grid: grid_name, detail },
            "non_linear" => VdbError::NonLinear { file, grid: grid_name, detail },
            "bad_values" => VdbError::BadValues { file, grid: grid_name, detail },
            "write" | "invalid" => VdbError::Write { file, detail },
            "corrupt" => VdbError::Corrupt { file, detail },
            _ => VdbError::Corrupt { file, detail: what.to_string() },
        }
    }

    /// The grid the error is about, if any.
    pub fn grid(&self) -> Option<&str> {
        match self {
            VdbError::GridMissing { grid, .. }
            | VdbError::NotFloat { grid, .. }
            | VdbError::NotVector { grid, .. }
            | VdbError::NonLinear { grid, .. }
            | VdbError::BadValues { grid, .. } => Some(grid),
            _ => None,
        }
    }
}

fn path_str(file: &CacheFile) -> Result<&str, VdbError> {
    file.path.to_str().ok_or_else(|| VdbError::NotVdb { file: file.clone(), detail: "path is not valid UTF-8".into() })
}

/// Lists the grids of a file from metadata only (no voxels are read). The file's grid
/// descriptors are checked against its size first, so a truncated file is an error.
pub fn list_grids(file: &CacheFile) -> Result<Vec<GridMeta>, VdbError> {
    if let Some(m) = &file.memory {
        return Ok(m.0.metas());
    }
    let path = path_str(file)?;
    if !file.path.exists() {
        return Err(VdbError::Missing { file: file.clone() });
    }
    ffi::list_grids(path).map_err(|e| VdbError::from_shim(file, None, e))
}

/// A float grid exactly as the file holds it, in Rust memory: 8³ leaf blocks and active tiles.
#[derive(Debug, Clone)]
pub struct RawFloatGrid {
    pub name: String,
    pub background: f32,
    /// Column-major 4×4 matrix mapping index-space points (voxel centres at integers) to world.
    pub world_from_index: [f64; 16],
    /// Leaf origins and 512 values per leaf in OpenVDB order (x*64 + y*8 + z); inactive voxels
    /// hold the background.
    pub leaf_origins: Vec<[i32; 3]>,
    pub leaf_values: Vec<f32>,
    /// Active tiles: origin, edge length (8 or 128 for the standard tree), value.
    pub tiles: Vec<([i32; 3], i32, f32)>,
    pub active_voxel_count: u64,
    /// Statistics over active voxels (tiles counted per voxel); non-finite values excluded.
    pub value_min: f32,
    pub value_max: f32,
    pub value_mean: f64,
    pub non_finite_count: u64,
}

/// Reads the named float grids of one file (opened once, fully loaded: no delayed loading).
/// Fails on a missing grid (listing the grids the file has), a non-float grid, a non-linear
/// transform, or an active voxel count that disagrees with the file's metadata (truncation).
pub fn read_float_grids(file: &CacheFile, names: &[String]) -> Result<Vec<RawFloatGrid>, VdbError> {
    let path = listed_path(file, names)?;
    if let Some(m) = &file.memory {
        return Ok(m.0.read(names));
    }
    read_listed(file, path, names)
}

/// [`read_float_grids`], each grid on its own thread through its own open of the file (the
/// shim's reader keeps no shared state; its allocation budget is per thread), so that a
/// file's grids decompress side by side. Fails as `read_float_grids` does, with the first
/// failure in `names`' order.
pub fn read_float_grids_side_by_side(file: &CacheFile, names: &[String]) -> Result<Vec<RawFloatGrid>, VdbError> {
    use rayon::prelude::*;
    let path = listed_path(file, names)?;
    if let Some(m) = &file.memory {
        return Ok(m.0.read(names));
    }
    names
        .par_iter()
        .map(|name| {
            let mut one = read_listed(file, path, std::slice::from_ref(name))?;
            Ok(one.pop().expect("one grid per name"))
        })
        .collect::<Vec<Result<RawFloatGrid, VdbError>>>()
        .into_iter()
        .collect()
}

/// The grids of a file as a missing grid's message lists them: "the file has: density (float),
/// vel (vec3s)", or "the file has no grids".
pub fn grid_list(metas: &[GridMeta]) -> String {
    if metas.is_empty() {
        return "the file has no grids".into();
    }
    let names: Vec<String> = metas.iter().map(|m| format!("{} ({})", m.name, m.value_type)).collect();
    format!("the file has: {}", names.join(", "))
}

/// The file's path, once it exists and its metadata lists every one of `names` (checked
/// before any voxel is read, so that a missing grid lists what exists).
fn listed_path<'f>(file: &'f CacheFile, names: &[String]) -> Result<&'f str, VdbError> {
    let path = path_str(file)?;
    if file.memory.is_none() && !file.path.exists() {
        return Err(VdbError::Missing { file: file.clone() });
    }
    let metas = list_grids(file)?;
    for name in names {
        if !metas.iter().any(|m| &m.name == name) {
            return Err(VdbError::GridMissing { file: file.clone(), grid: name.clone(), available: grid_list(&metas) });
        }
    }
    Ok(path)
}

/// The shim's read of `names` from `path` (listed in `file` by [`listed_path`]), its errors
/// naming the grid they are about.
fn read_listed(file: &CacheFile, path: &str, names: &[String]) -> Result<Vec<RawFloatGrid>, VdbError> {
    let data = ffi::read_float_grids(path, names).map_err(|e| {
        let what = e.what().to_string();
        let grid = names.iter().find(|n| what.contains(&format!("'{n}'"))).map(String::as_str);
        VdbError::from_shim(file, grid, e)
    })?;
    Ok(data.into_iter().map(raw_from_ffi).collect())
}

/// Reads a vec3s or vec3d grid as its three components (x, y, z), each a float grid of the
/// same leaves and tiles named `<name>.x` etc. Fails as [`read_float_grids`] does, and on a
/// grid that is not a 3-vector.
pub fn read_vector_grid(file: &CacheFile, name: &str) -> Result<[RawFloatGrid; 3], VdbError> {
    let path = listed_path(file, &[name.to_string()])?;
    if file.memory.is_some() {
        let detail = "grids from memory are float grids; a vector grid (a velocity) must come from a file".into();
        return Err(VdbError::NotVector { file: file.clone(), grid: name.to_string(), detail });
    }
    let data = ffi::read_vector_grid(path, name).map_err(|e| VdbError::from_shim(file, Some(name), e))?;
    let mut it = data.into_iter().map(raw_from_ffi);
    match (it.next(), it.next(), it.next()) {
        (Some(x), Some(y), Some(z)) => Ok([x, y, z]),
        _ => Err(VdbError::Corrupt { file: file.clone(), detail: format!("grid '{name}': fewer than 3 components") }),
    }
}

fn raw_from_ffi(d: ffi::FloatGridData) -> RawFloatGrid {
    let leaf_origins = d.leaf_origins.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let tiles = d
        .tile_origins
        .chunks_exact(3)
        .zip(d.tile_sizes.iter().zip(d.tile_values.iter()))
        .map(|(o, (&s, &v))| ([o[0], o[1], o[2]], s, v))
        .collect();
    let finite = d.active_voxel_count.saturating_sub(d.non_finite_count);
    RawFloatGrid {
        name: d.name,
        background: d.background,
        world_from_index: d.world_from_index,
        leaf_origins,
        leaf_values: d.leaf_values,
        tiles,
        active_voxel_count: d.active_voxel_count,
        value_min: d.value_min,
        value_max: d.value_max,
        value_mean: if finite > 0 { d.value_sum / finite as f64 } else { 0.0 },
        non_finite_count: d.non_finite_count,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_from_names() {
        let frame = |name: &str| frame_number_of(Path::new(name));
        assert_eq!(frame("a/explosion.0016.vdb"), Some(16));
        assert_eq!(frame("fire_12.vdb"), Some(12));
        assert_eq!(frame("0042.vdb"), Some(42));
        assert_eq!(frame("explosion.-003.vdb"), Some(-3));
        assert_eq!(frame("explosion_-7.vdb"), Some(-7));
        assert_eq!(frame("v2/smoke.vdb"), None);
        assert_eq!(frame("smoke.vdb"), None);
        assert_eq!(frame("vec3_density.vdb"), None);
        assert_eq!(frame("v2_smoke.vdb"), None);
        assert_eq!(frame("explosion_v2.vdb"), None);
        assert_eq!(frame("fire-12.vdb"), None);
        assert_eq!(frame("explosion.--3.vdb"), None);
        assert_eq!(frame("-3.vdb"), None);
        assert_eq!(frame("explosion.99999999999999999999.vdb"), None);
    }
}
