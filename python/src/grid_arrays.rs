//! Grids from a host's arrays (the package's `grids=`) and back (`read_grids`): dense float32
//! arrays with an index origin, an optional mask of active voxels and an index → world matrix,
//! turned into the grids a file's reader returns ([`RawFloatGrid::from_dense`]), so that the
//! frame binds, checks and places them as it does a file's.

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use pyrolight::vdb::{list_grids, read_float_grids, CacheFile, DenseGrid, MemoryGrids, MemorySource, RawFloatGrid};
use pyrolight::Error;

/// One grid as the package hands it over: name, dims, index origin, float32 values (C order),
/// an optional mask (one byte per voxel, non-zero active), the column-major index → world
/// matrix.
pub type GridArray<'py> = (String, [usize; 3], [i32; 3], Bound<'py, PyBytes>, Option<Bound<'py, PyBytes>>, [f64; 16]);

/// The memory grids of `arrays` (`None` when there are none); a bad array is an input error
/// naming the grid.
pub fn memory_source(arrays: &[GridArray<'_>], cache: &str) -> Result<Option<MemorySource>, Error> {
    if arrays.is_empty() {
        return Ok(None);
    }
    let mut grids = Vec::new();
    for (name, dims, origin, values, mask, matrix) in arrays {
        let values: Vec<f32> =
            values.as_bytes().chunks_exact(4).map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]])).collect();
        let mask: Option<Vec<bool>> = mask.as_ref().map(|m| m.as_bytes().iter().map(|&b| b != 0).collect());
        let dense = DenseGrid {
            name: name.clone(),
            dims: *dims,
            index_origin: *origin,
            values: &values,
            mask: mask.as_deref(),
            background: 0.0,
            world_from_index: *matrix,
        };
        let raw = RawFloatGrid::from_dense(&dense).map_err(|detail| {
            Error::Vdb(pyrolight::vdb::VdbError::BadValues { file: CacheFile::new(cache), grid: name.clone(), detail })
        })?;
        grids.push(raw);
    }
    Ok(Some(MemorySource(Arc::new(MemoryGrids::new(grids)))))
}

/// One grid as `read_grids` hands it back: as a [`GridArray`], with its mask.
pub type DenseArray<'py> = (String, [usize; 3], [i32; 3], Bound<'py, PyBytes>, Bound<'py, PyBytes>, [f64; 16]);

/// A file's float grids as dense arrays: `(name, dims, index origin, values, mask, matrix)`.
#[pyfunction]
pub fn read_grids<'py>(py: Python<'py>, path: String) -> PyResult<Vec<DenseArray<'py>>> {
    let file = CacheFile::new(&path);
    let grids = py
        .detach(|| {
            let names: Vec<String> = list_grids(&file)?
                .into_iter()
                .filter(|m| m.value_type == "float" && m.is_linear)
                .map(|m| m.name)
                .collect();
            read_float_grids(&file, &names)
        })
        .map_err(|e| crate::error_map::to_py(e.into()))?;
    Ok(grids
        .iter()
        .map(|g| {
            let d = g.to_dense();
            let values: Vec<u8> = d.values.iter().flat_map(|v| v.to_ne_bytes()).collect();
            let mask: Vec<u8> = d.mask.iter().map(|&m| m as u8).collect();
            (
                g.name.clone(),
                d.dims,
                d.index_origin,
                PyBytes::new(py, &values),
                PyBytes::new(py, &mask),
                g.world_from_index,
            )
        })
        .collect())
}
