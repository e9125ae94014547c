//! [`SparseGrid`]: a block-sparse float grid. Storage is 8³ blocks (OpenVDB leaves) plus
//! constant blocks (active tiles), found through a [`BlockIndex`] keyed by block coordinate (a
//! flat table for compact data, else a two-level [`SparseIndex`](super::SparseIndex)):
//! memory is 2 KiB per stored block, 16 KiB per 128³ region that holds (or borders) many blocks
//! (a few hundred bytes for one holding a stray block and its neighbours), and one word per
//! region covered by a large tile — it follows the active data, never the bounding box (two
//! voxels a million voxels apart cost two regions). Built once, immutable, `Sync`.

use glam::{IVec3, Vec3};

use super::block_index::BlockIndex;
use super::index_math::{
    block_exit, box_exit, corner_offset, floor_ivec3, local_coord, local_index, neighbour_offset, straddled_axes,
    trilinear, BLOCK_DIM, BLOCK_SHIFT, BLOCK_VOXELS,
};
use super::sparse_index::{Lookup, SparseIndexBuilder, REGION_DIM, REGION_SHIFT};
use super::transform::{GridTransform, IndexPoint};
use crate::vdb::RawFloatGrid;

/// Edge of a region of the block index in voxels (tiles this large are stored per region).
const REGION_VOXELS: i32 = BLOCK_DIM * REGION_DIM;

/// Block entry: the low 30 bits index `values` (dense) or `constants` (constant block).
const INDEX_MASK: u32 = (1 << 30) - 1;
/// No block is stored here.
const NO_BLOCK: u32 = INDEX_MASK;
/// The block or one of its 26 neighbours holds a non-background value.
const NEAR: u32 = 1 << 30;
/// The block is constant (an active tile).
const CONSTANT: u32 = 1 << 31;

/// One stored block.
#[derive(Debug, Clone, Copy)]
pub enum Block<'a> {
    /// 512 values, index `x*64 + y*8 + z` of the local coordinate.
    Dense(&'a [f32]),
    /// Every voxel of the block has this value (an active tile).
    Constant(f32),
}

impl Block<'_> {
    pub fn value(&self, local: usize) -> f32 {
        match self {
            Block::Dense(v) => v[local],
            Block::Constant(c) => *c,
        }
    }

    /// Visits every voxel of the block at `origin` whose value differs from `background`, in
    /// local index order.
    #[inline]
    pub fn for_each_voxel(&self, origin: IVec3, background: f32, mut f: impl FnMut(IVec3, f32)) {
        for i in 0..BLOCK_VOXELS {
            let v = self.value(i);
            if v != background {
                f(origin + local_coord(i), v);
            }
        }
    }
}

/// A block-sparse float grid in index space with its world transform.
#[derive(Debug, Clone)]
pub struct SparseGrid {
    name: String,
    background: f32,
    transform: GridTransform,
    /// Block coordinate → entry (index, [`CONSTANT`], [`NEAR`]).
    index: BlockIndex,
    /// Dense block data, 512 values each, and each dense block's origin and maximum.
    values: Vec<f32>,
    dense_origins: Vec<IVec3>,
    dense_max: Vec<f32>,
    /// Constant block values (small and large tiles).
    constants: Vec<f32>,
    /// Tiles stored per block: block coordinate and constant index.
    small_tiles: Vec<(IVec3, u32)>,
    /// Tiles stored per region (edge a multiple of 128 voxels): origin voxel, edge, constant index.
    large_tiles: Vec<(IVec3, i32, u32)>,
    /// Inclusive index bounds of the stored blocks' non-background voxels.
    voxel_min: IVec3,
    voxel_max: IVec3,
    active_voxels: u64,
}

