//! [`MemoryGrids`]: a frame's float grids held in memory instead of a file — dense arrays
//! handed over by a host (the Python module's `grids=`: a Houdini volume, a Blender fluid
//! domain) — read through the same functions as a file's grids ([`super::list_grids`],
//! [`super::read_float_grids`]), so that the loader binds, checks and converts them as it does
//! a file's. A [`CacheFile`](super::CacheFile) that carries a [`MemorySource`] is read from it,
//! never from its path (which names it in messages).

use std::sync::Arc;

use super::{GridMeta, RawFloatGrid};

/// The grids of one frame, in memory.
#[derive(Debug, Default)]
pub struct MemoryGrids {
    grids: Vec<RawFloatGrid>,
}

/// World bounds of the voxels ijk in [lo, hi] (inclusive; each voxel covers ±½ around its
/// value's point) under the column-major index → world matrix; `None` when lo > hi.
pub fn index_box_world_bounds(
    world_from_index: &[f64; 16],
    lo: [i32; 3],
    hi: [i32; 3],
) -> Option<([f64; 3], [f64; 3])> {
    if (0..3).any(|a| lo[a] > hi[a]) {
        return None;
    }
    let m = glam::DMat4::from_cols_array(world_from_index);
    let (mut wmin, mut wmax) = (glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY);
    for c in 0..8 {
        let corner = glam::DVec3::new(
            if c & 1 != 0 { hi[0] as f64 + 0.5 } else { lo[0] as f64 - 0.5 },
            if c & 2 != 0 { hi[1] as f64 + 0.5 } else { lo[1] as f64 - 0.5 },
            if c & 4 != 0 { hi[2] as f64 + 0.5 } else { lo[2] as f64 - 0.5 },
        );
        let w = m.transform_point3(corner);
        (wmin, wmax) = (wmin.min(w), wmax.max(w));
    }
    Some((wmin.to_array(), wmax.to_array()))
}

/// Memory grids shared by the cache file of a frame (compared by identity).
#[derive(Debug, Clone)]
pub struct MemorySource(pub Arc<MemoryGrids>);

impl PartialEq for MemorySource {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}
impl Eq for MemorySource {}

/// A dense float grid as a host holds it: `values` in C order over `dims` (x slowest, z
/// fastest: `values[(i·ny + j)·nz + k]` is voxel `index_origin + (i, j, k)`), active where
/// `mask` is (every voxel that is not `background` without one).
pub struct DenseGrid<'a> {
    pub name: String,
    pub dims: [usize; 3],
    pub index_origin: [i32; 3],
    pub values: &'a [f32],
    pub mask: Option<&'a [bool]>,
    pub background: f32,
    /// Column-major 4×4 index → world matrix (voxel centres at integer indices).
    pub world_from_index: [f64; 16],
}

