//! [`VoxelCenters`]: where in its cell a voxel's value sits. OpenVDB, Houdini and pyrolight's
//! index space put voxel (i, j, k) at the integer index point; Blender (Cycles, EEVEE) puts it at
//! index + ½, the centre of the cell [i, i + 1] (`cell`). `auto` picks `cell` for caches
//! written by Blender's Mantaflow, recognised by their grid metadata or their grids.

use serde::{Deserialize, Serialize};

use crate::vdb::GridMeta;

/// The `volume.voxel_centers` setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VoxelCenters {
    /// `cell` for a Blender Mantaflow cache, else `index` (default).
    #[default]
    Auto,
    /// Voxel ijk at index point ijk (OpenVDB, Houdini).
    Index,
    /// Voxel ijk at index point ijk + ½ (Blender).
    Cell,
}

impl VoxelCenters {
    /// `index` or `cell` for a file with these grids, and why (for `info` and messages).
    pub fn resolve(self, grids: &[GridMeta]) -> (VoxelCenters, &'static str) {
        match self {
            VoxelCenters::Index => (VoxelCenters::Index, "set"),
            VoxelCenters::Cell => (VoxelCenters::Cell, "set"),
            VoxelCenters::Auto => match blender_mantaflow_evidence(grids) {
                Some(why) => (VoxelCenters::Cell, why),
                None => (VoxelCenters::Index, "auto: not a Blender Mantaflow cache"),
            },
        }
    }

    /// The index-space offset of a voxel's value from its integer index: 0 or ½.
    pub fn index_offset(self) -> f64 {
        match self {
            VoxelCenters::Cell => 0.5,
            _ => 0.0,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            VoxelCenters::Auto => "auto",
            VoxelCenters::Index => "index",
            VoxelCenters::Cell => "cell",
        }
    }
}

/// Why a file is a Blender Mantaflow cache, or `None`. Blender's Mantaflow writer stores
/// `file_base_resolution` and `file_voxel_size` in every grid's metadata (OpenVDB's own writer
/// stores neither); caches without them are still recognised by Mantaflow's grid set: a float
/// `shadow` grid beside a `staggered` (MAC) velocity grid.
pub fn blender_mantaflow_evidence(grids: &[GridMeta]) -> Option<&'static str> {
    let has_meta = |g: &GridMeta, key: &str| g.meta_names.iter().any(|n| n == key);
    if grids.iter().any(|g| has_meta(g, "file_base_resolution") && has_meta(g, "file_voxel_size")) {
        return Some("auto: Blender Mantaflow metadata (file_base_resolution, file_voxel_size)");
    }
    let shadow = grids.iter().any(|g| g.name == "shadow" && g.value_type == "float");
    let staggered = grids.iter().any(|g| g.grid_class == "staggered" && g.value_type.starts_with("vec3"));
    (shadow && staggered).then_some("auto: Blender Mantaflow grids (shadow, staggered velocity)")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn meta(name: &str, ty: &str, class: &str, keys: &[&str]) -> GridMeta {
        GridMeta {
            name: name.into(),
            value_type: ty.into(),
            grid_class: class.into(),
            file_voxel_count: 0,
            voxel_size: [1.0; 3],
            index_min: [0; 3],
            index_max: [0; 3],
            world_min: [0.0; 3],
            world_max: [0.0; 3],
            is_linear: true,
            saved_as_half: false,
            world_from_index: glam::DMat4::IDENTITY.to_cols_array(),
            meta_names: keys.iter().map(|k| k.to_string()).collect(),
        }
    }

    #[test]
    fn auto_recognises_mantaflow_by_metadata_or_grids() {
        let std_keys = ["class", "file_bbox_max", "file_bbox_min", "file_voxel_count", "is_saved_as_half_float"];
        let mut manta_keys = std_keys.to_vec();
        manta_keys.extend(["file_base_resolution", "file_voxel_size"]);
        let plain = vec![meta("density", "float", "fog volume", &std_keys)];
        assert_eq!(VoxelCenters::Auto.resolve(&plain).0, VoxelCenters::Index);
        let manta = vec![meta("density", "float", "fog volume", &manta_keys)];
        assert_eq!(VoxelCenters::Auto.resolve(&manta).0, VoxelCenters::Cell);
        // One of the two keys alone is not enough.
        let half = vec![meta("density", "float", "fog volume", &["file_voxel_size"])];
        assert_eq!(VoxelCenters::Auto.resolve(&half).0, VoxelCenters::Index);
        let grids =
            vec![meta("shadow", "float", "fog volume", &std_keys), meta("velocity", "vec3s", "staggered", &std_keys)];
        assert_eq!(VoxelCenters::Auto.resolve(&grids).0, VoxelCenters::Cell);
        assert_eq!(VoxelCenters::Auto.resolve(&grids[..1]).0, VoxelCenters::Index);
        // Explicit settings win.
        assert_eq!(VoxelCenters::Index.resolve(&manta).0, VoxelCenters::Index);
        assert_eq!(VoxelCenters::Cell.resolve(&plain).0, VoxelCenters::Cell);
        assert_eq!(VoxelCenters::Cell.index_offset(), 0.5);
        assert_eq!(VoxelCenters::Index.index_offset(), 0.0);
    }
}
