//! [`SparseIndex`]: a map from integer 3-D keys (block or brick coordinates) to `u32` entries
//! whose memory follows the keys that are set, not their bounding box. Two levels: keys are
//! grouped in regions of 16³; a region is a 16³ table of entries, a short sorted *list* of the
//! few keys set in it (the rest the default: a stray block and its neighbours cost a few hundred
//! bytes, not a 16 KiB table), or *uniform* (one entry for all its keys, so a huge constant
//! tile costs one word per region). The top level over the
//! regions is a dense array when the regions' bounding box is small (the common case of a
//! simulation domain: one look-up more than a flat table) and a hash map otherwise (a stray
//! voxel far from the rest). Built once, then read-only and `Sync`.

use glam::IVec3;
use rustc_hash::FxHashMap;

/// log2 of the region edge in keys.
pub const REGION_SHIFT: i32 = 4;
/// Region edge in keys.
pub const REGION_DIM: i32 = 1 << REGION_SHIFT;
const REGION_KEYS: usize = 1 << (3 * REGION_SHIFT);

/// Top-level entry: no region.
const ABSENT: u32 = u32::MAX;
/// Top-level flag: the region is uniform; the low bits index `uniform`.
const UNIFORM: u32 = 1 << 31;
/// Top-level flag: the region is a list of its set keys; the low bits index `lists`.
const LIST: u32 = 1 << 30;
/// A region's list holds at most this many keys (512 bytes); one more makes it a table.
const LIST_MAX: usize = 64;
/// The dense top level is used while it has at most this many cells (4 MiB).
const DENSE_TOP_LIMIT: usize = 1 << 20;

/// Where a key's entry comes from (see [`SparseIndex::lookup`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lookup {
    /// No region holds the key: the entry is the default, and so is every key of its region.
    Absent,
    /// The key's region is uniform with this entry.
    Uniform(u32),
    /// The key's own entry in a region table.
    Table(u32),
}

impl Lookup {
    #[inline]
    pub fn entry(self, default: u32) -> u32 {
        match self {
            Lookup::Absent => default,
            Lookup::Uniform(e) | Lookup::Table(e) => e,
        }
    }
}

#[derive(Debug, Clone)]
enum Top {
    Dense { min: IVec3, dims: IVec3, cells: Vec<u32> },
    Hashed(FxHashMap<IVec3, u32>),
}

/// log2 of the growth of each level of the absent-cell pyramid (cells of 32³ of the level below).
const PYRAMID_SHIFT: i32 = 5;
/// At most this many pyramid levels (cells up to 16·32⁴ keys).
const PYRAMID_LEVELS: usize = 4;

/// A sparse key → `u32` map; keys never set read as `default`.
#[derive(Debug, Clone)]
pub struct SparseIndex {
    default: u32,
    top: Top,
    tables: Vec<Box<[u32]>>,
    uniform: Vec<u32>,
    /// (local key, entry) of the listed regions, sorted by local key.
    lists: Vec<Box<[(u16, u32)]>>,
    /// Level k holds the cells of 16·32^k keys that contain a region, so that a long run of
    /// absent regions (keys far apart) is crossed in a few jumps.
    pyramid: Vec<rustc_hash::FxHashSet<IVec3>>,
}

/// Collects the entries of a [`SparseIndex`] before its top level is laid out.
#[derive(Debug, Clone)]
pub struct SparseIndexBuilder {
    default: u32,
    regions: FxHashMap<IVec3, u32>,
    tables: Vec<Box<[u32]>>,
    uniform: Vec<u32>,
    /// (local key, entry) of the listed regions, in the order set.
    lists: Vec<Vec<(u16, u32)>>,
}

#[inline]
fn local(key: IVec3) -> usize {
    let l = key & IVec3::splat(REGION_DIM - 1);
    ((l.x << (2 * REGION_SHIFT)) | (l.y << REGION_SHIFT) | l.z) as usize
}

impl SparseIndexBuilder {
    pub fn new(default: u32) -> Self {
        SparseIndexBuilder {
            default,
            regions: FxHashMap::default(),
            tables: Vec::new(),
            uniform: Vec::new(),
            lists: Vec::new(),
        }
    }

