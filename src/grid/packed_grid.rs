//! [`PackedGrid`]: several float grids of one index space packed voxel by voxel (the
//! channels of a [`Lanes`] value a voxel), one 9³ brick per 8³ block: the block and the first
//! voxels of its +x, +y, +z neighbours, so the eight corners of every trilinear sample lie in
//! one brick — one block look-up and one set of weights serve every channel, with no branch
//! for samples that straddle blocks (a third of them). The camera march reads its
//! density, emission source and cached lighting this way. A sample is bit-identical to
//! sampling each grid on its own (the same eight corners, the same lerps, lane by lane). Built
//! once, immutable, `Sync`; knows nothing of what the channels mean.

use glam::{IVec3, Vec2, Vec4};
use rayon::prelude::*;

use super::block_index::BlockIndex;
use super::index_math::{corner_offset, floor_ivec3, local_index, trilinear_with, BLOCK_DIM, BLOCK_SHIFT};
use super::sparse_grid::SparseGrid;
use super::sparse_index::SparseIndexBuilder;
use super::transform::{GridTransform, IndexPoint};

/// Channels of the wide packed voxel.
pub const PACKED_CHANNELS: usize = 8;

/// Eight channels of one voxel (or of a sample): channels 0–3, then 4–7.
pub type Packed = [Vec4; 2];

/// What a packed voxel holds: a fixed number of float channels, interpolated lane by lane
/// with the scalar lerp a + (b − a)·t.
pub trait Lanes: Copy + Send + Sync + 'static {
    const CHANNELS: usize;
    fn set(&mut self, channel: usize, value: f32);
    fn get(&self, channel: usize) -> f32;
    fn lerp(a: Self, b: Self, t: f32) -> Self;
    fn splat_channels(values: &[f32]) -> Self;
}

impl Lanes for Packed {
    const CHANNELS: usize = PACKED_CHANNELS;
    #[inline(always)]
    fn set(&mut self, c: usize, v: f32) {
        self[c / 4][c % 4] = v;
    }
    #[inline(always)]
    fn get(&self, c: usize) -> f32 {
        self[c / 4][c % 4]
    }
    #[inline(always)]
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
    }
    fn splat_channels(v: &[f32]) -> Self {
        [Vec4::new(v[0], v[1], v[2], v[3]), Vec4::new(v[4], v[5], v[6], v[7])]
    }
}

/// `Lanes` for a glam vector of `$n` floats, lane c its component c.
macro_rules! vector_lanes {
    ($t:ty, $n:expr) => {
        impl Lanes for $t {
            const CHANNELS: usize = $n;
            #[inline(always)]
            fn set(&mut self, c: usize, v: f32) {
                self[c] = v;
            }
            #[inline(always)]
            fn get(&self, c: usize) -> f32 {
                self[c]
            }
            #[inline(always)]
            fn lerp(a: Self, b: Self, t: f32) -> Self {
                a + (b - a) * t
            }
            fn splat_channels(v: &[f32]) -> Self {
                <$t>::from_slice(&v[..$n])
            }
        }
    };
}

// Two channels (a medium's density and emission source): 8 bytes a voxel.
vector_lanes!(Vec2, 2);
// Four channels (RGB and a spare): 16 bytes a voxel.
vector_lanes!(Vec4, 4);

/// No block is stored here.
const NO_SLOT: u32 = u32::MAX;

/// Edge of a brick: a block and one voxel of apron along +x, +y and +z.
const BRICK_DIM: i32 = BLOCK_DIM + 1;
/// Voxels of a brick.
const BRICK_VOXELS: usize = (BRICK_DIM * BRICK_DIM * BRICK_DIM) as usize;

/// The place of local coordinate `l` (each 0…8) in a brick.
#[inline(always)]
fn brick_index(l: IVec3) -> usize {
    ((l.x * BRICK_DIM + l.y) * BRICK_DIM + l.z) as usize
}

/// A brick's offset of trilinear corner `n` (bits x, y, z).
const CORNER_OFFSETS: [usize; 8] = {
    let mut o = [0usize; 8];
    let mut n = 0;
    while n < 8 {
        let d = BRICK_DIM as usize;
        o[n] = (n >> 2) * d * d + ((n >> 1) & 1) * d + (n & 1);
        n += 1;
    }
    o
};

