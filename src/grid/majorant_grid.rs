//! [`MajorantGrid`]: an upper bound σ̄ of a coefficient per 8³ block, from the block maxima of
//! sparse grids, and the walk of a ray through those blocks — what delta and ratio tracking
//! need (a majorant per segment, exact tracking within it). Knows nothing of what the bounds
//! are used for.
//!
//! Block `c` of the majorant lattice is the index-space cell [8c − ½, 8c + 7½)³, the cell a
//! point's block look-up `⌊p + ½⌋ >> 3` names. A trilinear sample at `p` reads voxels ⌊p⌋ and
//! ⌊p⌋ + 1, so a source block `b` (voxels 8b … 8b + 7) can make samples non-zero only in the
//! open box (8b − 1, 8b + 8)³; its bound is given to every cell that box overlaps (in the same
//! index space: `b` and its 26 neighbours). The bound of a cell therefore also holds half a
//! voxel beyond it, so a walk may pick a segment's cell a little past its start.

use glam::{IVec3, Vec3};
use rustc_hash::FxHashMap;

use super::block_index::BlockIndex;
use super::index_math::{box_corners, box_exit, floor_ivec3, BLOCK_DIM, BLOCK_SHIFT};
use super::sparse_grid::SparseGrid;
use super::sparse_index::{Lookup, SparseIndexBuilder};
use super::transform::{GridTransform, IndexPoint};

/// No bound stored: σ̄ = 0.
const NONE: u32 = u32::MAX;

/// Where one source grid's bound comes from: σ̄ ≥ `scale` × the grid's value, and ≥ `floor`
/// wherever the grid is non-zero (a tracking density where something must be sampled, such as
/// emission in smoke-free fire).
#[derive(Debug, Clone, Copy)]
pub struct MajorantSource<'a> {
    pub grid: &'a SparseGrid,
    pub scale: f32,
    pub floor: f32,
}

/// Per-block bounds on one grid's index space; immutable and `Sync`.
#[derive(Debug, Clone)]
pub struct MajorantGrid {
    transform: GridTransform,
    index: BlockIndex,
    bounds: Vec<f32>,
    /// Index-space box of the cells with a bound (empty when lo > hi).
    lo: Vec3,
    hi: Vec3,
}