    /// The current entry of `key`.
    pub fn get(&self, key: IVec3) -> u32 {
        match self.regions.get(&(key >> REGION_SHIFT)) {
            None => self.default,
            Some(&e) if e & UNIFORM != 0 => self.uniform[(e & !UNIFORM) as usize],
            Some(&e) if e & LIST != 0 => {
                let l = local(key) as u16;
                self.lists[(e & !LIST) as usize].iter().find(|k| k.0 == l).map_or(self.default, |k| k.1)
            }
            Some(&e) => self.tables[e as usize][local(key)],
        }
    }

    /// Turns listed region `region` (top entry `e`) into a table; returns the table's index.
    fn list_to_table(&mut self, region: IVec3, e: u32) -> usize {
        let list = std::mem::take(&mut self.lists[(e & !LIST) as usize]);
        let mut table = vec![self.default; REGION_KEYS].into_boxed_slice();
        for (l, v) in list {
            table[l as usize] = v;
        }
        self.tables.push(table);
        let t = self.tables.len() - 1;
        self.regions.insert(region, t as u32);
        t
    }

    /// Is `region` (a key >> [`REGION_SHIFT`]) stored, as a table or uniform?
    pub fn has_region(&self, region: IVec3) -> bool {
        self.regions.contains_key(&region)
    }

    /// The uniform entry of `region`, if it is uniform.
    pub fn uniform_entry(&self, region: IVec3) -> Option<u32> {
        match self.regions.get(&region) {
            Some(&e) if e & UNIFORM != 0 => Some(self.uniform[(e & !UNIFORM) as usize]),
            _ => None,
        }
    }

    /// Sets one key: an absent region becomes a list, a list of more than [`LIST_MAX`] keys or
    /// a uniform region a table.
    pub fn set(&mut self, key: IVec3, entry: u32) {
        let region = key >> REGION_SHIFT;
        let t = match self.regions.get(&region).copied() {
            None => {
                self.lists.push(vec![(local(key) as u16, entry)]);
                self.regions.insert(region, LIST | (self.lists.len() - 1) as u32);
                return;
            }
            Some(e) if e & LIST != 0 && e & UNIFORM == 0 => {
                let l = local(key) as u16;
                let list = &mut self.lists[(e & !LIST) as usize];
                let len = list.len();
                match list.iter_mut().find(|k| k.0 == l) {
                    Some(k) => k.1 = entry,
                    None if len < LIST_MAX => list.push((l, entry)),
                    None => {
                        let t = self.list_to_table(region, e);
                        self.tables[t][l as usize] = entry;
                    }
                }
                return;
            }
            Some(e) if e & UNIFORM == 0 => e as usize,
            other => {
                let fill = match other {
                    None => self.default,
                    Some(e) => self.uniform[(e & !UNIFORM) as usize],
                };
                self.tables.push(vec![fill; REGION_KEYS].into_boxed_slice());
                let t = self.tables.len() - 1;
                self.regions.insert(region, t as u32);
                t
            }
        };
        self.tables[t][local(key)] = entry;
    }

    /// Updates one key in place with `f(old)`; an absent region is created only when the new
    /// entry differs from the default, and a uniform region only when it differs from its entry.
    pub fn update(&mut self, key: IVec3, f: impl FnOnce(u32) -> u32) {
        let old = self.get(key);
        let new = f(old);
        if new != old {
            self.set(key, new);
        }
    }

    /// Makes a whole region uniform with `entry` (replacing whatever it held).
    pub fn set_region(&mut self, region: IVec3, entry: u32) {
        self.uniform.push(entry);
        self.regions.insert(region, UNIFORM | (self.uniform.len() - 1) as u32);
    }

    /// Applies `f` to every entry of `region` (uniform regions stay uniform); absent regions
    /// are left alone.
    pub fn update_region(&mut self, region: IVec3, f: impl Fn(u32) -> u32) {
        match self.regions.get(&region).copied() {
            None => {}
            Some(e) if e & UNIFORM != 0 => {
                let u = &mut self.uniform[(e & !UNIFORM) as usize];
                *u = f(*u);
            }
            Some(e) if e & LIST != 0 => {
                let t = self.list_to_table(region, e);
                self.tables[t].iter_mut().for_each(|x| *x = f(*x));
            }
            Some(e) => self.tables[e as usize].iter_mut().for_each(|x| *x = f(*x)),
        }
    }