impl RawFloatGrid {
    /// The grid a dense array stands for, as the file reader returns one: 8³ leaves (OpenVDB's
    /// order, inactive voxels at the background) holding its active voxels, and their
    /// statistics. Fails on a size that disagrees with `dims` or a non-linear, singular matrix.
    pub fn from_dense(d: &DenseGrid<'_>) -> Result<RawFloatGrid, String> {
        let [nx, ny, nz] = d.dims;
        let n = nx.checked_mul(ny).and_then(|v| v.checked_mul(nz)).ok_or("the array is too large")?;
        if d.values.len() != n || d.mask.is_some_and(|m| m.len() != n) {
            return Err(format!("{} values (and mask) for an array of {nx}×{ny}×{nz}", d.values.len()));
        }
        let m = &d.world_from_index;
        let linear = m[3] == 0.0 && m[7] == 0.0 && m[11] == 0.0 && m[15] == 1.0;
        let det = glam::DMat4::from_cols_array(m).determinant();
        if !linear || !(det.abs() > 0.0) || !det.is_finite() {
            return Err("world_from_index must be an invertible affine matrix (last row 0, 0, 0, 1)".into());
        }
        let active = |i: usize| match d.mask {
            Some(mask) => mask[i],
            None => d.values[i] != d.background,
        };
        // Leaves in index order of their origins (x, then y, then z), as OpenVDB iterates them.
        let lo = d.index_origin.map(|o| o.div_euclid(8) * 8);
        let hi = [0, 1, 2].map(|a| d.index_origin[a] + d.dims[a] as i32 - 1);
        let mut raw = RawFloatGrid {
            name: d.name.clone(),
            background: d.background,
            world_from_index: *m,
            leaf_origins: Vec::new(),
            leaf_values: Vec::new(),
            tiles: Vec::new(),
            active_voxel_count: 0,
            value_min: f32::INFINITY,
            value_max: f32::NEG_INFINITY,
            value_mean: 0.0,
            non_finite_count: 0,
        };
        let mut sum = 0.0f64;
        let mut leaf = vec![d.background; 512];
        for bx in (lo[0]..=hi[0]).step_by(8) {
            for by in (lo[1]..=hi[1]).step_by(8) {
                for bz in (lo[2]..=hi[2]).step_by(8) {
                    leaf.fill(d.background);
                    let mut any = false;
                    for l in 0..512 {
                        let ijk = [bx + (l >> 6) as i32, by + ((l >> 3) & 7) as i32, bz + (l & 7) as i32];
                        let rel = [0, 1, 2].map(|a| ijk[a] - d.index_origin[a]);
                        if (0..3).any(|a| rel[a] < 0 || rel[a] as usize >= d.dims[a]) {
                            continue;
                        }
                        let i = (rel[0] as usize * ny + rel[1] as usize) * nz + rel[2] as usize;
                        if !active(i) {
                            continue;
                        }
                        let v = d.values[i];
                        any = true;
                        leaf[l] = v;
                        raw.active_voxel_count += 1;
                        if v.is_finite() {
                            raw.value_min = raw.value_min.min(v);
                            raw.value_max = raw.value_max.max(v);
                            sum += v as f64;
                        } else {
                            raw.non_finite_count += 1;
                        }
                    }
                    if any {
                        raw.leaf_origins.push([bx, by, bz]);
                        raw.leaf_values.extend_from_slice(&leaf);
                    }
                }
            }
        }
        let finite = raw.active_voxel_count - raw.non_finite_count;
        if finite > 0 {
            raw.value_mean = sum / finite as f64;
        } else {
            (raw.value_min, raw.value_max) = (0.0, 0.0);
        }
        Ok(raw)
    }
}

/// A grid as a dense array over the bounds of its leaves and tiles ([`RawFloatGrid::to_dense`]).
pub struct DenseCopy {
    pub dims: [usize; 3],
    pub index_origin: [i32; 3],
    pub values: Vec<f32>,
    pub mask: Vec<bool>,
}

impl RawFloatGrid {
    /// The grid as a dense array over the bounds of its leaves and active tiles, inactive
    /// voxels at the background and `mask` true at the active ones (a leaf voxel that is not
    /// the background, or a tile's): the inverse of [`from_dense`](Self::from_dense) with a mask.
    pub fn to_dense(&self) -> DenseCopy {
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        let boxes = self.leaf_origins.iter().map(|o| (*o, 8)).chain(self.tiles.iter().map(|(o, s, _)| (*o, *s)));
        for (o, size) in boxes {
            for a in 0..3 {
                lo[a] = lo[a].min(o[a]);
                hi[a] = hi[a].max(o[a] + size - 1);
            }
        }
        if lo[0] > hi[0] {
            return DenseCopy { dims: [0; 3], index_origin: [0; 3], values: Vec::new(), mask: Vec::new() };
        }
        let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as usize);
        let n = dims[0] * dims[1] * dims[2];
        let (mut values, mut mask) = (vec![self.background; n], vec![false; n]);
        let at = |ijk: [i32; 3]| {
            ((ijk[0] - lo[0]) as usize * dims[1] + (ijk[1] - lo[1]) as usize) * dims[2] + (ijk[2] - lo[2]) as usize
        };
        for &(o, size, v) in &self.tiles {
            for x in o[0]..o[0] + size {
                for y in o[1]..o[1] + size {
                    for z in o[2]..o[2] + size {
                        let i = at([x, y, z]);
                        (values[i], mask[i]) = (v, true);
                    }
                }
            }
        }
        for (o, leaf) in self.leaf_origins.iter().zip(self.leaf_values.chunks_exact(512)) {
            for (l, &v) in leaf.iter().enumerate() {
                let i = at([o[0] + (l >> 6) as i32, o[1] + ((l >> 3) & 7) as i32, o[2] + (l & 7) as i32]);
                values[i] = v;
                mask[i] = v != self.background || v.is_nan();
            }
        }
        DenseCopy { dims, index_origin: lo, values, mask }
    }
}