impl SparseGrid {
    /// Builds the grid from a raw VDB copy. Tiles become constant blocks (or constant regions
    /// for tiles of 128³ voxels and more).
    pub fn from_raw(raw: &RawFloatGrid) -> Self {
        let transform = GridTransform::from_cols_array(&raw.world_from_index);
        let mut blocks: Vec<(IVec3, BlockSource)> = Vec::new();
        for (n, o) in raw.leaf_origins.iter().enumerate() {
            blocks.push((IVec3::from_array(*o) >> BLOCK_SHIFT, BlockSource::Leaf(n)));
        }
        for &(o, edge, v) in &raw.tiles {
            let origin = IVec3::from_array(o);
            if edge >= REGION_VOXELS && edge % REGION_VOXELS == 0 && (origin % REGION_VOXELS) == IVec3::ZERO {
                blocks.push((origin >> BLOCK_SHIFT, BlockSource::LargeTile(edge, v)));
                continue;
            }
            let per_axis = (edge / BLOCK_DIM).max(1);
            let base = origin >> BLOCK_SHIFT;
            for x in 0..per_axis {
                for y in 0..per_axis {
                    for z in 0..per_axis {
                        blocks.push((base + IVec3::new(x, y, z), BlockSource::Constant(v)));
                    }
                }
            }
        }
        Self::assemble(raw.name.clone(), raw.background, transform, blocks, &raw.leaf_values, raw.active_voxel_count)
    }

    /// Builds a grid from dense blocks given by origin (any voxel of the block) and 512 values
    /// each. Used by code that derives grids (filtered densities, caches) and by tests.
    pub fn from_blocks(
        name: impl Into<String>,
        background: f32,
        transform: GridTransform,
        blocks: Vec<(IVec3, Vec<f32>)>,
    ) -> Self {
        let mut values = Vec::with_capacity(blocks.len() * BLOCK_VOXELS);
        let mut sources = Vec::with_capacity(blocks.len());
        let mut active = 0u64;
        for (n, (o, v)) in blocks.into_iter().enumerate() {
            assert_eq!(v.len(), BLOCK_VOXELS, "a block has 512 values");
            active += v.iter().filter(|&&x| x != background).count() as u64;
            values.extend_from_slice(&v);
            sources.push((o >> BLOCK_SHIFT, BlockSource::Leaf(n)));
        }
        Self::assemble(name.into(), background, transform, sources, &values, active)
    }

    /// Builds the grid from its blocks (block key, where its values come from), the leaves'
    /// values (512 per leaf) and the active voxel count.
    fn assemble(
        name: String,
        background: f32,
        transform: GridTransform,
        blocks: Vec<(IVec3, BlockSource)>,
        leaf_values: &[f32],
        active_voxels: u64,
    ) -> Self {
        let mut grid = SparseGrid {
            name,
            background,
            transform,
            index: BlockIndex::empty(NO_BLOCK),
            values: Vec::with_capacity(leaf_values.len()),
            dense_origins: Vec::new(),
            dense_max: Vec::new(),
            constants: Vec::new(),
            small_tiles: Vec::new(),
            large_tiles: Vec::new(),
            voxel_min: IVec3::MAX,
            voxel_max: IVec3::MIN,
            active_voxels,
        };
        let mut index = SparseIndexBuilder::new(NO_BLOCK);
        let mut occupied_blocks: Vec<IVec3> = Vec::new();
        let mut occupied_regions: Vec<IVec3> = Vec::new();
        for (b, src) in blocks {
            match src {
                BlockSource::Leaf(n) => {
                    let v = &leaf_values[n * BLOCK_VOXELS..(n + 1) * BLOCK_VOXELS];
                    grid.add_leaf(&mut index, &mut occupied_blocks, b, v);
                }
                BlockSource::Constant(c) => grid.add_tile(&mut index, &mut occupied_blocks, b, c),
                BlockSource::LargeTile(edge, c) => grid.add_large_tile(&mut index, &mut occupied_regions, b, edge, c),
            }
        }
        flag_near(&mut index, occupied_blocks, occupied_regions);
        grid.index = BlockIndex::build(index, NO_BLOCK);
        grid
    }

