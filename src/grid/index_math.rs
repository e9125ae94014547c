//! Index-space arithmetic every grid shares: the 8³ block (its edge, its shift from voxel to
//! block coordinates, the local index of a voxel inside it), ⌊p⌋ without libm, the exit of a
//! ray from a box of voxels, and the one trilinear formula. Pure functions of coordinates; no
//! storage.

use glam::{IVec3, Vec3};

/// Edge length of a block in voxels.
pub const BLOCK_DIM: i32 = 1 << BLOCK_SHIFT;
/// Voxel coordinate → block coordinate: `ijk >> BLOCK_SHIFT`.
pub const BLOCK_SHIFT: i32 = 3;
/// Voxels per block.
pub const BLOCK_VOXELS: usize = 512;
/// The local index of voxel `ijk` inside its block.
#[inline]
pub fn local_index(ijk: IVec3) -> usize {
    let l = ijk & IVec3::splat(BLOCK_DIM - 1);
    (l.x * 64 + l.y * 8 + l.z) as usize
}

/// The offset of trilinear corner `n` (bits x, y, z = n >> 2, (n >> 1) & 1, n & 1) from the
/// lower corner: the corner order of [`trilinear`].
#[inline(always)]
pub fn corner_offset(n: usize) -> IVec3 {
    IVec3::new((n >> 2) as i32, ((n >> 1) & 1) as i32, (n & 1) as i32)
}

/// The offset of neighbour `n` (0…26) of a cell: each axis −1, 0 or 1 (x = n / 9, y = n / 3 % 3,
/// z = n % 3, minus one); 13 is the cell itself.
#[inline(always)]
pub fn neighbour_offset(n: i32) -> IVec3 {
    IVec3::new(n / 9 - 1, (n / 3) % 3 - 1, n % 3 - 1)
}

/// The axes along which the eight trilinear corners from voxel `i` cross into the next block,
/// as a corner mask (x 4, y 2, z 1): corner `n` lies in the block `(i >> BLOCK_SHIFT) +
/// corner_offset(n & mask)`.
#[inline(always)]
pub fn straddled_axes(i: IVec3) -> usize {
    let last = (i & IVec3::splat(BLOCK_DIM - 1)).cmpeq(IVec3::splat(BLOCK_DIM - 1));
    ((last.x as usize) << 2) | ((last.y as usize) << 1) | (last.z as usize)
}

/// Ray parameter from index-space point `p` along `dir` (index units per unit of the
/// parameter) to the exit of the voxel box of `edge` voxels starting at voxel `origin` (voxel i
/// covers [i − ½, i + ½]).
#[inline]
pub fn box_exit(p: Vec3, dir: Vec3, origin: IVec3, edge: i32) -> f32 {
    let lo = origin.as_vec3() - Vec3::splat(0.5);
    let hi = lo + Vec3::splat(edge as f32);
    let mut t = f32::INFINITY;
    for k in 0..3 {
        if dir[k] > 0.0 {
            t = t.min((hi[k] - p[k]) / dir[k]);
        } else if dir[k] < 0.0 {
            t = t.min((lo[k] - p[k]) / dir[k]);
        }
    }
    t.max(0.0)
}

/// [`box_exit`] of the 8³ block with block coordinate `block`.
#[inline]
pub fn block_exit(p: Vec3, dir: Vec3, block: IVec3) -> f32 {
    box_exit(p, dir, block * BLOCK_DIM, BLOCK_DIM)
}

/// ⌊p⌋ per component as integers, without a libm call (x86-64's baseline has no SSE4.1
/// rounding instruction, and `f32::floor` then costs a function call in the hot loops).
/// Valid for |p| < 2³¹.
#[inline]
pub fn floor_ivec3(p: Vec3) -> IVec3 {
    let i = p.as_ivec3(); // truncates toward zero
    i - IVec3::new((p.x < i.x as f32) as i32, (p.y < i.y as f32) as i32, (p.z < i.z as f32) as i32)
}

/// Trilinear interpolation of the 8 corner values `c` (index bits dx dy dz, as `local_index`
/// offsets) at fractions `f`: the one formula every sampler of the grids uses.
#[inline(always)]
pub fn trilinear(c: &[f32; 8], f: Vec3) -> f32 {
    trilinear_with(c, f, |a, b, t| a + (b - a) * t)
}

/// [`trilinear`] of corners of any kind with their `lerp`: the one order of lerps every sampler
/// uses, so samplers of packed channels return each channel's scalar sample bit for bit.
#[inline(always)]
pub fn trilinear_with<T: Copy>(c: &[T; 8], f: Vec3, lerp: impl Fn(T, T, f32) -> T) -> T {
    let x00 = lerp(c[0], c[4], f.x);
    let x01 = lerp(c[1], c[5], f.x);
    let x10 = lerp(c[2], c[6], f.x);
    let x11 = lerp(c[3], c[7], f.x);
    lerp(lerp(x00, x10, f.y), lerp(x01, x11, f.y), f.z)
}

/// The eight corners of the box [`lo`, `hi`], corner c taking `hi` on x where bit 0 of c is
/// set, on y bit 1, on z bit 2.
#[inline]
pub fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|c| Vec3::select(glam::BVec3::new(c & 1 != 0, c & 2 != 0, c & 4 != 0), hi, lo))
}

/// The local coordinate of a local index.
#[inline]
pub fn local_coord(i: usize) -> IVec3 {
    let i = i as i32;
    IVec3::new(i >> 6, (i >> 3) & 7, i & 7)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_27_neighbour_offsets_are_each_cell_around_once() {
        let all: std::collections::BTreeSet<(i32, i32, i32)> =
            (0..27).map(neighbour_offset).map(|o| (o.x, o.y, o.z)).collect();
        assert_eq!(all.len(), 27);
        assert!(all.iter().all(|&(x, y, z)| [x, y, z].iter().all(|c| (-1..=1).contains(c))));
        assert_eq!(neighbour_offset(13), IVec3::ZERO);
    }

    #[test]
    fn blocks_local_indices_and_floors_agree() {
        assert_eq!(BLOCK_DIM, 8);
        assert_eq!(BLOCK_VOXELS, (BLOCK_DIM * BLOCK_DIM * BLOCK_DIM) as usize);
        for v in [IVec3::new(-1, 0, 9), IVec3::new(17, -9, 8), IVec3::new(-8, -16, 7)] {
            let block = v >> BLOCK_SHIFT;
            assert_eq!(block * BLOCK_DIM + local_coord(local_index(v)), v);
        }
        for p in [Vec3::new(-0.5, 0.0, 2.999), Vec3::new(-3.0, 1e6, -1e-7)] {
            assert_eq!(floor_ivec3(p), IVec3::new(p.x.floor() as i32, p.y.floor() as i32, p.z.floor() as i32));
        }
    }

    #[test]
    fn straddled_axes_name_each_corners_block() {
        // Every lower corner of a 3-block span, negative coordinates included.
        for x in -9..9 {
            for y in [-1, 0, 6, 7, 8] {
                for z in [-8, -1, 3, 7, 15] {
                    let i = IVec3::new(x, y, z);
                    let mask = straddled_axes(i);
                    for n in 0..8 {
                        let corner = i + corner_offset(n);
                        assert_eq!(
                            corner >> BLOCK_SHIFT,
                            (i >> BLOCK_SHIFT) + corner_offset(n & mask),
                            "{i} corner {n}"
                        );
                    }
                }
            }
        }
        assert_eq!(straddled_axes(IVec3::new(7, 7, 7)), 7);
        assert_eq!(straddled_axes(IVec3::new(6, -1, 0)), 2);
    }
}
