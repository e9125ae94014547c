//! The baked VDB of a frame (`pyrolight bake`): the input cache's grids copied as read, plus the
//! scattered light as a vec3 grid ([`SCATTER_GRID`]) with its unit in the grid's metadata,
//! written atomically through the OpenVDB shim (refused, before anything is written, when a
//! value does not fit the grid); and [`check_complete_bake`], which tells a whole baked file
//! from a cut-short one. Knows nothing of how the light was computed.

use std::path::Path;

use super::atomic_file::AtomicFile;
use crate::error::Error;
use crate::render::ScatterField;
use crate::vdb::{self, BakedGrid, CacheFile};

/// The name of the baked grid.
pub const SCATTER_GRID: &str = "scatter";

/// The unit of the baked grid, as its `unit` metadata says it.
pub const SCATTER_UNIT: &str =
    "emission coefficient sigma_s*F/(4*pi) (isotropic phase, single and multiple scattering): \
     linear RGB radiance per unit length of the shot's world (place the file with the scene's volume.transform), \
     the unit of Cycles' and Karma's volume emission";

/// Writes `target`: every grid of `input` as the file holds it and `field` as the vec3 grid
/// [`SCATTER_GRID`] on the index space of `input`'s grid `transform_of` (saved as half floats
/// with `half`), with `grid_meta` on that grid and `file_meta` on the file. Never leaves a
/// partial file.
pub fn write_baked_vdb(
    target: &Path,
    input: &CacheFile,
    transform_of: &str,
    field: &ScatterField,
    half: bool,
    grid_meta: Vec<(String, String)>,
    file_meta: &[(String, String)],
) -> Result<(), Error> {
    check_holdable(input, field, half)?;
    let file = AtomicFile::new(target)?;
    let mut metadata = vec![("unit".to_string(), SCATTER_UNIT.to_string())];
    metadata.extend(grid_meta);
    let grid = BakedGrid {
        name: SCATTER_GRID.into(),
        transform_of: transform_of.into(),
        blocks: field.blocks.iter().map(|(o, v)| (o.to_array(), v.clone())).collect(),
        half,
        metadata,
    };
    vdb::write_baked(input, file.tmp_path(), &grid, file_meta).map_err(|e| match e {
        // The temporary name means nothing to a user: name the target.
        vdb::VdbError::Write { detail, .. } => Error::Output { path: target.display().to_string(), detail },
        e => Error::Vdb(e),
    })?;
    // The same bake is the same bytes: OpenVDB's random file UUID replaced by the contents'.
    super::vdb_uuid::settle_vdb_uuid(file.tmp_path())
        .map_err(|detail| Error::Output { path: target.display().to_string(), detail })?;
    file.commit()
}

/// Refuses a field with a value the baked grid cannot hold — NaN, infinite, or with `half`
/// beyond the largest half float — before anything is written, as the EXR refuses such an
/// image: the error names the frame, the first such voxel and how many components are out.
fn check_holdable(input: &CacheFile, field: &ScatterField, half: bool) -> Result<(), Error> {
    let limit = if half { exr::prelude::f16::MAX.to_f32() } else { f32::MAX };
    let holdable = |v: f32| v.abs() <= limit;
    let mut out = field
        .blocks
        .iter()
        .flat_map(|(o, values)| values.iter().enumerate().flat_map(move |(i, v)| v.iter().map(move |&c| (*o, i, c))));
    let Some((origin, i, v)) = out.find(|&(_, _, c)| !holdable(c)) else {
        return Ok(());
    };
    let beyond = 1 + out.filter(|&(_, _, c)| !holdable(c)).count();
    let total = 3 * field.voxels;
    let voxel = origin + crate::grid::local_coord(i);
    let fix = if v.is_finite() {
        "it exceeds the half-float range of --half: bake without --half, or lower"
    } else {
        "the light overflows 32-bit floats: lower"
    };
    Err(Error::Overflow(format!(
        "{input}: {SCATTER_GRID} voxel ({}, {}, {}) is {v}, not a finite value the baked grid can hold \
         ({beyond} of its {total} components are not); {fix} volume.emission.intensity or volume.density_scale \
         (nothing was written)",
        voxel.x, voxel.y, voxel.z
    )))
}

/// Whether `path` is a whole baked file: it opens, lists its grids (the descriptors checked
/// against the file's size) and its [`SCATTER_GRID`] reads whole.
pub fn check_complete_bake(path: &Path) -> Result<(), String> {
    let file = CacheFile::new(path);
    let grids = vdb::list_grids(&file).map_err(|e| e.to_string())?;
    if !grids.iter().any(|g| g.name == SCATTER_GRID) {
        return Err(format!("{}: no '{SCATTER_GRID}' grid", path.display()));
    }
    vdb::read_vector_grid(&file, SCATTER_GRID).map(|_| ()).map_err(|e| e.to_string())
}
