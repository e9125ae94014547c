//! [`VelocityGrid`]: a vector grid stored packed — the three components of a voxel side by side
//! in 8³ blocks, so one block look-up and one set of trilinear weights serve the whole vector.
//! A staggered grid (a MAC grid, OpenVDB's `staggered` class, as Mantaflow writes it: component
//! c of voxel i lives on the cell's −c face, at index i − ½ along c) is averaged to the cell
//! centres when it is built, ½(u_c(i) + u_c(i + e_c)), exact for a linear field (a face the
//! grid does not hold, at the data's edge, takes the other face's value), then read like a
//! cell-centred one. Knows nothing of units, shutters or what moves: values come back as
//! stored.

use glam::{IVec3, Vec3};
use rustc_hash::FxHashSet;

use super::block_index::BlockIndex;
use super::index_math::{local_coord, local_index, neighbour_offset, BLOCK_DIM, BLOCK_SHIFT, BLOCK_VOXELS};
use super::sparse_grid::SparseGrid;
use super::sparse_index::SparseIndexBuilder;
use super::transform::{GridTransform, IndexPoint};

const NONE: u32 = u32::MAX;

/// A vector per voxel in packed 8³ blocks, cell-centred; immutable and `Sync`.
#[derive(Debug, Clone)]
pub struct VelocityGrid {
    transform: GridTransform,
    index: BlockIndex,
    /// 512 vectors per stored block, in the order of [`local_index`].
    values: Vec<[f32; 3]>,
    /// Bound on the length of any sample (the vector of the components' largest magnitudes).
    max_length: f32,
    /// The components' largest magnitudes.
    max_abs: [f32; 3],
}

/// One layer of extension: every unknown voxel with a known face neighbour takes the mean of
/// those neighbours' vectors (all from the previous layer: the result does not depend on the
/// order voxels are visited in).
fn extend_one_layer(index: &BlockIndex, keys: &[IVec3], values: &mut [[f32; 3]], known: &mut [bool]) {
    let slot_of = |ijk: IVec3| match index.get(ijk >> BLOCK_SHIFT) {
        NONE => None,
        s => Some(s as usize * BLOCK_VOXELS + local_index(ijk)),
    };
    let mut updates: Vec<(usize, [f32; 3])> = Vec::new();
    for (slot, &b) in keys.iter().enumerate() {
        let origin = b * BLOCK_DIM;
        for i in 0..BLOCK_VOXELS {
            let at = slot * BLOCK_VOXELS + i;
            if known[at] {
                continue;
            }
            let ijk = origin + local_coord(i);
            let (mut sum, mut n) = (Vec3::ZERO, 0);
            for axis in 0..3 {
                for step in [-1, 1] {
                    let mut q = ijk;
                    q[axis] += step;
                    if let Some(j) = slot_of(q).filter(|&j| known[j]) {
                        sum += Vec3::from_array(values[j]);
                        n += 1;
                    }
                }
            }
            if n > 0 {
                let mut mean = sum / n as f32;
                if !mean.is_finite() {
                    // Neighbours near f32's largest overflow the sum, not the mean.
                    let mut wide = glam::DVec3::ZERO;
                    for axis in 0..3 {
                        for step in [-1, 1] {
                            let mut q = ijk;
                            q[axis] += step;
                            if let Some(j) = slot_of(q).filter(|&j| known[j]) {
                                wide += Vec3::from_array(values[j]).as_dvec3();
                            }
                        }
                    }
                    mean = (wide / n as f64).as_vec3();
                }
                updates.push((at, mean.to_array()));
            }
        }
    }
    for (at, v) in updates {
        values[at] = v;
        known[at] = true;
    }
}

/// The blocks a velocity grid of `components` stores, sorted: theirs, with staggered faces the
/// blocks below each block's first face, and with extension `layers` every block beside them.
fn velocity_blocks(components: &[SparseGrid; 3], staggered: bool, layers: u32) -> Vec<IVec3> {
    let mut blocks: FxHashSet<IVec3> = FxHashSet::default();
    for (axis, g) in components.iter().enumerate() {
        g.for_each_block(|origin, _| {
            let b = origin >> BLOCK_SHIFT;
            blocks.insert(b);
            if staggered {
                // The voxels below a block's first face average it too.
                let mut below = b;
                below[axis] -= 1;
                blocks.insert(below);
            }
        });
    }
    if layers > 0 {
        // Room for the layers: every block beside one that holds data.
        let around: Vec<IVec3> = blocks.iter().copied().collect();
        for b in around {
            for n in 0..27 {
                blocks.insert(b + neighbour_offset(n));
            }
        }
    }
    let mut keys: Vec<IVec3> = blocks.into_iter().collect();
    keys.sort_unstable_by_key(|k| (k.x, k.y, k.z));
    keys
}