/// A block-sparse grid of `T::CHANNELS` floats a voxel.
pub struct PackedGrid<T: Lanes> {
    transform: GridTransform,
    /// Block coordinate → slot in `values`.
    index: BlockIndex,
    /// 512 voxels a slot.
    values: Vec<T>,
    /// Every channel's background (what a voxel outside the stored blocks reads).
    background: T,
}

/// Calls `f(channel, brick index, value)` for every voxel the grids store in the brick of
/// block `b`: the block itself and the first voxels of its +x, +y and +z neighbours (the
/// brick's eight 8³-or-smaller parts, each from one block of a grid).
fn for_each_brick_voxel(channels: &[Option<&SparseGrid>], b: IVec3, mut f: impl FnMut(usize, usize, f32)) {
    for (c, grid) in channels.iter().enumerate() {
        let Some(grid) = grid else { continue };
        for n in 0..8 {
            let d = corner_offset(n);
            let Some(block) = grid.block(b + d) else { continue };
            let lo = d * BLOCK_DIM;
            let hi = IVec3::new(
                if d.x == 1 { BRICK_DIM } else { BLOCK_DIM },
                if d.y == 1 { BRICK_DIM } else { BLOCK_DIM },
                if d.z == 1 { BRICK_DIM } else { BLOCK_DIM },
            );
            for x in lo.x..hi.x {
                for y in lo.y..hi.y {
                    for z in lo.z..hi.z {
                        let l = IVec3::new(x, y, z);
                        f(c, brick_index(l), block.value(local_index(l - lo)));
                    }
                }
            }
        }
    }
}

impl<T: Lanes> PackedGrid<T> {
    /// Packs `channels` (`None`: a channel of zeros), each block any of them stores holding
    /// all eight. `None` when the grids do not share one transform, or one holds a tile of
    /// 128³ voxels or more (packing it would store every voxel of the tile eight times).
    pub fn pack(channels: &[Option<&SparseGrid>]) -> Option<Self> {
        assert_eq!(channels.len(), T::CHANNELS, "one grid (or none) per channel");
        let grids: Vec<&SparseGrid> = channels.iter().flatten().copied().collect();
        let transform = *grids.first()?.transform();
        if grids.iter().any(|g| *g.transform() != transform || g.has_large_tiles()) {
            return None;
        }
        // Every block a grid stores, and the blocks whose apron reaches one (−1 along any
        // axis): a sample's lower corner's block holds all its corners.
        let mut blocks: Vec<IVec3> = Vec::new();
        for g in &grids {
            g.for_each_block(|origin, _| {
                let b = origin >> BLOCK_SHIFT;
                blocks.extend((0..8).map(|n| b - corner_offset(n)));
            });
        }
        blocks.sort_unstable_by_key(|b| (b.x, b.y, b.z));
        blocks.dedup();
        let lanes: Vec<f32> = channels.iter().map(|g| g.map_or(0.0, SparseGrid::background)).collect();
        let background = T::splat_channels(&lanes);
        // A brick of background alone is left out: its samples are the background, which a
        // block without a slot reads. Deciding that before allocating keeps an isolated voxel's
        // cost to its one brick (23 KiB of eight channels), not the eight candidates around it.
        let kept: Vec<IVec3> = blocks
            .into_par_iter()
            .filter(|&b| {
                let mut differs = false;
                for_each_brick_voxel(channels, b, |c, _, value| differs |= value.to_bits() != lanes[c].to_bits());
                differs
            })
            .collect();
        let mut values = vec![background; kept.len() * BRICK_VOXELS];
        values.par_chunks_mut(BRICK_VOXELS).zip(&kept).for_each(|(brick, &b)| {
            for_each_brick_voxel(channels, b, |c, l, value| brick[l].set(c, value));
        });
        let mut index = SparseIndexBuilder::new(NO_SLOT);
        for (slot, &b) in kept.iter().enumerate() {
            index.set(b, slot as u32);
        }
        Some(PackedGrid { transform, index: BlockIndex::build(index, NO_SLOT), values, background })
    }

    pub fn transform(&self) -> &GridTransform {
        &self.transform
    }

    /// Bytes held: the bricks and the block index.
    pub fn memory_bytes(&self) -> usize {
        self.values.len() * std::mem::size_of::<T>() + self.index.memory_bytes()
    }