    /// The entries as one flat table over the regions' bounds (first key, dimensions in keys,
    /// entries x-major), if that table has at most `max_cells` entries; otherwise `self` back.
    pub fn into_flat(self, max_cells: usize) -> Result<(IVec3, IVec3, Vec<u32>), Self> {
        let (lo, hi) = self.regions.keys().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), &r| (lo.min(r), hi.max(r)));
        if self.regions.is_empty() {
            return Ok((IVec3::ZERO, IVec3::ZERO, Vec::new()));
        }
        let dims = (hi - lo + IVec3::ONE).as_i64vec3() * REGION_DIM as i64;
        let cells = dims.x * dims.y * dims.z;
        if cells > max_cells as i64 {
            return Err(self);
        }
        let (min, dims) = (lo * REGION_DIM, dims.as_ivec3());
        let mut entries = vec![self.default; cells as usize];
        let key = |r: IVec3, l: usize| {
            let d = r * REGION_DIM + IVec3::new((l >> 8) as i32, ((l >> 4) & 15) as i32, (l & 15) as i32) - min;
            ((d.x * dims.y + d.y) * dims.z + d.z) as usize
        };
        for (&r, &e) in &self.regions {
            if e & LIST != 0 && e & UNIFORM == 0 {
                // The rest of the region is the default already.
                for &(l, v) in &self.lists[(e & !LIST) as usize] {
                    entries[key(r, l as usize)] = v;
                }
                continue;
            }
            for l in 0..REGION_KEYS {
                let v =
                    if e & UNIFORM != 0 { self.uniform[(e & !UNIFORM) as usize] } else { self.tables[e as usize][l] };
                entries[key(r, l)] = v;
            }
        }
        Ok((min, dims, entries))
    }

    /// Words the two-level index's regions hold: 4096 per table or uniform region (what a
    /// table would), two per listed key.
    pub fn region_words(&self) -> usize {
        self.regions
            .values()
            .map(|&e| {
                if e & LIST != 0 && e & UNIFORM == 0 {
                    2 * self.lists[(e & !LIST) as usize].len()
                } else {
                    REGION_KEYS
                }
            })
            .sum()
    }

    /// Number of regions holding entries (tables or uniform).
    pub fn region_count(&self) -> usize {
        self.regions.len()
    }

    /// Lays out the top level: dense over the regions' bounds when small, hashed otherwise.
    pub fn build(self) -> SparseIndex {
        let (lo, hi) = self.regions.keys().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), &r| (lo.min(r), hi.max(r)));
        let dims = if self.regions.is_empty() { IVec3::ZERO } else { hi - lo + IVec3::ONE };
        let cells = dims.as_i64vec3();
        let cells = (cells.x * cells.y * cells.z) as u64;
        let mut pyramid: Vec<rustc_hash::FxHashSet<IVec3>> = Vec::new();
        let mut below: Vec<IVec3> = self.regions.keys().copied().collect();
        while below.len() > 1 && pyramid.len() < PYRAMID_LEVELS {
            let level: rustc_hash::FxHashSet<IVec3> = below.iter().map(|&c| c >> PYRAMID_SHIFT).collect();
            below = level.iter().copied().collect();
            pyramid.push(level);
        }
        let top = if cells as usize <= DENSE_TOP_LIMIT.max(self.regions.len() * 8) && cells < u32::MAX as u64 {
            let mut dense = vec![ABSENT; cells as usize];
            for (&r, &e) in &self.regions {
                let d = r - lo;
                dense[((d.x * dims.y + d.y) * dims.z + d.z) as usize] = e;
            }
            Top::Dense { min: lo, dims, cells: dense }
        } else {
            Top::Hashed(self.regions)
        };
        let lists = self
            .lists
            .into_iter()
            .map(|mut l| {
                l.sort_unstable_by_key(|k| k.0);
                l.into_boxed_slice()
            })
            .collect();
        SparseIndex { default: self.default, top, tables: self.tables, uniform: self.uniform, lists, pyramid }
    }
}