    /// Adds the dense block `b` of values `v` (512), its voxels other than the background to
    /// the voxel bounds, and `b` to `occupied_blocks` if it holds any.
    fn add_leaf(&mut self, index: &mut SparseIndexBuilder, occupied_blocks: &mut Vec<IVec3>, b: IVec3, v: &[f32]) {
        let origin = b * BLOCK_DIM;
        let mut max = f32::NEG_INFINITY;
        let mut any = false;
        for (i, &x) in v.iter().enumerate() {
            max = max.max(x);
            if x != self.background {
                any = true;
                let c = origin + local_coord(i);
                self.voxel_min = self.voxel_min.min(c);
                self.voxel_max = self.voxel_max.max(c);
            }
        }
        if any {
            occupied_blocks.push(b);
        }
        index.set(b, self.dense_origins.len() as u32);
        self.dense_origins.push(origin);
        self.dense_max.push(max);
        self.values.extend_from_slice(v);
    }

    /// Adds block `b` as a tile of constant value `c`, occupied (bounds, `occupied_blocks`)
    /// unless `c` is the background.
    fn add_tile(&mut self, index: &mut SparseIndexBuilder, occupied_blocks: &mut Vec<IVec3>, b: IVec3, c: f32) {
        let origin = b * BLOCK_DIM;
        let ci = self.constants.len() as u32;
        index.set(b, CONSTANT | ci);
        self.constants.push(c);
        self.small_tiles.push((b, ci));
        if c != self.background {
            occupied_blocks.push(b);
            self.voxel_min = self.voxel_min.min(origin);
            self.voxel_max = self.voxel_max.max(origin + IVec3::splat(BLOCK_DIM - 1));
        }
    }

    /// Adds a tile of `edge` voxels (whole regions) and constant value `c` at block `b`, its
    /// regions to `occupied_regions` unless `c` is the background.
    fn add_large_tile(
        &mut self,
        index: &mut SparseIndexBuilder,
        occupied_regions: &mut Vec<IVec3>,
        b: IVec3,
        edge: i32,
        c: f32,
    ) {
        let origin = b * BLOCK_DIM;
        let ci = self.constants.len() as u32;
        self.constants.push(c);
        self.large_tiles.push((origin, edge, ci));
        let near = if c != self.background { NEAR } else { 0 };
        let r0 = origin >> (3 + REGION_SHIFT);
        let n = edge / REGION_VOXELS;
        for x in 0..n {
            for y in 0..n {
                for z in 0..n {
                    let r = r0 + IVec3::new(x, y, z);
                    index.set_region(r, CONSTANT | near | ci);
                    if near != 0 {
                        occupied_regions.push(r);
                    }
                }
            }
        }
        if near != 0 {
            self.voxel_min = self.voxel_min.min(origin);
            self.voxel_max = self.voxel_max.max(origin + IVec3::splat(edge - 1));
        }
    }

    /// True when every trilinear sample inside block `block` is the background (no block
    /// within one block holds anything else).
    #[inline(always)]
    pub fn empty_near(&self, block: IVec3) -> bool {
        self.index.get(block) & NEAR == 0
    }

    /// The largest cell around block `block` in which every trilinear sample is the background:
    /// its origin voxel and edge (voxels) — a cell of absent regions (128³ voxels or larger, far
    /// from any data), a uniform empty region, else the block itself — or `None` if the block
    /// is not [`empty_near`](Self::empty_near).
    #[inline]
    pub fn empty_cell(&self, block: IVec3) -> Option<(IVec3, i32)> {
        match self.index.lookup(block) {
            Lookup::Absent => {
                let (first, edge) = self.index.absent_cell(block);
                Some((first * BLOCK_DIM, edge * BLOCK_DIM))
            }
            Lookup::Uniform(e) if e & NEAR == 0 => Some(((block >> REGION_SHIFT) * REGION_VOXELS, REGION_VOXELS)),
            Lookup::Uniform(_) => None,
            Lookup::Table(e) => (e & NEAR == 0).then_some((block * BLOCK_DIM, BLOCK_DIM)),
        }
    }

    /// World point `p` in index space and the block containing it, as the empty-space skip
    /// ([`skip_run`](Self::skip_run)) sees it.
    #[inline]
    fn block_containing(&self, p: Vec3) -> (Vec3, IVec3) {
        let ip = self.transform.index_from_world(p).0;
        (ip, floor_ivec3(ip + Vec3::splat(0.5)) >> BLOCK_SHIFT)
    }