impl MemoryGrids {
    pub fn new(grids: Vec<RawFloatGrid>) -> Self {
        MemoryGrids { grids }
    }

    /// The grids' metadata, as a file's would list them (float fog volumes, linear, not half).
    pub fn metas(&self) -> Vec<GridMeta> {
        self.grids.iter().map(meta_of).collect()
    }

    /// Copies of the named grids (listed: every name is one of them).
    pub fn read(&self, names: &[String]) -> Vec<RawFloatGrid> {
        names.iter().filter_map(|n| self.grids.iter().find(|g| &g.name == n).cloned()).collect()
    }
}

/// A memory grid's metadata: its active voxels' index and world bounds and its voxel size.
fn meta_of(g: &RawFloatGrid) -> GridMeta {
    let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
    for (origin, values) in g.leaf_origins.iter().zip(g.leaf_values.chunks_exact(512)) {
        for (l, &v) in values.iter().enumerate() {
            if v != g.background || v.is_nan() {
                let ijk = [origin[0] + (l >> 6) as i32, origin[1] + ((l >> 3) & 7) as i32, origin[2] + (l & 7) as i32];
                for a in 0..3 {
                    lo[a] = lo[a].min(ijk[a]);
                    hi[a] = hi[a].max(ijk[a]);
                }
            }
        }
    }
    let m = glam::DMat4::from_cols_array(&g.world_from_index);
    let voxel_size = [m.x_axis.truncate().length(), m.y_axis.truncate().length(), m.z_axis.truncate().length()];
    let (world_min, world_max) = index_box_world_bounds(&g.world_from_index, lo, hi).unwrap_or(([0.0; 3], [0.0; 3]));
    GridMeta {
        name: g.name.clone(),
        value_type: "float".into(),
        grid_class: "fog volume".into(),
        file_voxel_count: g.active_voxel_count as i64,
        voxel_size,
        index_min: lo,
        index_max: hi,
        world_min,
        world_max,
        is_linear: true,
        saved_as_half: false,
        world_from_index: g.world_from_index,
        meta_names: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dense_array_becomes_the_leaves_of_its_active_voxels() {
        // 10×1×1 voxels from index (-3, 0, 0): two leaves (x in [-8, -1] and [0, 7]), then [8, 15].
        let values: Vec<f32> = (0..10).map(|i| if i == 4 { 0.0 } else { i as f32 }).collect();
        let mut m = glam::DMat4::from_scale(glam::DVec3::splat(0.5)).to_cols_array();
        m[12] = 1.0;
        let d = DenseGrid {
            name: "density".into(),
            dims: [10, 1, 1],
            index_origin: [-3, 0, 0],
            values: &values,
            mask: None,
            background: 0.0,
            world_from_index: m,
        };
        let raw = RawFloatGrid::from_dense(&d).unwrap();
        assert_eq!(raw.leaf_origins, vec![[-8, 0, 0], [0, 0, 0]]);
        // Voxel (-3, 0, 0) holds value 0 (inactive, the background); (-2, 0, 0) value 1.
        assert_eq!(raw.leaf_values[(5 << 6)..(7 << 6)].iter().step_by(64).copied().collect::<Vec<_>>(), [0.0, 1.0]);
        assert_eq!(raw.active_voxel_count, 8, "the zero at index 1 and the one at 4 are background");
        assert_eq!((raw.value_min, raw.value_max), (1.0, 9.0));
        let meta = meta_of(&raw);
        assert_eq!((meta.index_min, meta.index_max), ([-2, 0, 0], [6, 0, 0]));
        assert_eq!(meta.voxel_size, [0.5; 3]);
        assert_eq!(meta.world_min, [1.0 - 1.25, -0.25, -0.25]);
        // A mask makes the zero active.
        let mask: Vec<bool> = vec![true; 10];
        let masked = RawFloatGrid::from_dense(&DenseGrid { mask: Some(&mask), ..d }).unwrap();
        assert_eq!(masked.active_voxel_count, 10);
        let bad = DenseGrid { dims: [3, 3, 3], ..masked_dense(&values) };
        assert!(RawFloatGrid::from_dense(&bad).is_err());
    }

    fn masked_dense(values: &[f32]) -> DenseGrid<'_> {
        DenseGrid {
            name: "x".into(),
            dims: [10, 1, 1],
            index_origin: [0; 3],
            values,
            mask: None,
            background: 0.0,
            world_from_index: glam::DMat4::IDENTITY.to_cols_array(),
        }
    }
}
