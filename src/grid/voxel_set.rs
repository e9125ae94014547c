//! [`VoxelSet`]: a set of voxels of one index box, one bit each, that many threads insert into
//! at once (the insertions commute, so the set does not depend on their order). Used to mark
//! the voxels a pass reads; knows nothing of what the voxels hold.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::IVec3;

pub struct VoxelSet {
    /// First voxel of the box and its voxels per axis.
    origin: IVec3,
    dim: IVec3,
    bits: Vec<AtomicU64>,
}

impl VoxelSet {
    /// An empty set that can hold the voxels `lo ..= hi` (inclusive, per axis); voxels outside
    /// are never members.
    pub fn new(lo: IVec3, hi: IVec3) -> Self {
        let dim = (hi - lo + IVec3::ONE).max(IVec3::ZERO);
        let n = dim.x as usize * dim.y as usize * dim.z as usize;
        VoxelSet { origin: lo, dim, bits: (0..n.div_ceil(64)).map(|_| AtomicU64::new(0)).collect() }
    }

    #[inline(always)]
    fn bit(&self, ijk: IVec3) -> Option<usize> {
        let l = ijk - self.origin;
        if l.cmplt(IVec3::ZERO).any() || l.cmpge(self.dim).any() {
            return None;
        }
        Some((l.x as usize * self.dim.y as usize + l.y as usize) * self.dim.z as usize + l.z as usize)
    }

    /// Adds `ijk` (ignored outside the box).
    #[inline]
    pub fn insert(&self, ijk: IVec3) {
        if let Some(b) = self.bit(ijk) {
            let word = &self.bits[b / 64];
            let m = 1u64 << (b % 64);
            // A load first: most insertions repeat a member, and a plain read does not take
            // the cache line away from the other threads.
            if word.load(Ordering::Relaxed) & m == 0 {
                word.fetch_or(m, Ordering::Relaxed);
            }
        }
    }

    #[inline]
    pub fn contains(&self, ijk: IVec3) -> bool {
        self.bit(ijk).is_some_and(|b| self.bits[b / 64].load(Ordering::Relaxed) & (1u64 << (b % 64)) != 0)
    }

    /// Members.
    pub fn len(&self) -> usize {
        self.bits.iter().map(|w| w.load(Ordering::Relaxed).count_ones() as usize).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn members_are_what_was_inserted_inside_the_box() {
        let s = VoxelSet::new(IVec3::new(-2, 0, 3), IVec3::new(5, 9, 4));
        s.insert(IVec3::new(-2, 0, 3));
        s.insert(IVec3::new(5, 9, 4));
        s.insert(IVec3::new(1, 2, 3));
        s.insert(IVec3::new(1, 2, 3));
        s.insert(IVec3::new(6, 0, 3)); // outside
        assert!(s.contains(IVec3::new(-2, 0, 3)) && s.contains(IVec3::new(5, 9, 4)) && s.contains(IVec3::new(1, 2, 3)));
        assert!(!s.contains(IVec3::new(1, 2, 4)) && !s.contains(IVec3::new(6, 0, 3)));
        assert_eq!(s.len(), 3);
    }

    #[test]
    fn concurrent_insertions_give_the_same_set() {
        let s = VoxelSet::new(IVec3::ZERO, IVec3::splat(15));
        (0..4096i32).into_par_iter().for_each(|k| {
            if k % 3 == 0 {
                s.insert(IVec3::new(k / 256, (k / 16) % 16, k % 16));
            }
        });
        assert_eq!(s.len(), 4096usize.div_ceil(3));
        assert!(s.contains(IVec3::new(0, 0, 3)) && !s.contains(IVec3::new(0, 0, 4)));
    }
}