    /// If the block containing world point `p` is [`empty_near`](Self::empty_near), the
    /// distance along the unit world direction `dir` to the exit of its empty cell (see
    /// [`empty_cell`](Self::empty_cell)); otherwise 0.
    #[inline]
    pub fn empty_run(&self, p: Vec3, dir: Vec3) -> f32 {
        self.skip_run(p, dir).unwrap_or(0.0)
    }

    /// [`empty_run`](Self::empty_run) as `Ok` where the block containing `p` is empty near;
    /// otherwise `Err` of the distance along `dir` to that block's exit, less a hundredth of a
    /// voxel (every point of the ray before it lies in the same block, whatever the rounding).
    /// One transform and one look-up for both (the camera march asks at every block it enters).
    #[inline]
    pub fn skip_run(&self, p: Vec3, dir: Vec3) -> Result<f32, f32> {
        let (ip, block) = self.block_containing(p);
        let idir = self.transform.index_direction(dir);
        match self.empty_cell(block) {
            Some((origin, edge)) => Ok(box_exit(ip, idir, origin, edge)),
            None => {
                // Index units per unit of the parameter along the ray: a hundredth of a voxel.
                let margin = 0.01 / idir.abs().max_element().max(f32::MIN_POSITIVE);
                Err(block_exit(ip, idir, block) - margin)
            }
        }
    }