impl MajorantGrid {
    /// Bounds on the index space of `transform` from `sources` (each in its own index space).
    pub fn build(transform: GridTransform, sources: &[MajorantSource<'_>]) -> Self {
        Self::build_dilated(transform, sources, 0.0)
    }

    /// [`build`](Self::build) with every block's bound spread `reach` world units further in
    /// every direction: the bound then holds for samples read up to `reach` away from the
    /// point looked up (a march that reads the medium at displaced points: motion blur).
    pub fn build_dilated(transform: GridTransform, sources: &[MajorantSource<'_>], reach: f32) -> Self {
        let mut cells: FxHashMap<IVec3, f32> = FxHashMap::default();
        for s in sources {
            let same = s.grid.transform() == &transform;
            s.grid.for_each_block(|origin, block| {
                let max = (0..super::BLOCK_VOXELS).map(|i| block.value(i)).fold(f32::NEG_INFINITY, f32::max);
                if !(max > 0.0) {
                    return;
                }
                let bound = (s.scale * max).max(s.floor);
                let (lo, hi) = if same && reach == 0.0 {
                    let b = origin >> BLOCK_SHIFT;
                    (b - IVec3::ONE, b + IVec3::ONE)
                } else {
                    reach_in(&transform, s.grid.transform(), origin, reach)
                };
                for x in lo.x..=hi.x {
                    for y in lo.y..=hi.y {
                        for z in lo.z..=hi.z {
                            let e = cells.entry(IVec3::new(x, y, z)).or_insert(0.0);
                            *e = e.max(bound);
                        }
                    }
                }
            });
        }
        let mut keys: Vec<(IVec3, f32)> = cells.into_iter().collect();
        keys.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
        let mut builder = SparseIndexBuilder::new(NONE);
        let mut bounds = Vec::with_capacity(keys.len());
        let (mut lo, mut hi) = (IVec3::MAX, IVec3::MIN);
        for (k, v) in keys {
            builder.set(k, bounds.len() as u32);
            bounds.push(v);
            lo = lo.min(k);
            hi = hi.max(k);
        }
        let d = BLOCK_DIM as f32;
        let (lo, hi) = if bounds.is_empty() {
            (Vec3::ONE, Vec3::ZERO)
        } else {
            (lo.as_vec3() * d - 0.5, (hi + IVec3::ONE).as_vec3() * d - 0.5)
        };
        MajorantGrid { transform, index: BlockIndex::build(builder, NONE), bounds, lo, hi }
    }

    pub fn transform(&self) -> &GridTransform {
        &self.transform
    }

    /// σ̄ of cell `block` (0 where nothing is bounded).
    #[inline]
    pub fn majorant(&self, block: IVec3) -> f32 {
        match self.index.get(block) {
            NONE => 0.0,
            i => self.bounds[i as usize],
        }
    }

    /// Whether world point `x` lies in a cell without a bound, and if so the distance along the
    /// unit world direction `d` to that cell's exit (an absent region's, or the block's);
    /// `None` in a bounded cell, with the distance to its exit less a hundredth of a voxel.
    #[inline]
    pub fn empty_run(&self, x: Vec3, d: Vec3) -> Result<f32, f32> {
        let p = self.transform.index_from_world(x).0;
        let d = self.transform.index_direction(d);
        let block = floor_ivec3(p + Vec3::splat(0.5)) >> BLOCK_SHIFT;
        match self.index.lookup(block) {
            Lookup::Absent => {
                let (first, edge) = self.index.absent_cell(block);
                Ok(box_exit(p, d, first * BLOCK_DIM, edge * BLOCK_DIM))
            }
            Lookup::Uniform(e) | Lookup::Table(e) if e == NONE => Ok(box_exit(p, d, block * BLOCK_DIM, BLOCK_DIM)),
            _ => {
                let margin = 0.01 / d.abs().max_element().max(f32::MIN_POSITIVE);
                Err(box_exit(p, d, block * BLOCK_DIM, BLOCK_DIM) - margin)
            }
        }
    }

    /// The segments of the ray `o + t·d` (world; `d` of any length, `t` in its units) from
    /// `t = 0` to `t_max` through the cells with a bound, each with its σ̄: calls
    /// `f(t0, t1, σ̄)` in order along the ray, skipping cells without a bound, until `f`
    /// returns false.
    #[inline]
    pub fn walk(&self, o: Vec3, d: Vec3, t_max: f32, mut f: impl FnMut(f32, f32, f32) -> bool) {
        let (o, d) = (self.transform.index_from_world(o).0, self.transform.index_direction(d));
        let inv = d.recip();
        let a = (self.lo - o) * inv;
        let b = (self.hi - o) * inv;
        let mut t = a.min(b).max_element().max(0.0);
        let t_end = a.max(b).min_element().min(t_max);
        // The cell of a segment is looked up this far (index units) past its start: inside the
        // cell, where its bound holds (see the module docs).
        let nudge = 1e-3 / d.length().max(1e-30);
        while t < t_end {
            let p = o + d * (t + nudge);
            let block = floor_ivec3(p + Vec3::splat(0.5)) >> BLOCK_SHIFT;
            let (origin, edge, sigma) = match self.index.lookup(block) {
                Lookup::Absent => {
                    let (first, edge) = self.index.absent_cell(block);
                    (first * BLOCK_DIM, edge * BLOCK_DIM, 0.0)
                }
                Lookup::Uniform(e) | Lookup::Table(e) => {
                    (block * BLOCK_DIM, BLOCK_DIM, if e == NONE { 0.0 } else { self.bounds[e as usize] })
                }
            };
            let next = (t + nudge + box_exit(p, d, origin, edge)).min(t_end);
            if sigma > 0.0 && !f(t, next, sigma) {
                return;
            }
            t = next;
        }
    }
}

/// The cells of `target`'s index space that the non-zero reach (8b − 1, 8b + 8)³ of the source
/// block at voxel `origin` (in `source`'s index space), grown by `reach` world units, overlaps:
/// inclusive cell bounds.
fn reach_in(target: &GridTransform, source: &GridTransform, origin: IVec3, reach: f32) -> (IVec3, IVec3) {
    let (a, b) = (origin.as_vec3() - 1.0, origin.as_vec3() + BLOCK_DIM as f32);
    let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for corner in box_corners(a, b) {
        let p = target.index_from_world(source.world_from_index(IndexPoint(corner))).0;
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let grow = target.index_reach(reach);
    let (lo, hi) = (lo - grow, hi + grow);
    (floor_ivec3(lo + 0.5) >> BLOCK_SHIFT, floor_ivec3(hi + 0.5) >> BLOCK_SHIFT)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(t: GridTransform, voxels: &[(IVec3, f32)]) -> SparseGrid {
        let mut blocks: FxHashMap<IVec3, Vec<f32>> = FxHashMap::default();
        for &(v, x) in voxels {
            blocks.entry(v >> BLOCK_SHIFT).or_insert_with(|| vec![0.0; 512])[crate::grid::local_index(v)] = x;
        }
        SparseGrid::from_blocks("g", 0.0, t, blocks.into_iter().map(|(k, v)| (k << 3, v)).collect())
    }

    /// Every trilinear sample along random rays stays below the bound of the segment it falls in.
    #[test]
    fn bounds_hold_for_every_sample_along_rays() {
        let t = GridTransform::uniform(0.1);
        let mut voxels = Vec::new();
        for i in 0..20 {
            voxels.push((IVec3::new(i, 3 + i % 5, 7), 0.1 + i as f32 * 0.3));
        }
        voxels.push((IVec3::new(15, 15, 15), 9.0));
        let g = grid(t, &voxels);
        // A second grid on a shifted, coarser lattice raises a floor.
        let t2 = GridTransform::from_cols_array(
            &glam::DMat4::from_scale_rotation_translation(
                glam::DVec3::splat(0.2),
                glam::DQuat::IDENTITY,
                glam::DVec3::new(0.37, 0.0, 0.0),
            )
            .to_cols_array(),
        );
        let e = grid(t2, &[(IVec3::new(4, 4, 4), 1.0)]);
        let m = MajorantGrid::build(
            t,
            &[MajorantSource { grid: &g, scale: 2.0, floor: 0.0 }, MajorantSource { grid: &e, scale: 0.0, floor: 5.0 }],
        );
        let mut state = 12345u64;
        let mut rnd = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut checked = 0;
        for _ in 0..1000 {
            let o = Vec3::new(rnd(), rnd(), rnd()) * 2.0 - 0.2;
            let d = (Vec3::new(rnd(), rnd(), rnd()) - 0.5).normalize_or(Vec3::X);
            let mut last = 0.0f32;
            let mut covered = Vec::new();
            m.walk(o, d, 5.0, |t0, t1, sigma| {
                assert!(t0 >= last - 1e-6 && t1 > t0, "{t0} {t1} after {last}");
                last = t1;
                covered.push((t0, t1, sigma));
                true
            });
            for k in 0..400 {
                let s = k as f32 * 5.0 / 400.0;
                let p = o + d * s;
                let need = (2.0 * g.sample_world(p)).max(if e.sample_world(p) > 0.0 { 5.0 } else { 0.0 });
                if need <= 0.0 {
                    continue;
                }
                let seg = covered.iter().find(|(a, b, _)| s >= *a && s < *b);
                let (_, _, sigma) = seg.unwrap_or_else(|| panic!("sample {s} ({need}) lies in no segment"));
                assert!(*sigma >= need * (1.0 - 1e-6), "σ̄ {sigma} < {need} at {p}");
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        assert_eq!(m.majorant(IVec3::splat(100)), 0.0);
    }

    #[test]
    fn an_empty_grid_has_no_segments() {
        let t = GridTransform::uniform(1.0);
        let g = grid(t, &[]);
        let m = MajorantGrid::build(t, &[MajorantSource { grid: &g, scale: 1.0, floor: 1.0 }]);
        m.walk(Vec3::ZERO, Vec3::X, 100.0, |_, _, _| panic!("no segment expected"));
    }
}