    /// Trilinear interpolation of every channel in index space (voxel centres at integers):
    /// channel c equals the `sample_index` of the grid packed into it.
    #[inline]
    pub fn sample_index(&self, p: IndexPoint) -> T {
        let i = floor_ivec3(p.0);
        let f = p.0 - i.as_vec3();
        let slot = self.index.get(i >> BLOCK_SHIFT);
        if slot == NO_SLOT {
            return self.background;
        }
        let v = &self.values[slot as usize * BRICK_VOXELS..(slot as usize + 1) * BRICK_VOXELS];
        let l = brick_index(i & IVec3::splat(BLOCK_DIM - 1));
        let c: [T; 8] = std::array::from_fn(|n| v[l + CORNER_OFFSETS[n]]);
        trilinear_with(&c, f, T::lerp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::BLOCK_VOXELS;
    use glam::Vec3;

    fn grid(name: &str, t: GridTransform, background: f32, blocks: &[(IVec3, u32)]) -> SparseGrid {
        let blocks = blocks
            .iter()
            .map(|&(o, seed)| {
                let v = (0..BLOCK_VOXELS)
                    .map(|i| ((i as u32).wrapping_mul(2654435761).wrapping_add(seed) % 1000) as f32 * 0.01)
                    .collect();
                (o, v)
            })
            .collect();
        SparseGrid::from_blocks(name, background, t, blocks)
    }

    #[test]
    fn every_channel_samples_as_its_grid_bit_for_bit() {
        let t = GridTransform::from_cols_array(&[
            0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 2.0, 3.0, 1.0,
        ]);
        let a = grid("a", t, 0.0, &[(IVec3::new(0, 0, 0), 1), (IVec3::new(8, 0, 0), 2), (IVec3::new(0, 8, 8), 3)]);
        let b = grid("b", t, 0.25, &[(IVec3::new(8, 0, 0), 4), (IVec3::new(-8, -8, 0), 5)]);
        let c = grid("c", t, 0.0, &[(IVec3::new(0, 0, 8), 6)]);
        let channels = [Some(&a), Some(&b), None, Some(&c), None, Some(&a), Some(&c), Some(&b)];
        let packed = PackedGrid::<Packed>::pack(&channels).unwrap();
        let pair = PackedGrid::<Vec2>::pack(&[Some(&b), Some(&a)]).unwrap();
        // Points inside blocks, on their faces, edges and corners, and outside every block.
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for n in 0..20000 {
            let p = if n % 4 == 0 {
                Vec3::new(7.0 + next(), 7.0 + next(), 7.0 + next()) + Vec3::new(-8.0, -8.0, 0.0) * (n % 3) as f32
            } else {
                Vec3::new(next() * 28.0 - 10.0, next() * 28.0 - 10.0, next() * 28.0 - 4.0)
            };
            let s = packed.sample_index(IndexPoint(p));
            for (k, ch) in channels.iter().enumerate() {
                let want = ch.map_or(0.0, |g| g.sample_index(IndexPoint(p)));
                assert_eq!(s.get(k).to_bits(), want.to_bits(), "channel {k} at {p}");
            }
            let s = pair.sample_index(IndexPoint(p));
            assert_eq!(s.x.to_bits(), b.sample_index(IndexPoint(p)).to_bits(), "pair channel 0 at {p}");
            assert_eq!(s.y.to_bits(), a.sample_index(IndexPoint(p)).to_bits(), "pair channel 1 at {p}");
        }
    }

    #[test]
    fn grids_of_different_spaces_are_not_packed() {
        let t = GridTransform::from_cols_array(&[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        let u = GridTransform::from_cols_array(&[
            2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ]);
        let a = grid("a", t, 0.0, &[(IVec3::ZERO, 1)]);
        let b = grid("b", u, 0.0, &[(IVec3::ZERO, 2)]);
        assert!(PackedGrid::<Packed>::pack(&[Some(&a), Some(&b), None, None, None, None, None, None]).is_none());
        assert!(PackedGrid::<Packed>::pack(&[None; 8]).is_none());
        assert!(PackedGrid::<Vec2>::pack(&[Some(&a), Some(&b)]).is_none());
    }
}