impl SparseIndex {
    /// An index with no keys set.
    pub fn empty(default: u32) -> Self {
        SparseIndexBuilder::new(default).build()
    }

    #[inline(always)]
    fn top_entry(&self, region: IVec3) -> u32 {
        match &self.top {
            Top::Dense { min, dims, cells } => {
                let r = region - *min;
                // One unsigned comparison per axis rejects both r < 0 and r ≥ dims.
                if r.x as u32 >= dims.x as u32 || r.y as u32 >= dims.y as u32 || r.z as u32 >= dims.z as u32 {
                    return ABSENT;
                }
                cells[((r.x * dims.y + r.y) * dims.z + r.z) as usize]
            }
            Top::Hashed(map) => Self::hashed_entry(map, region),
        }
    }

    /// The hashed top level, out of line so that the dense path inlines into the hot loops.
    #[inline(never)]
    fn hashed_entry(map: &FxHashMap<IVec3, u32>, region: IVec3) -> u32 {
        map.get(&region).copied().unwrap_or(ABSENT)
    }

    /// Where `key`'s entry comes from, and the entry.
    #[inline(always)]
    pub fn lookup(&self, key: IVec3) -> Lookup {
        let e = self.top_entry(key >> REGION_SHIFT);
        if e == ABSENT {
            Lookup::Absent
        } else if e & (UNIFORM | LIST) == 0 {
            Lookup::Table(self.tables[e as usize][local(key)])
        } else if e & UNIFORM != 0 {
            Lookup::Uniform(self.uniform[(e & !UNIFORM) as usize])
        } else {
            Lookup::Table(self.listed_entry(e, key))
        }
    }

    /// The entry of `key` in its listed region (top entry `e`), out of line: listed regions
    /// hold stray data, not the hot loops' smoke.
    #[inline(never)]
    fn listed_entry(&self, e: u32, key: IVec3) -> u32 {
        let list = &self.lists[(e & !LIST) as usize];
        let l = local(key) as u16;
        list.binary_search_by_key(&l, |k| k.0).map_or(self.default, |i| list[i].1)
    }

    /// For a key whose region is absent: the largest cell around it that holds no region — its
    /// first key and edge (in keys): the region itself or a cell of 16·32^k keys.
    #[inline]
    pub fn absent_cell(&self, key: IVec3) -> (IVec3, i32) {
        let region = key >> REGION_SHIFT;
        let mut shift = REGION_SHIFT;
        let mut cell = region;
        for level in &self.pyramid {
            let up = cell >> PYRAMID_SHIFT;
            if level.contains(&up) {
                break;
            }
            cell = up;
            shift += PYRAMID_SHIFT;
        }
        (cell << shift, 1 << shift)
    }

    /// The entry of `key` (the default where none is set).
    #[inline(always)]
    pub fn get(&self, key: IVec3) -> u32 {
        self.lookup(key).entry(self.default)
    }

    /// Bytes held: the top level, 16 KiB per region table and 8 bytes per listed key.
    pub fn memory_bytes(&self) -> usize {
        let top = match &self.top {
            Top::Dense { cells, .. } => cells.len() * 4,
            Top::Hashed(map) => map.capacity() * 16,
        };
        let pyramid: usize = self.pyramid.iter().map(|l| l.capacity() * 16).sum();
        let lists: usize = self.lists.iter().map(|l| l.len() * 8 + 16).sum();
        top + self.tables.iter().map(|t| t.len() * 4).sum::<usize>() + self.uniform.len() * 4 + lists + pyramid
    }

