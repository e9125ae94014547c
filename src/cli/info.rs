//! `pyrolight info FILE.vdb… [--json]`: one row per grid with its type, active voxels, voxel
//! size, world bounds and, for float grids, min / max / mean over active voxels.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use crate::error::Error;
use crate::vdb::{self, CacheFile};

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// VDB files to describe.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Print JSON (one array of grid rows for all files) instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize, Debug)]
pub struct GridRow {
    pub file: String,
    pub frame: Option<i64>,
    pub name: String,
    pub value_type: String,
    pub class: String,
    pub active_voxels: i64,
    pub voxel_size: [f64; 3],
    pub index_min: [i32; 3],
    pub index_max: [i32; 3],
    pub world_min: [f64; 3],
    pub world_max: [f64; 3],
    pub saved_as_half: bool,
    pub min: Option<f32>,
    pub max: Option<f32>,
    pub mean: Option<f64>,
}

/// Describes the grids of one file: metadata for every grid, plus statistics for float grids.
pub fn describe(file: &CacheFile) -> Result<Vec<GridRow>, Error> {
    let metas = vdb::list_grids(file)?;
    let float_names: Vec<String> =
        metas.iter().filter(|m| m.value_type == "float" && m.is_linear).map(|m| m.name.clone()).collect();
    let stats = vdb::read_float_grids(file, &float_names)?;
    Ok(metas
        .into_iter()
        .map(|m| {
            let s = stats.iter().find(|s| s.name == m.name);
            GridRow {
                file: file.path.display().to_string(),
                frame: file.frame,
                active_voxels: s.map_or(m.file_voxel_count, |s| s.active_voxel_count as i64),
                min: s.map(|s| s.value_min),
                max: s.map(|s| s.value_max),
                mean: s.map(|s| s.value_mean),
                name: m.name,
                value_type: m.value_type,
                class: m.grid_class,
                voxel_size: m.voxel_size,
                index_min: m.index_min,
                index_max: m.index_max,
                world_min: m.world_min,
                world_max: m.world_max,
                saved_as_half: m.saved_as_half,
            }
        })
        .collect())
}

pub fn run(args: &InfoArgs) -> Result<(), Error> {
    let mut rows = Vec::new();
    for path in &args.files {
        rows.extend(describe(&CacheFile::new(path))?);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows).map_err(|e| Error::Internal(e.to_string()))?);
        return Ok(());
    }
    let mut last_file = None;
    for r in &rows {
        if last_file != Some(&r.file) {
            println!("{}{}", r.file, r.frame.map(|f| format!("  (frame {f})")).unwrap_or_default());
            println!(
                "  {:<14} {:<7} {:>11} {:>9}  {:<44} {:>11} {:>11} {:>11}",
                "grid", "type", "active", "voxel", "world bounds", "min", "max", "mean"
            );
            last_file = Some(&r.file);
        }
        let fmt3 = |v: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2]);
        let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4e}"));
        println!(
            "  {:<14} {:<7} {:>11} {:>9.5}  {:<44} {:>11} {:>11} {:>11}",
            r.name,
            r.value_type,
            r.active_voxels,
            r.voxel_size[0],
            format!("{} – {}", fmt3(r.world_min), fmt3(r.world_max)),
            num(r.min.map(f64::from)),
            num(r.max.map(f64::from)),
            num(r.mean),
        );
    }
    Ok(())
}
