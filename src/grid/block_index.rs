//! [`BlockIndex`]: block coordinate → entry for [`SparseGrid`](super::SparseGrid). Compact data
//! (a simulation domain) gets one flat table over its blocks' bounds — a single look-up in the
//! hot loops, as fast as a dense array can be; data spread far apart (a stray voxel, huge
//! tiles) gets the two-level [`SparseIndex`], whose memory follows the data. The choice is made
//! once, when the grid is built.

use glam::IVec3;

use super::sparse_index::{Lookup, SparseIndex, SparseIndexBuilder};

/// A flat table may hold at most this many entries (64 MiB)…
const FLAT_MAX_CELLS: usize = 1 << 24;
/// …and at most this many per word of the two-level index's regions (a flat table four times
/// the two-level index's own tables and lists), so memory follows the data either way.
const FLAT_CELLS_PER_WORD: usize = 4;

/// The flat table's fields sit in the struct itself and the two-level index behind one
/// pointer, so the flat look-up costs what a plain array does plus one predictable test.
#[derive(Debug, Clone)]
pub struct BlockIndex {
    min: IVec3,
    dims: IVec3,
    entries: Vec<u32>,
    default: u32,
    sparse: Option<Box<SparseIndex>>,
}

impl BlockIndex {
    /// An index with no entries.
    pub fn empty(default: u32) -> Self {
        BlockIndex { min: IVec3::ZERO, dims: IVec3::ZERO, entries: Vec::new(), default, sparse: None }
    }

    pub fn build(builder: SparseIndexBuilder, default: u32) -> Self {
        let limit = FLAT_MAX_CELLS.min(FLAT_CELLS_PER_WORD * builder.region_words().max(4096));
        match builder.into_flat(limit) {
            Ok((min, dims, entries)) => BlockIndex { min, dims, entries, default, sparse: None },
            Err(builder) => BlockIndex { sparse: Some(Box::new(builder.build())), ..Self::empty(default) },
        }
    }

    /// Where `key`'s entry comes from. A flat table reports keys outside its bounds as
    /// [`Lookup::Table`] of the default (empty, but with no promise about the keys around).
    #[inline(always)]
    pub fn lookup(&self, key: IVec3) -> Lookup {
        if let Some(index) = &self.sparse {
            return index.lookup(key);
        }
        Lookup::Table(self.flat(key))
    }

    #[inline(always)]
    fn flat(&self, key: IVec3) -> u32 {
        let r = key - self.min;
        let d = self.dims;
        // One unsigned comparison per axis rejects both r < 0 and r ≥ dims.
        if r.x as u32 >= d.x as u32 || r.y as u32 >= d.y as u32 || r.z as u32 >= d.z as u32 {
            return self.default;
        }
        self.entries[((r.x * d.y + r.y) * d.z + r.z) as usize]
    }

    /// The entry of `key`.
    #[inline(always)]
    pub fn get(&self, key: IVec3) -> u32 {
        match &self.sparse {
            Some(index) => index.get(key),
            None => self.flat(key),
        }
    }

    /// See [`SparseIndex::absent_cell`]; only meaningful for keys [`lookup`](Self::lookup)
    /// reports [`Lookup::Absent`].
    pub fn absent_cell(&self, key: IVec3) -> (IVec3, i32) {
        match &self.sparse {
            Some(index) => index.absent_cell(key),
            None => (key, 1),
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.entries.len() * 4 + self.sparse.as_ref().map_or(0, |s| s.memory_bytes())
    }

    pub fn is_flat(&self) -> bool {
        self.sparse.is_none()
    }
}