/// The velocity at voxel `ijk` of `components` (staggered: the mean of its two faces per axis)
/// and whether the grids hold one there.
fn voxel_vector(components: &[SparseGrid; 3], staggered: bool, ijk: IVec3) -> ([f32; 3], bool) {
    let mut held = false;
    let v: [f32; 3] = std::array::from_fn(|axis| {
        let g = &components[axis];
        let (a, bg) = (g.value(ijk), g.background());
        if staggered {
            let mut next = ijk;
            next[axis] += 1;
            let b = g.value(next);
            held |= a != bg || b != bg;
            // A face the grid does not hold (the smoke's edge) takes the other's.
            match (a != bg, b != bg) {
                (true, false) => a,
                (false, true) => b,
                // Halves first where the sum would overflow f32.
                _ if (a + b).is_finite() => 0.5 * (a + b),
                _ => 0.5 * a + 0.5 * b,
            }
        } else {
            held |= a != bg;
            a
        }
    });
    (v, held)
}

/// The blocks of `keys` (their `values`, 512 a block) that hold a `known` vector, and their
/// index: blocks the extension layers did not reach hold nothing.
fn known_blocks(keys: &[IVec3], values: &[[f32; 3]], known: &[bool]) -> (BlockIndex, Vec<[f32; 3]>) {
    let mut builder = SparseIndexBuilder::new(NONE);
    let mut kept = Vec::with_capacity(values.len());
    for (slot, &b) in keys.iter().enumerate() {
        let range = slot * BLOCK_VOXELS..(slot + 1) * BLOCK_VOXELS;
        if known[range.clone()].iter().any(|&k| k) {
            builder.set(b, (kept.len() / BLOCK_VOXELS) as u32);
            kept.extend_from_slice(&values[range]);
        }
    }
    (BlockIndex::build(builder, NONE), kept)
}

impl VelocityGrid {
    /// The grid of `components` (x, y, z; same transform, background 0 outside their blocks),
    /// staggered or cell-centred.
    pub fn new(components: [SparseGrid; 3], staggered: bool) -> Self {
        Self::extended(components, staggered, 0)
    }

    /// [`new`](Self::new), with the velocity carried `layers` voxels (at most 8) beyond the
    /// voxels that hold one: each layer's voxels take the mean of their face neighbours' known
    /// vectors. A simulation stores velocity where its smoke is, so without this nothing moves
    /// into empty space and a blurred leading edge stops where the smoke is at the frame.
    pub fn extended(components: [SparseGrid; 3], staggered: bool, layers: u32) -> Self {
        let transform = *components[0].transform();
        let layers = layers.min(BLOCK_DIM as u32);
        let keys = velocity_blocks(&components, staggered, layers);
        let mut builder = SparseIndexBuilder::new(NONE);
        let mut values = Vec::with_capacity(keys.len() * BLOCK_VOXELS);
        let mut known = vec![false; keys.len() * BLOCK_VOXELS];
        for (slot, &b) in keys.iter().enumerate() {
            builder.set(b, slot as u32);
            let origin = b * BLOCK_DIM;
            for i in 0..BLOCK_VOXELS {
                let (v, held) = voxel_vector(&components, staggered, origin + local_coord(i));
                known[slot * BLOCK_VOXELS + i] = held;
                values.push(v);
            }
        }
        let mut index = BlockIndex::build(builder, NONE);
        for _ in 0..layers {
            extend_one_layer(&index, &keys, &mut values, &mut known);
        }
        if layers > 0 {
            (index, values) = known_blocks(&keys, &values, &known);
        }
        let mut max_abs = [0.0f32; 3];
        for v in &values {
            for axis in 0..3 {
                max_abs[axis] = max_abs[axis].max(v[axis].abs());
            }
        }
        VelocityGrid { transform, index, values, max_length: Vec3::from_array(max_abs).length(), max_abs }
    }

    pub fn transform(&self) -> &GridTransform {
        &self.transform
    }

    /// No sample is longer than this (the grid's own units).
    pub fn max_length(&self) -> f32 {
        self.max_length
    }

    /// [`max_length`](Self::max_length) in double precision, for messages: finite for any
    /// finite grid, where the f32 length of components near f32's largest overflows.
    pub fn max_length_f64(&self) -> f64 {
        glam::DVec3::from_array(self.max_abs.map(f64::from)).length()
    }