    /// [`skip_run`](Self::skip_run) of several grids read together: `Ok(run)` where every one
    /// is empty (the shortest run; 0 without grids), `Err(run)` where any holds `p` in a block
    /// that is not empty (the longest such stretch).
    #[inline]
    pub fn skip_run_of<'g>(grids: impl IntoIterator<Item = &'g SparseGrid>, p: Vec3, dir: Vec3) -> Result<f32, f32> {
        let mut empty = f32::INFINITY;
        let mut occupied: Option<f32> = None;
        for g in grids {
            match g.skip_run(p, dir) {
                Ok(run) => empty = empty.min(run),
                Err(run) => occupied = Some(occupied.map_or(run, |o| o.max(run))),
            }
        }
        match occupied {
            Some(run) => Err(run.max(0.0)),
            None if empty.is_finite() => Ok(empty),
            None => Ok(0.0),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn background(&self) -> f32 {
        self.background
    }
    pub fn transform(&self) -> &GridTransform {
        &self.transform
    }
    /// Active voxels as counted by the source (tiles counted per voxel).
    pub fn active_voxels(&self) -> u64 {
        self.active_voxels
    }

    /// The values on the box `lo + [0, dim)` (per axis) into `out` (index `(x·dim.y + y)·dim.z
    /// + z`), each block the box overlaps looked up once and copied a z-run at a time: the
    /// values [`value`](Self::value) gives, voxel by voxel. Whether any of them is non-zero.
    pub fn gather_box(&self, lo: IVec3, dim: IVec3, out: &mut [f32]) -> bool {
        let hi = lo + dim - IVec3::ONE;
        let (b0, b1) = (lo >> BLOCK_SHIFT, hi >> BLOCK_SHIFT);
        let (dy, dz) = (dim.y as usize, dim.z as usize);
        let mut any = false;
        for bx in b0.x..=b1.x {
            for by in b0.y..=b1.y {
                for bz in b0.z..=b1.z {
                    let b = IVec3::new(bx, by, bz);
                    let block = self.block(b);
                    let (a, e) = (lo.max(b * BLOCK_DIM), hi.min(b * BLOCK_DIM + IVec3::splat(BLOCK_DIM - 1)));
                    let n = (e.z - a.z + 1) as usize;
                    for x in a.x..=e.x {
                        for y in a.y..=e.y {
                            let at = ((x - lo.x) as usize * dy + (y - lo.y) as usize) * dz + (a.z - lo.z) as usize;
                            let run = &mut out[at..at + n];
                            match block {
                                Some(Block::Dense(v)) => {
                                    let from = local_index(IVec3::new(x, y, a.z));
                                    run.copy_from_slice(&v[from..from + n]);
                                }
                                Some(Block::Constant(c)) => run.fill(c),
                                None => run.fill(self.background),
                            }
                            any |= run.iter().any(|&v| v != 0.0);
                        }
                    }
                }
            }
        }
        any
    }

    /// The block with block coordinate `block` (= voxel >> 3), if stored.
    #[inline(always)]
    pub fn block(&self, block: IVec3) -> Option<Block<'_>> {
        let entry = self.index.get(block);
        let i = entry & INDEX_MASK;
        if i == NO_BLOCK {
            None
        } else if entry & CONSTANT != 0 {
            Some(Block::Constant(self.constants[i as usize]))
        } else {
            let s = i as usize * BLOCK_VOXELS;
            Some(Block::Dense(&self.values[s..s + BLOCK_VOXELS]))
        }
    }

    /// The slot of a stored dense block (its place in the grid's block data), if any. Grids
    /// built by [`from_blocks`](Self::from_blocks) from the same origins in the same order
    /// share slots, so one look-up serves all of them.
    #[inline(always)]
    pub fn dense_slot(&self, block: IVec3) -> Option<usize> {
        let entry = self.index.get(block);
        let i = entry & INDEX_MASK;
        (i != NO_BLOCK && entry & CONSTANT == 0).then_some(i as usize)
    }

    /// The 512 values of the dense block in `slot`.
    #[inline(always)]
    pub fn dense_values(&self, slot: usize) -> &[f32] {
        &self.values[slot * BLOCK_VOXELS..(slot + 1) * BLOCK_VOXELS]
    }

    /// Largest value of a block (the background where none is stored), for empty-space skipping.
    #[inline(always)]
    pub fn block_max(&self, block: IVec3) -> f32 {
        let entry = self.index.get(block);
        let i = entry & INDEX_MASK;
        if i == NO_BLOCK {
            self.background
        } else if entry & CONSTANT != 0 {
            self.constants[i as usize]
        } else {
            self.dense_max[i as usize]
        }
    }

    /// The largest value anywhere: of the stored blocks and tiles, and the background.
    pub fn max_value(&self) -> f32 {
        self.dense_max.iter().chain(&self.constants).fold(self.background, |m, &v| m.max(v))
    }

    /// The value of voxel `ijk` (the background outside stored blocks).
    #[inline(always)]
    pub fn value(&self, ijk: IVec3) -> f32 {
        match self.block(ijk >> BLOCK_SHIFT) {
            Some(b) => b.value(local_index(ijk)),
            None => self.background,
        }
    }

    /// Trilinear interpolation in index space (voxel centres at integers).
    #[inline]
    pub fn sample_index(&self, p: IndexPoint) -> f32 {
        let i = floor_ivec3(p.0);
        let f = p.0 - i.as_vec3();
        let mut c = [0.0f32; 8];
        if (i & IVec3::splat(7)).cmplt(IVec3::splat(7)).all() {
            // All eight corners share one block: one table lookup.
            match self.block(i >> BLOCK_SHIFT) {
                None => return self.background,
                Some(Block::Constant(v)) => return v,
                Some(Block::Dense(v)) => {
                    let l = local_index(i);
                    for (n, cn) in c.iter_mut().enumerate() {
                        let (dx, dy, dz) = (n >> 2, (n >> 1) & 1, n & 1);
                        *cn = v[l + dx * 64 + dy * 8 + dz];
                    }
                }
            }
        } else {
            // The corners straddle 2, 4 or 8 blocks: each is looked up once.
            let base = i >> BLOCK_SHIFT;
            let cross = straddled_axes(i);
            let mut blocks: [Option<Option<Block<'_>>>; 8] = [None; 8];
            for (n, cn) in c.iter_mut().enumerate() {
                let key = n & cross;
                let block = *blocks[key].get_or_insert_with(|| self.block(base + corner_offset(key)));
                *cn = match block {
                    Some(b) => b.value(local_index(i + corner_offset(n))),
                    None => self.background,
                };
            }
        }
        trilinear(&c, f)
    }

    /// Trilinear interpolation at a world-space point.
    #[inline]
    pub fn sample_world(&self, p: Vec3) -> f32 {
        self.sample_index(self.transform.index_from_world(p))
    }

    /// Inclusive index bounds of voxels that differ from the background, or `None` if none do.
    pub fn voxel_bounds(&self) -> Option<(IVec3, IVec3)> {
        (self.voxel_min.cmple(self.voxel_max).all()).then_some((self.voxel_min, self.voxel_max))
    }

    /// World bounds of the extents of the non-background voxels (axis-aligned box).
    pub fn world_bounds(&self) -> Option<(Vec3, Vec3)> {
        let (lo, hi) = self.voxel_bounds()?;
        let (lo, hi) = (lo.as_vec3() - 0.5, hi.as_vec3() + 0.5);
        let mut wmin = Vec3::INFINITY;
        let mut wmax = Vec3::NEG_INFINITY;
        for c in 0..8 {
            let p = Vec3::new(
                if c & 1 != 0 { hi.x } else { lo.x },
                if c & 2 != 0 { hi.y } else { lo.y },
                if c & 4 != 0 { hi.z } else { lo.z },
            );
            let w = self.transform.world_from_index(IndexPoint(p));
            wmin = wmin.min(w);
            wmax = wmax.max(w);
        }
        Some((wmin, wmax))
    }

    /// Visits every stored block: its origin voxel and contents (large tiles block by block).
    pub fn for_each_block<'a>(&'a self, mut f: impl FnMut(IVec3, Block<'a>)) {
        for (n, &origin) in self.dense_origins.iter().enumerate() {
            f(origin, Block::Dense(&self.values[n * BLOCK_VOXELS..(n + 1) * BLOCK_VOXELS]));
        }
        for &(b, ci) in &self.small_tiles {
            f(b * BLOCK_DIM, Block::Constant(self.constants[ci as usize]));
        }
        for &(origin, edge, ci) in &self.large_tiles {
            let n = edge / BLOCK_DIM;
            for x in 0..n {
                for y in 0..n {
                    for z in 0..n {
                        f(origin + IVec3::new(x, y, z) * BLOCK_DIM, Block::Constant(self.constants[ci as usize]));
                    }
                }
            }
        }
    }

    /// Visits the origin voxel of every stored block (dense, or a tile of one block) none of whose
    /// 26 neighbours is stored: a stray block, far from the rest of the data. Large tiles are
    /// never stray.
    pub fn for_each_stray_block(&self, mut f: impl FnMut(IVec3)) {
        let blocks = self.dense_origins.iter().map(|&o| o >> BLOCK_SHIFT).chain(self.small_tiles.iter().map(|t| t.0));
        for b in blocks {
            if (0..27).filter(|&n| n != 13).all(|n| self.block(b + neighbour_offset(n)).is_none()) {
                f(b * BLOCK_DIM);
            }
        }
    }

    /// Visits every voxel whose value differs from the background (tiles expanded).
    pub fn for_each_voxel(&self, mut f: impl FnMut(IVec3, f32)) {
        self.for_each_block(|origin, block| block.for_each_voxel(origin, self.background, &mut f));
    }

    /// Bytes held by this grid.
    pub fn memory_bytes(&self) -> usize {
        self.index.memory_bytes()
            + self.values.len() * 4
            + self.dense_origins.len() * 12
            + self.dense_max.len() * 4
            + self.constants.len() * 4
            + self.small_tiles.len() * 16
            + self.large_tiles.len() * 20
    }

    /// Whether the grid holds tiles of 128³ voxels or more (stored per region, not per block).
    pub fn has_large_tiles(&self) -> bool {
        !self.large_tiles.is_empty()
    }

    /// Number of stored blocks (dense and constant; a large tile counts each of its blocks).
    pub fn block_count(&self) -> u64 {
        let large: u64 = self.large_tiles.iter().map(|&(_, e, _)| ((e / BLOCK_DIM) as u64).pow(3)).sum();
        (self.dense_origins.len() + self.small_tiles.len()) as u64 + large
    }
}

enum BlockSource {
    Leaf(usize),
    Constant(f32),
    /// A tile covering whole regions: edge (voxels) and value.
    LargeTile(i32, f32),
}

/// Near flags: every neighbour of an occupied block (creating the regions they fall in),
/// and, conservatively, every block of the regions around an occupied large tile.
fn flag_near(index: &mut SparseIndexBuilder, occupied_blocks: Vec<IVec3>, occupied_regions: Vec<IVec3>) {
    for b in occupied_blocks {
        for n in 0..27 {
            index.update(b + neighbour_offset(n), |e| e | NEAR);
        }
    }
    for r in occupied_regions {
        for n in 0..27 {
            let q = r + neighbour_offset(n);
            if index.has_region(q) {
                index.update_region(q, |e| e | NEAR);
            } else {
                index.set_region(q, NO_BLOCK | NEAR);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_with(voxels: &[(IVec3, f32)]) -> SparseGrid {
        let mut blocks: std::collections::BTreeMap<[i32; 3], Vec<f32>> = Default::default();
        for &(c, v) in voxels {
            let c: IVec3 = c;
            let b = blocks.entry((c >> 3i32).to_array()).or_insert_with(|| vec![0.0; BLOCK_VOXELS]);
            b[local_index(c)] = v;
        }
        let blocks: Vec<(IVec3, Vec<f32>)> = blocks.into_iter().map(|(b, v)| (IVec3::from_array(b) * 8, v)).collect();
        SparseGrid::from_blocks("g", 0.0, GridTransform::uniform(0.5), blocks)
    }

    #[test]
    fn point_and_trilinear_lookups() {
        let g = grid_with(&[(IVec3::new(7, 0, 0), 2.0), (IVec3::new(8, 0, 0), 4.0), (IVec3::new(-1, 3, 2), 1.0)]);
        assert_eq!(g.value(IVec3::new(7, 0, 0)), 2.0);
        assert_eq!(g.value(IVec3::new(-1, 3, 2)), 1.0);
        assert_eq!(g.value(IVec3::new(100, 0, 0)), 0.0);
        // Across a block boundary: halfway between voxels 7 and 8 is their mean.
        assert!((g.sample_index(IndexPoint(Vec3::new(7.5, 0.0, 0.0))) - 3.0).abs() < 1e-6);
        // World space: voxel size 0.5, voxel 8's centre is at x = 4.
        assert!((g.sample_world(Vec3::new(4.0, 0.0, 0.0)) - 4.0).abs() < 1e-6);
        assert_eq!(g.voxel_bounds(), Some((IVec3::new(-1, 0, 0), IVec3::new(8, 3, 2))));
        assert_eq!(g.block_max(IVec3::new(1, 0, 0)), 4.0);
        assert_eq!(g.block_max(IVec3::new(5, 5, 5)), 0.0);
        assert!(!g.empty_near(IVec3::new(2, 0, 0)) && !g.empty_near(IVec3::new(-2, 1, 1)));
        assert!(
            g.empty_near(IVec3::new(3, 0, 0)) && g.empty_near(IVec3::new(0, -2, 0)) && g.empty_near(IVec3::splat(50))
        );
        let mut n = 0;
        g.for_each_voxel(|_, _| n += 1);
        assert_eq!(n, 3);
    }

    #[test]
    fn floor_matches_std() {
        for v in [-2.5f32, -1.0, -0.999, -0.0, 0.0, 0.3, 1.0, 7.99, 1e6 + 0.5, -3e6 - 0.25] {
            let p = Vec3::new(v, -v, v * 0.5);
            assert_eq!(floor_ivec3(p), p.floor().as_ivec3(), "{p}");
        }
    }

    #[test]
    fn local_index_round_trip() {
        for i in 0..BLOCK_VOXELS {
            assert_eq!(local_index(local_coord(i) + IVec3::new(-16, 8, 24)), i);
        }
    }
}
