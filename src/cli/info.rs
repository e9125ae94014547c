//! `pyrolight info FILE.vdb… [--json]`: one row per grid with its type, active voxels, voxel
//! size, world bounds and, for float grids, min / max / mean over the finite active voxels and
//! the count of NaN / infinite ones — for vector grids too — (and a background that is not
//! finite, which `render` refuses). A file without grids says so. World bounds follow the
//! voxel placement (`--voxel-centers`, default `auto`: Blender Mantaflow caches are `cell`).

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use crate::error::Error;
use crate::vdb::{self, CacheFile};
use crate::volume::{GridPlacement, VolumeTransform, VoxelCenters};

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// VDB files to describe.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Print JSON (one array of grid rows for all files) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Where voxel values sit, for the world bounds: auto (cell for Blender Mantaflow caches,
    /// else index), index or cell.
    #[arg(long, value_parser = ["auto", "index", "cell"], default_value = "auto")]
    pub voxel_centers: String,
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
    /// `index` or `cell` (the placement the world bounds use) and why.
    pub voxel_centers: &'static str,
    pub voxel_centers_reason: &'static str,
    pub saved_as_half: bool,
    pub min: Option<f32>,
    pub max: Option<f32>,
    pub mean: Option<f64>,
    /// Active voxels holding NaN or ±inf (float grids; tiles counted per voxel), excluded from
    /// min / max / mean; for vector grids, those of the component that has the most.
    pub non_finite: Option<u64>,
    /// The value outside the active voxels (float grids); `render` refuses a non-finite one.
    pub background: Option<f32>,
}

/// Describes the grids of one file: metadata for every grid, plus statistics for float grids;
/// world bounds with voxels placed by `centers`.
pub fn describe(file: &CacheFile, centers: VoxelCenters) -> Result<Vec<GridRow>, Error> {
    let metas = vdb::list_grids(file)?;
    let (placement, reason) = GridPlacement::new(centers, &VolumeTransform::default()).resolve(&metas);
    let float_names: Vec<String> =
        metas.iter().filter(|m| m.value_type == "float" && m.is_linear).map(|m| m.name.clone()).collect();
    let stats = vdb::read_float_grids_side_by_side(file, &float_names)?;
    // Vector grids (a velocity): read whole too, each component checked for NaN and ±inf.
    let mut vector_non_finite = Vec::new();
    for m in metas.iter().filter(|m| matches!(m.value_type.as_str(), "vec3s" | "vec3d") && m.is_linear) {
        let components = vdb::read_vector_grid(file, &m.name)?;
        let worst = components.iter().map(|c| c.non_finite_count).max().unwrap_or(0);
        vector_non_finite.push((m.name.clone(), worst));
    }
    Ok(metas
        .into_iter()
        .map(|m| {
            let s = stats.iter().find(|s| s.name == m.name);
            // A non-linear grid keeps the shim's bounds (its identity matrix says nothing).
            let (world_min, world_max) = if m.is_linear {
                placement.world_bounds(&m).unwrap_or(([0.0; 3], [0.0; 3]))
            } else {
                (m.world_min, m.world_max)
            };
            // Statistics only over finite voxels: none when there are none.
            let finite = s.filter(|s| s.active_voxel_count > s.non_finite_count);
            GridRow {
                file: file.path.display().to_string(),
                frame: file.frame,
                active_voxels: s.map_or(m.file_voxel_count, |s| s.active_voxel_count as i64),
                min: finite.map(|s| s.value_min),
                max: finite.map(|s| s.value_max),
                mean: finite.map(|s| s.value_mean),
                non_finite: s
                    .map(|s| s.non_finite_count)
                    .or_else(|| vector_non_finite.iter().find(|(n, _)| *n == m.name).map(|(_, c)| *c)),
                background: s.map(|s| s.background),
                name: m.name,
                value_type: m.value_type,
                class: m.grid_class,
                voxel_size: m.voxel_size,
                index_min: m.index_min,
                index_max: m.index_max,
                world_min,
                world_max,
                voxel_centers: placement.voxel_centers.as_str(),
                voxel_centers_reason: reason,
                saved_as_half: m.saved_as_half,
            }
        })
        .collect())
}

pub fn run(args: &InfoArgs) -> Result<(), Error> {
    let centers: VoxelCenters = serde_json::from_value(serde_json::Value::String(args.voxel_centers.clone()))
        .map_err(|e| Error::Internal(e.to_string()))?;
    let mut files = Vec::new();
    for path in &args.files {
        let file = CacheFile::new(path);
        let rows = describe(&file, centers)?;
        files.push((file, rows));
    }
    if args.json {
        let rows: Vec<&GridRow> = files.iter().flat_map(|(_, rows)| rows).collect();
        out!("{}", serde_json::to_string_pretty(&rows).map_err(|e| Error::Internal(e.to_string()))?);
        return Ok(());
    }
    for (file, rows) in &files {
        let frame = file.frame.map(|f| format!("  (frame {f})")).unwrap_or_default();
        if rows.is_empty() {
            out!("{}{frame}  (no grids)", file.path.display());
            continue;
        }
        out!("{}{frame}", file.path.display());
        out!("  voxel centres: {} ({})", rows[0].voxel_centers, rows[0].voxel_centers_reason);
        out!(
            "  {:<14} {:<7} {:>11} {:>9}  {:<44} {:>11} {:>11} {:>11}",
            "grid",
            "type",
            "active",
            "voxel",
            "world bounds",
            "min",
            "max",
            "mean"
        );
        for r in rows {
            print_row(r);
        }
    }
    Ok(())
}

fn print_row(r: &GridRow) {
    let fmt3 = |v: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2]);
    let num = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.4e}"));
    out!(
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
    if let Some(n) = r.non_finite.filter(|&n| n > 0) {
        out!("  {:<14} NaN/inf: {n} voxels (not in min / max / mean)", "");
    }
    if let Some(b) = r.background.filter(|b| !b.is_finite()) {
        out!("  {:<14} background: {b} (render refuses a grid whose background is not finite)", "");
    }
}