    #[inline(always)]
    fn voxel(&self, ijk: IVec3) -> Vec3 {
        match self.index.get(ijk >> BLOCK_SHIFT) {
            NONE => Vec3::ZERO,
            slot => Vec3::from_array(self.values[slot as usize * BLOCK_VOXELS + local_index(ijk)]),
        }
    }

    /// The vector at index point `p` (voxel centres at integers), trilinear.
    #[inline]
    pub fn sample_index(&self, p: IndexPoint) -> Vec3 {
        let i = super::index_math::floor_ivec3(p.0);
        let f = p.0 - i.as_vec3();
        let mut c = [Vec3::ZERO; 8];
        if (i & IVec3::splat(7)).cmplt(IVec3::splat(7)).all() {
            // All eight corners share one block: one look-up.
            match self.index.get(i >> BLOCK_SHIFT) {
                NONE => return Vec3::ZERO,
                slot => {
                    let base = slot as usize * BLOCK_VOXELS + local_index(i);
                    for (n, cn) in c.iter_mut().enumerate() {
                        let (dx, dy, dz) = (n >> 2, (n >> 1) & 1, n & 1);
                        *cn = Vec3::from_array(self.values[base + dx * 64 + dy * 8 + dz]);
                    }
                }
            }
        } else {
            for (n, cn) in c.iter_mut().enumerate() {
                *cn = self.voxel(i + IVec3::new((n >> 2) as i32, ((n >> 1) & 1) as i32, (n & 1) as i32));
            }
        }
        let x00 = c[0].lerp(c[4], f.x);
        let x01 = c[1].lerp(c[5], f.x);
        let x10 = c[2].lerp(c[6], f.x);
        let x11 = c[3].lerp(c[7], f.x);
        let y0 = x00.lerp(x10, f.y);
        let y1 = x01.lerp(x11, f.y);
        y0.lerp(y1, f.z)
    }

    pub fn memory_bytes(&self) -> usize {
        self.values.len() * 12 + self.index.memory_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustc_hash::FxHashMap;

    fn grid(values: impl Fn(IVec3) -> f32) -> SparseGrid {
        let mut blocks: FxHashMap<IVec3, Vec<f32>> = FxHashMap::default();
        for x in 0..8 {
            for y in 0..8 {
                for z in 0..8 {
                    let v = IVec3::new(x, y, z);
                    blocks.entry(v >> 3).or_insert_with(|| vec![0.0; 512])[crate::grid::local_index(v)] = values(v);
                }
            }
        }
        SparseGrid::from_blocks(
            "c",
            0.0,
            GridTransform::uniform(0.5),
            blocks.into_iter().map(|(k, v)| (k << 3, v)).collect(),
        )
    }

    /// A MAC grid of the linear field u(x) = x (index units) stores u = i − ½ at voxel i (its −x
    /// face): read staggered, it gives the field back at every point (inside the data, whose
    /// last faces have no neighbour); read cell-centred it is half a voxel off.
    #[test]
    fn a_staggered_linear_field_is_read_back_exactly_at_any_point() {
        let mac = || [grid(|v| v.x as f32 - 0.5), grid(|v| 2.0 * (v.y as f32 - 0.5)), grid(|_| 1.0)];
        let staggered = VelocityGrid::new(mac(), true);
        let centred = VelocityGrid::new(mac(), false);
        for p in [Vec3::new(2.0, 3.0, 4.0), Vec3::new(2.3, 4.75, 1.5), Vec3::new(5.9, 1.1, 3.3)] {
            let s = staggered.sample_index(IndexPoint(p));
            assert!((s - Vec3::new(p.x, 2.0 * p.y, 1.0)).abs().max_element() < 1e-5, "{p}: {s}");
            let c = centred.sample_index(IndexPoint(p));
            assert!((c.x - (p.x - 0.5)).abs() < 1e-5, "{p}: {c}");
        }
        // The largest averaged components: x = 6.5 at voxel 7 (its +x face is not held), y = 13.
        // Extended, the field reaches past the data: the layers carry the edge's vectors on.
        let extended = VelocityGrid::extended(mac(), true, 3);
        let beyond = extended.sample_index(IndexPoint(Vec3::new(3.0, 3.0, 9.0)));
        assert!((beyond.z - 1.0).abs() < 1e-5 && beyond.x > 2.0, "{beyond}");
        assert_eq!(staggered.sample_index(IndexPoint(Vec3::new(3.0, 3.0, 9.0))), Vec3::ZERO);
        assert!((staggered.max_length() - Vec3::new(6.5, 13.0, 1.0).length()).abs() < 1e-4);
        assert!((centred.max_length() - Vec3::new(6.5, 13.0, 1.0).length()).abs() < 1e-4);
    }
}
