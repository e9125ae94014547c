//! [`DenseBrick`]: a dense copy of a box of a sparse grid, read once per block of receivers so
//! that the short marches of many receivers sample it without block look-ups (block-ordered
//! traversal). Samples are bit-identical to the grid's own trilinear interpolation.

use glam::{IVec3, Vec3};

use super::index_math::{floor_ivec3, trilinear};
use super::sparse_grid::SparseGrid;
use super::transform::IndexPoint;

pub struct DenseBrick<'g> {
    grid: &'g SparseGrid,
    /// Index of element 0 and the box's voxels per axis.
    origin: IVec3,
    dim: IVec3,
    values: Vec<f32>,
}

impl<'g> DenseBrick<'g> {
    /// Copies the voxels `origin .. origin + dim` (per axis) of `grid`.
    pub fn new(grid: &'g SparseGrid, origin: IVec3, dim: IVec3) -> Self {
        let mut values = vec![0.0; (dim.x * dim.y * dim.z).max(0) as usize];
        if !values.is_empty() {
            grid.gather_box(origin, dim, &mut values);
        }
        DenseBrick { grid, origin, dim, values }
    }

    /// The brick holding every trilinear corner of `grid` at world points in [`lo`, `hi`], or
    /// `None` when it would hold more than `max_voxels` values.
    pub fn covering(grid: &'g SparseGrid, lo: Vec3, hi: Vec3, max_voxels: usize) -> Option<Self> {
        let t = grid.transform();
        let (mut a, mut b) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for n in 0..8 {
            let c = Vec3::new(
                if n & 4 != 0 { hi.x } else { lo.x },
                if n & 2 != 0 { hi.y } else { lo.y },
                if n & 1 != 0 { hi.z } else { lo.z },
            );
            let p = t.index_from_world(c).0;
            a = a.min(p);
            b = b.max(p);
        }
        // In f64 first: a box beyond the index range (a coarse level's reach on a cache whose
        // voxels lie 10⁶ apart) gets no brick instead of overflowing i32.
        let (lo_i, hi_i) = ((a.as_dvec3().floor() - 1.0), (b.as_dvec3().ceil() + 1.0));
        let extent = hi_i - lo_i + 1.0;
        let n = extent.x * extent.y * extent.z;
        let in_range = lo_i.min_element() >= i32::MIN as f64 / 2.0 && hi_i.max_element() <= i32::MAX as f64 / 2.0;
        if !(in_range && extent.min_element() > 0.0 && n <= max_voxels as f64) {
            return None;
        }
        let origin = lo_i.as_ivec3();
        Some(Self::new(grid, origin, extent.as_ivec3()))
    }

    pub fn grid(&self) -> &'g SparseGrid {
        self.grid
    }

    /// Trilinear interpolation in the grid's index space, as [`SparseGrid::sample_index`]
    /// (the grid itself answers outside the box).
    /// Inlined into the shadow marches (the exact twin's hot loop); outside the box it calls
    /// the grid's own sampler, kept out of line.
    #[inline(always)]
    pub fn sample_index(&self, p: IndexPoint) -> f32 {
        let i = floor_ivec3(p.0);
        let l = i - self.origin;
        if l.min_element() < 0 || (l - self.dim + IVec3::ONE).max_element() >= 0 {
            return self.outside(p);
        }
        let f = p.0 - i.as_vec3();
        let (d, dd) = (self.dim.z as usize, (self.dim.y * self.dim.z) as usize);
        let base = l.x as usize * dd + l.y as usize * d + l.z as usize;
        let mut c = [0.0f32; 8];
        for (n, cn) in c.iter_mut().enumerate() {
            let (dx, dy, dz) = (n >> 2, (n >> 1) & 1, n & 1);
            *cn = self.values[base + dx * dd + dy * d + dz];
        }
        trilinear(&c, f)
    }

    /// The grid's own sample, for a point whose corners leave the box.
    #[cold]
    #[inline(never)]
    fn outside(&self, p: IndexPoint) -> f32 {
        self.grid.sample_index(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridTransform;

    #[test]
    fn samples_are_the_grids_own_inside_and_outside_the_box() {
        let blocks: Vec<(IVec3, Vec<f32>)> = (0..8)
            .map(|b| {
                let o = IVec3::new(b & 1, (b >> 1) & 1, b >> 2) * 8;
                (o, (0..512).map(|i| ((i * 37 + b * 11) % 101) as f32 * 0.01).collect())
            })
            .collect();
        let g = SparseGrid::from_blocks("d", 0.0, GridTransform::uniform(0.1), blocks);
        let brick = DenseBrick::new(&g, IVec3::new(2, 3, 1), IVec3::new(10, 7, 12));
        for n in 0..2000 {
            let p = Vec3::new((n as f32 * 0.37).sin(), (n as f32 * 0.11).cos(), (n as f32 * 0.05).sin()) * 9.0
                + Vec3::splat(7.0);
            let p = IndexPoint(p);
            assert_eq!(brick.sample_index(p).to_bits(), g.sample_index(p).to_bits(), "{:?}", p.0);
        }
        let around = DenseBrick::covering(&g, Vec3::splat(0.3), Vec3::splat(0.9), 1000).unwrap();
        assert_eq!((around.origin, around.dim), (IVec3::splat(2), IVec3::splat(9)));
        assert!(DenseBrick::covering(&g, Vec3::splat(0.3), Vec3::splat(0.9), 100).is_none());
    }
}