    /// Is the top level hashed (the regions' bounding box was too large for a dense array)?
    pub fn is_hashed(&self) -> bool {
        matches!(self.top, Top::Hashed(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_far_apart_cost_two_regions() {
        let mut b = SparseIndexBuilder::new(7);
        b.set(IVec3::new(-3, 5, 1), 1);
        b.set(IVec3::splat(1_000_000), 2);
        let idx = b.build();
        assert!(idx.is_hashed());
        assert_eq!(idx.get(IVec3::new(-3, 5, 1)), 1);
        assert_eq!(idx.get(IVec3::splat(1_000_000)), 2);
        assert_eq!(idx.get(IVec3::splat(1_000_001)), 7);
        assert_eq!(idx.lookup(IVec3::splat(500_000)), Lookup::Absent);
        // Far from both keys the absent cell is large; it never contains a set key.
        let (o, e) = idx.absent_cell(IVec3::splat(500_000));
        assert!(e >= 16 * 32 * 32, "{e}");
        for k in [IVec3::new(-3, 5, 1), IVec3::splat(1_000_000)] {
            assert!(!((k - o).cmpge(IVec3::ZERO).all() && (k - o).cmplt(IVec3::splat(e)).all()), "{o} {e}");
        }
        assert_eq!(idx.absent_cell(IVec3::new(-3, 5, 40)).1, 16, "beside a region: the region alone");
        assert!(idx.memory_bytes() < 64 * 1024, "{}", idx.memory_bytes());
    }

    #[test]
    fn a_few_keys_in_a_region_are_listed_and_many_make_a_table() {
        // Stray blocks far apart, each with its 26 neighbours set: listed, a few hundred bytes each.
        let mut b = SparseIndexBuilder::new(0);
        for s in 0..100 {
            let c = IVec3::splat(5 + 1000 * s);
            for n in 0..27 {
                let d = IVec3::new(n / 9 - 1, n / 3 % 3 - 1, n % 3 - 1);
                b.update(c + d, |e| e | 2);
            }
            b.set(c, 9);
        }
        // One region set key by key past the list's length, then as a whole.
        for k in 0..(LIST_MAX as i32 + 10) {
            b.set(IVec3::new(-16, -16, -16) + IVec3::new(k % 16, k / 16, 0), k as u32 + 1);
        }
        b.set(IVec3::new(-40, 0, 0), 4);
        b.update_region(IVec3::new(-40, 0, 0) >> REGION_SHIFT, |e| e | 1);
        let idx = b.build();
        for s in 0..100 {
            let c = IVec3::splat(5 + 1000 * s);
            assert_eq!(idx.get(c), 9);
            assert_eq!(idx.get(c + IVec3::X), 2);
            assert_eq!(idx.get(c + IVec3::new(2, 0, 0)), 0);
            assert_eq!(idx.lookup(c + IVec3::new(2, 0, 0)), Lookup::Table(0));
        }
        for k in 0..(LIST_MAX as i32 + 10) {
            assert_eq!(idx.get(IVec3::new(-16, -16, -16) + IVec3::new(k % 16, k / 16, 0)), k as u32 + 1);
        }
        assert_eq!(idx.get(IVec3::new(-16, -16, -15)), 0);
        assert_eq!((idx.get(IVec3::new(-40, 0, 0)), idx.get(IVec3::new(-41, 0, 0))), (5, 1));
        assert!(idx.memory_bytes() < 100 * 1024 + 2 * REGION_KEYS * 4, "{}", idx.memory_bytes());
    }

    #[test]
    fn uniform_regions_and_dense_top() {
        let mut b = SparseIndexBuilder::new(0);
        for x in 0..4 {
            b.set_region(IVec3::new(x, 0, 0), 9);
        }
        b.set(IVec3::new(17, 3, 3), 5); // region (1, 0, 0): becomes a table filled with 9
        b.update(IVec3::new(100, 100, 100), |e| e); // unchanged: creates nothing
        assert!(!b.has_region(IVec3::splat(100) >> REGION_SHIFT));
        let idx = b.build();
        assert!(!idx.is_hashed());
        assert_eq!(idx.get(IVec3::new(17, 3, 3)), 5);
        assert_eq!(idx.lookup(IVec3::new(18, 3, 3)), Lookup::Table(9));
        assert_eq!(idx.lookup(IVec3::new(40, 15, 0)), Lookup::Uniform(9));
        assert_eq!(idx.get(IVec3::new(64, 0, 0)), 0);
        assert_eq!(idx.get(IVec3::new(-1, 0, 0)), 0);
    }
}
