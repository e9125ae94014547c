//! [`LightHierarchy`]: levels ℓ = 0…ℓmax of lights (lgh.md §2, Eq. 1) and the blended query
//! (§3, Eq. 2–4).
//!
//! Level ℓ ≥ 1 is a grid of vertices with spacing h_ℓ = 2^ℓ·h0 on a fixed world frame (vertex
//! k at `origin + k·h_ℓ`). Eq. 1 splats every level-0 light to the 8 vertices of its cell with
//! trilinear weights; a vertex carries Σ w·I (its intensity), Σ w·Y·p and Σ w·Y (its
//! luminance-weighted position). Because the trilinear hat of width 2h is exactly
//! ½·hat_h(x+h) + hat_h(x) + ½·hat_h(x−h), the sums of level ℓ+1 are the [½, 1, ½]-filtered
//! sums of level ℓ: each level is built from the one below at the cost of its vertices rather
//! than of all lights, with the same result as splatting level 0 directly (tested against
//! the direct splat).

use std::time::Instant;

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use super::blend;
use super::dim_light_merge::merge_dim_lights;
use super::fire_extent::{fire_extent, has_gap, FIRE_GAP_VOXELS, FIRE_STRAY_SHARE};
use super::light_level::LightLevel;
use crate::grid::{corner_offset, floor_ivec3};
use crate::lights::{ball_falloff, ball_radius, PointLight};

/// The highest hierarchy level: spacings h_ℓ = 2^ℓ·h0 stay exact in `u64` and in f32 range,
/// and 2^30 voxels span any cache. Scene files may not ask for more.
pub const MAX_TOP_LEVEL: usize = 30;

/// How the hierarchy is laid out (fixed for a shot for temporal stability).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HierarchySettings {
    /// The top level ℓmax; `None` derives it from the lights' extent (the first level whose
    /// grid spans at most 2 cells over it). Fix it for a whole shot.
    pub top_level: Option<usize>,
    /// Origin of the vertex grids (world units, default 0): a fixed frame, not fitted per frame.
    pub origin: Vec3,
    /// Luminance weights of the working colour space (for vertex positions).
    pub luminance: Vec3,
    /// Lights of the `merge_levels` finest levels dimmer than this fraction of their level's
    /// brightest are merged per cell of the next level (see `merge_dim_lights`); 0 = off.
    pub merge_dim: f32,
    pub merge_levels: usize,
    /// Levels below this one are not kept (a query never visits a level below its first,
    /// `QueryParams::l_min`): level 1 is built only as the sums the levels above come from, its
    /// lights counted but neither kept nor indexed; from 2 up, this level is splatted directly
    /// from the level-0 lights (lgh.md §2) and the levels between it and level 0 are not built
    /// at all (their [`LevelStats`] count no lights and carry level 0's total). Default 0:
    /// every level is kept. The renderer sets it to the first level that lights the medium: on
    /// a fine simulation (first level 3) that is 15 M level-0 lights, 370 MB and a sort of
    /// them, not kept, and one splat onto the 1/512 as many vertices of level 3 instead of one
    /// onto level 1's and two coarsenings.
    pub stored_from: usize,
}

impl Default for HierarchySettings {
    fn default() -> Self {
        HierarchySettings {
            top_level: None,
            origin: Vec3::ZERO,
            luminance: Vec3::new(0.2126, 0.7152, 0.0722),
            merge_dim: 0.0,
            merge_levels: 0,
            stored_from: 0,
        }
    }
}

/// Query parameters: r_ℓ = α·h_ℓ; levels below `l_min` are not used and level `l_min` takes
/// the Eq. 3 blend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryParams {
    pub alpha: f32,
    pub l_min: usize,
}

impl Default for QueryParams {
    fn default() -> Self {
        QueryParams { alpha: 2.0, l_min: 0 }
    }
}

/// One light handed to a query callback.
#[derive(Debug, Clone, Copy)]
pub struct LightVisit<'a> {
    pub level: usize,
    /// Index of the light within its level.
    pub index: usize,
    pub light: &'a PointLight,
    /// Blend weight B_ℓ(d).
    pub weight: f32,
    /// Fluence per unit intensity (1/d², or the ball rule for the first used level).
    pub falloff: f32,
    pub distance: f32,
}

/// What a level turned into (for `pyrolight lights`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct LevelStats {
    pub level: usize,
    pub spacing: f32,
    pub lights: usize,
    pub total_intensity: [f64; 3],
    pub memory_bytes: usize,
    pub build_seconds: f64,
}

#[derive(Debug, Clone)]
pub struct LightHierarchy {
    h0: f32,
    levels: Vec<LightLevel>,
    stats: Vec<LevelStats>,
}

/// Σ w·I, Σ w·Y·p, Σ w·Y of one vertex.
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    i: DVec3,
    yp: DVec3,
    y: f64,
}

impl Acc {
    fn add_scaled(&mut self, o: &Acc, w: f64) {
        self.i += o.i * w;
        self.yp += o.yp * w;
        self.y += o.y * w;
    }
}

type VertexSums = Vec<(IVec3, Acc)>;

/// Lights per parallel chunk of the first splat (fixed, so sums do not depend on threads).
const CHUNK: usize = 1 << 14;

/// Trilinear weights of Eq. 1 for the cell of level spacing `h` containing `p`: the cell's
/// lowest vertex and the 8 weights in (dx, dy, dz) = bits of the index order.
#[inline]
pub fn eq1_weights(p: Vec3, origin: Vec3, h: f32) -> (IVec3, [f32; 8]) {
    let t = (p - origin) / h;
    // ⌊t⌋ without libm's floorf (the same values: |t| < 2³¹).
    let k = floor_ivec3(t).as_vec3();
    let f = t - k;
    let mut w = [0.0; 8];
    for (n, wn) in w.iter_mut().enumerate() {
        let wx = if n & 4 != 0 { f.x } else { 1.0 - f.x };
        let wy = if n & 2 != 0 { f.y } else { 1.0 - f.y };
        let wz = if n & 1 != 0 { f.z } else { 1.0 - f.z };
        *wn = wx * wy * wz;
    }
    (k.as_ivec3(), w)
}

fn sorted(map: FxHashMap<IVec3, Acc>) -> VertexSums {
    let mut v: VertexSums = map.into_iter().collect();
    v.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
    v
}

/// Eq. 1 splat of lights onto the vertices of spacing `h` (deterministic for any thread count).
/// Lights are first gathered per cell (one hash look-up per light, the cell keeping the sums of
/// its 8 corners), then cells are scattered to their vertices.
fn splat_lights(lights: &[PointLight], origin: Vec3, h: f32, lum: Vec3) -> VertexSums {
    sorted_partitions(splat_lights_unsorted(lights, origin, h, lum))
}

/// The vertex sums of a splat, split among [`PARTITIONS`] maps by [`partition`].
type PartitionedSums = Vec<FxHashMap<IVec3, Acc>>;

/// Vertex partitions of a splat's merge (fixed, so sums do not depend on threads). A vertex's
/// sums are added in the same order whichever partition holds it, so the partitions merge in
/// parallel, and a growing map copies one partition's table at a time, not the whole map's
/// (15 M lights: 150 MB less at the frame's peak).
const PARTITIONS: usize = 8;

/// The partition of vertex `k` (neighbouring vertices in different ones).
#[inline]
fn partition(k: IVec3) -> usize {
    (k.x.wrapping_add(k.y.wrapping_mul(3)).wrapping_add(k.z.wrapping_mul(5)) & (PARTITIONS as i32 - 1)) as usize
}

/// The partitions' vertex sums in key order, each map freed as it is drained.
fn sorted_partitions(parts: PartitionedSums) -> VertexSums {
    let mut v: VertexSums = Vec::with_capacity(parts.iter().map(|m| m.len()).sum());
    for m in parts {
        v.extend(m);
    }
    v.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
    v
}

/// [`splat_lights`] before its vertices are sorted (the caller may free the lights first).
fn splat_lights_unsorted(lights: &[PointLight], origin: Vec3, h: f32, lum: Vec3) -> PartitionedSums {
    let mut total: PartitionedSums = (0..PARTITIONS).map(|_| FxHashMap::default()).collect();
    // Chunks are gathered in parallel a batch at a time and merged in order: the same sums
    // as gathering them all first, with only a batch's cells (448 bytes each) alive at once
    // (15 M lights: ~0.9 GB of cells before).
    for batch in lights.chunks(CHUNK * CHUNKS_PER_BATCH) {
        let parts = splat_chunks(batch, origin, h, lum);
        // Each partition merges in chunk order, each chunk's cells in key order: a fixed
        // summation order per vertex.
        total.par_iter_mut().enumerate().for_each(|(p, map)| {
            for part in &parts {
                for (k, corners) in part {
                    for (n, a) in corners.iter().enumerate() {
                        let v = *k + corner_offset(n);
                        if partition(v) == p && (a.y != 0.0 || a.i != DVec3::ZERO) {
                            map.entry(v).or_default().add_scaled(a, 1.0);
                        }
                    }
                }
            }
        });
    }
    total
}

/// Chunks of a splat batch merged at once (fixed, so sums do not depend on threads).
const CHUNKS_PER_BATCH: usize = 16;

/// Each chunk of `lights` gathered per cell (the cell keeping the sums of its 8 corners), the
/// cells of a chunk in key order.
fn splat_chunks(lights: &[PointLight], origin: Vec3, h: f32, lum: Vec3) -> Vec<Vec<(IVec3, [Acc; 8])>> {
    lights
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut cells: FxHashMap<IVec3, [Acc; 8]> = FxHashMap::default();
            // Lights in block order fall in the same cell several at a time: the cell being
            // added to is held out of the map until a light falls elsewhere (one look-up per
            // run of lights, each cell's sums in the lights' order as before).
            let mut current: Option<(IVec3, [Acc; 8])> = None;
            for l in chunk {
                let (k, w) = eq1_weights(l.position, origin, h);
                let i = l.intensity.as_dvec3();
                let y = lum.dot(l.intensity) as f64;
                let one = Acc { i, yp: l.position.as_dvec3() * y, y };
                let cell = match &mut current {
                    Some((key, cell)) if *key == k => cell,
                    _ => {
                        if let Some((key, cell)) = current.take() {
                            cells.insert(key, cell);
                        }
                        &mut current.insert((k, cells.remove(&k).unwrap_or_default())).1
                    }
                };
                for (acc, &wn) in cell.iter_mut().zip(w.iter()) {
                    acc.add_scaled(&one, wn as f64);
                }
            }
            if let Some((key, cell)) = current {
                cells.insert(key, cell);
            }
            let mut v: Vec<_> = cells.into_iter().collect();
            v.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
            v
        })
        .collect()
}

/// Level ℓ+1 sums from level ℓ sums: the [½, 1, ½] refinement of the trilinear hat.
fn coarsen(fine: &VertexSums) -> VertexSums {
    let mut m: FxHashMap<IVec3, Acc> = FxHashMap::default();
    m.reserve(fine.len() / 4 + 8);
    for (k, a) in fine {
        let split = |c: i32| -> [(i32, f64); 2] {
            if c.rem_euclid(2) == 0 {
                [(c.div_euclid(2), 1.0), (0, 0.0)]
            } else {
                [(c.div_euclid(2), 0.5), (c.div_euclid(2) + 1, 0.5)]
            }
        };
        for (x, wx) in split(k.x) {
            for (y, wy) in split(k.y) {
                for (z, wz) in split(k.z) {
                    let w = wx * wy * wz;
                    if w > 0.0 {
                        m.entry(IVec3::new(x, y, z)).or_default().add_scaled(a, w);
                    }
                }
            }
        }
    }
    sorted(m)
}

/// Vertex sums → lights: intensity Σ w·I at the luminance-weighted centre (the vertex itself
/// where the luminance is zero). Empty vertices make no light.
fn lights_of(sums: &VertexSums, origin: Vec3, h: f32) -> Vec<PointLight> {
    sums.iter()
        .filter(|(_, a)| a.i.max_element() > 0.0)
        .map(|(k, a)| {
            let position = if a.y > 0.0 { (a.yp / a.y).as_vec3() } else { origin + k.as_vec3() * h };
            PointLight { position, intensity: a.i.as_vec3() }
        })
        .collect()
}

/// Σ of the lights' intensities per RGB channel, in f64.
fn total_intensity(ls: &[PointLight]) -> [f64; 3] {
    ls.iter().fold(DVec3::ZERO, |s, l| s + l.intensity.as_dvec3()).to_array()
}

/// What building each level of one [`LightHierarchy`] reads: the level-0 voxel size `h0`,
/// the settings, the top level and the lowest level built above level 0.
struct LevelBuild<'s> {
    h0: f32,
    settings: &'s HierarchySettings,
    top: usize,
    first_built: usize,
}

impl<'s> LevelBuild<'s> {
    /// The build of levels 0…`top` with `settings` from lights of voxel size `h0`.
    fn new(h0: f32, settings: &'s HierarchySettings, top: usize) -> Self {
        // The lowest level built above level 0: level 1, or a stored-from level ≥ 2 itself (Eq. 1
        // splats every level directly from the level-0 lights; `coarsen` refines the hat of the
        // level below to the same sums, so only rounding tells the two apart).
        let first_built = if settings.stored_from >= 2 { settings.stored_from.min(top) } else { 1 };
        LevelBuild { h0, settings, top, first_built }
    }

    /// Whether `level`'s lights are kept (a query never visits a level below its first).
    fn stored(&self, level: usize) -> bool {
        level >= self.settings.stored_from
    }

    /// `lights` of `level` with their dim ones merged per cell of the next level, where that
    /// level merges (`None`: it does not); the next level is still built from every light (the
    /// unmerged lights and vertex sums).
    fn merged(&self, level: usize, lights: &[PointLight]) -> Option<Vec<PointLight>> {
        let (settings, h0) = (self.settings, self.h0);
        (level < settings.merge_levels && settings.merge_dim > 0.0 && level < self.top).then(|| {
            let cell = h0 * (1u64 << (level + 1)) as f32;
            merge_dim_lights(lights, settings.merge_dim, settings.origin, cell, settings.luminance)
        })
    }

    /// Level 0 of the lights `level0`, its light count and total intensity.
    fn level_zero(&self, level0: Vec<PointLight>) -> (LightLevel, usize, [f64; 3]) {
        if self.stored(0) {
            let l0 = LightLevel::new(0, self.h0, self.merged(0, &level0).unwrap_or(level0));
            let (n, total) = (l0.lights().len(), total_intensity(l0.lights()));
            (l0, n, total)
        } else {
            // Counted, not kept: a query never visits a level below its first (and the lights
            // are freed now, not when the build ends).
            let (n, total) = (level0.len(), total_intensity(&level0));
            drop(level0);
            (LightLevel::new(0, self.h0, Vec::new()), n, total)
        }
    }

    /// Level `level` (spacing `h`) of the vertex sums `sums`, its light count and total
    /// intensity.
    fn upper_level(&self, level: usize, h: f32, sums: &VertexSums) -> (LightLevel, usize, [f64; 3]) {
        let lights = lights_of(sums, self.settings.origin, h);
        if self.stored(level) {
            let lights = self.merged(level, &lights).unwrap_or(lights);
            let total = total_intensity(&lights);
            let lv = LightLevel::new(level, h, lights);
            let count = lv.lights().len();
            (lv, count, total)
        } else {
            (LightLevel::new(level, h, Vec::new()), lights.len(), total_intensity(&lights))
        }
    }
}

impl LightHierarchy {
    /// Builds levels 0…ℓmax from the level-0 lights (voxel size `h0`).
    pub fn build(level0: Vec<PointLight>, h0: f32, settings: &HierarchySettings) -> Self {
        let top = settings.top_level.unwrap_or_else(|| Self::natural_top_level(&level0, h0));
        assert!(top <= MAX_TOP_LEVEL, "top level {top} above MAX_TOP_LEVEL (validated by the scene)");
        let t0 = Instant::now();
        let mut levels = Vec::with_capacity(top + 1);
        let mut stats = Vec::with_capacity(top + 1);
        let b = LevelBuild::new(h0, settings, top);
        let first_built = b.first_built;
        // It is splatted from the level-0 lights in their given order before they move into
        // their level (which sorts them): no copy of them is made.
        let t1 = Instant::now();
        let splat1 = (top >= 1).then(|| {
            splat_lights_unsorted(&level0, settings.origin, h0 * (1u64 << first_built) as f32, settings.luminance)
        });
        let mut splat_seconds = t1.elapsed().as_secs_f64();
        let (l0, count0, total0) = b.level_zero(level0);
        // Sorted once the level-0 lights are freed (or stored): the splat's map and its sorted
        // copy are not alive beside them (15 M lights: 370 MB).
        let t1 = Instant::now();
        let mut sums1 = splat1.map(sorted_partitions);
        splat_seconds += t1.elapsed().as_secs_f64();
        stats.push(LevelStats {
            level: 0,
            spacing: h0,
            lights: count0,
            total_intensity: total0,
            memory_bytes: l0.memory_bytes(),
            build_seconds: t0.elapsed().as_secs_f64() - splat_seconds,
        });
        let mut sums: VertexSums = Vec::new();
        for level in 1..=top {
            let t = Instant::now();
            let h = h0 * (1u64 << level) as f32;
            if level < first_built {
                // Below the first stored level and not needed by it: not built.
                stats.push(LevelStats {
                    level,
                    spacing: h,
                    lights: 0,
                    total_intensity: total0,
                    memory_bytes: 0,
                    build_seconds: 0.0,
                });
                levels.push(LightLevel::new(level, h, Vec::new()));
                continue;
            }
            sums = if level == first_built { sums1.take().expect("splatted above") } else { coarsen(&sums) };
            let (lv, count, total) = b.upper_level(level, h, &sums);
            stats.push(LevelStats {
                level,
                spacing: h,
                lights: count,
                total_intensity: total,
                memory_bytes: lv.memory_bytes(),
                build_seconds: t.elapsed().as_secs_f64() + if level == first_built { splat_seconds } else { 0.0 },
            });
            levels.push(lv);
        }
        levels.insert(0, l0);
        LightHierarchy { h0, levels, stats }
    }

    /// The first level whose grid (spacing 2^ℓ·`h0`) spans at most 2 cells over `extent`
    /// (world units).
    pub fn level_spanning(extent: f32, h0: f32) -> usize {
        let mut level = 0;
        while extent / (h0 * (1u64 << level) as f32) > 2.0 && level < MAX_TOP_LEVEL {
            level += 1;
        }
        level
    }

    /// The first level whose grid spans at most 2 cells over the lights' extent.
    pub fn natural_top_level(lights: &[PointLight], h0: f32) -> usize {
        if lights.len() < 2 {
            return 0;
        }
        let (lo, hi) = lights
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), l| (lo.min(l.position), hi.max(l.position)));
        Self::level_spanning((hi - lo).max_element() + h0, h0)
    }

    /// The top level of the fire itself: the level the largest of the frame's fires spans
    /// (`fire_extent`): the lights split into fires wherever a gap of more than
    /// [`FIRE_GAP_VOXELS`] voxels with no light in it separates them along an axis, the dimmest
    /// fires holding together at most [`FIRE_STRAY_SHARE`] of the luminance left out
    /// (stragglers). A stray emissive voxel far from the fire, or a second fire far from the
    /// first, widens the lights' extent, and so the hierarchy's top level, but not the fire's:
    /// the levels that light the medium (`lighting.levels`) count down from this one, so each
    /// fire is lit at its own scale. A fire in one piece (every shared frame, tested) keeps
    /// its natural top level. Lights without luminance count by number. Never above the
    /// natural top level.
    pub fn fire_top_level(lights: &[PointLight], h0: f32, luminance: Vec3) -> usize {
        let natural = Self::natural_top_level(lights, h0);
        let gap = FIRE_GAP_VOXELS * h0;
        if lights.len() < 2 || !has_gap(lights, gap) {
            return natural;
        }
        let lum = |l: &PointLight| luminance.dot(l.intensity).max(0.0) as f64;
        let total: f64 = lights.iter().map(lum).sum();
        // Lights without luminance count by number.
        let weight = |l: &PointLight| if total > 0.0 { lum(l) } else { 1.0 };
        let cut = if total > 0.0 { total } else { lights.len() as f64 } * FIRE_STRAY_SHARE;
        let extent = fire_extent(lights, &weight, cut, gap);
        Self::level_spanning(extent + h0, h0).min(natural)
    }

    /// Level-ℓ lights by the direct Eq. 1 splat of level 0 (the definition; used to check the
    /// cascaded build).
    pub fn direct_level(level0: &[PointLight], level: usize, h0: f32, settings: &HierarchySettings) -> Vec<PointLight> {
        let h = h0 * (1u64 << level) as f32;
        lights_of(&splat_lights(level0, settings.origin, h, settings.luminance), settings.origin, h)
    }

    /// Level-ℓ lights by the direct Eq. 1 splat of level 0, each with its vertex on the level's
    /// lattice (spacing 2^ℓ·`h0` from `settings.origin`), in vertex order: a light's identity
    /// from frame to frame (a light rig's prims). Level 0 keys each light by its nearest
    /// lattice point. Unmerged (`merge_dim` does not apply).
    pub fn vertex_lights(
        level0: &[PointLight],
        level: usize,
        h0: f32,
        settings: &HierarchySettings,
    ) -> Vec<(IVec3, PointLight)> {
        let h = h0 * (1u64 << level) as f32;
        if level == 0 {
            let mut keyed: Vec<(IVec3, PointLight)> =
                level0.iter().map(|l| (((l.position - settings.origin) / h).round().as_ivec3(), *l)).collect();
            keyed.sort_by_key(|(k, _)| (k.x, k.y, k.z));
            return keyed;
        }
        let sums = splat_lights(level0, settings.origin, h, settings.luminance);
        let lights = lights_of(&sums, settings.origin, h);
        let keys = sums.iter().filter(|(_, a)| a.i.max_element() > 0.0).map(|(k, _)| *k);
        keys.zip(lights).collect()
    }

    pub fn h0(&self) -> f32 {
        self.h0
    }
    pub fn top_level(&self) -> usize {
        self.levels.len() - 1
    }
    pub fn levels(&self) -> &[LightLevel] {
        &self.levels
    }
    pub fn stats(&self) -> &[LevelStats] {
        &self.stats
    }
    pub fn memory_bytes(&self) -> usize {
        self.levels.iter().map(LightLevel::memory_bytes).sum()
    }

    /// Hands every light that contributes at `x` with its blend weight to `f` (Eq. 2–4), in a
    /// fixed order. Visits only lights within 2·r_ℓ below the top level.
    #[inline]
    pub fn query(&self, params: &QueryParams, x: Vec3, f: impl FnMut(LightVisit<'_>)) {
        self.query_levels(params, x, 0..=MAX_TOP_LEVEL, f)
    }

    /// [`query`](Self::query) restricted to the levels in `levels` (the blend weights are those
    /// of the whole hierarchy): the sum over disjoint ranges covering every level is the query.
    #[inline]
    pub fn query_levels(
        &self,
        params: &QueryParams,
        x: Vec3,
        levels: std::ops::RangeInclusive<usize>,
        mut f: impl FnMut(LightVisit<'_>),
    ) {
        let top = self.top_level();
        let first = params.l_min.min(top);
        for level in first.max(*levels.start())..=top.min(*levels.end()) {
            let lv = &self.levels[level];
            let h = lv.spacing();
            let r = params.alpha * h;
            let (lo, hi) = blend::support(level, first, top, r);
            let radius = ball_radius(h);
            lv.for_each_in_shell(x, lo, hi, |index, light, d2| {
                let d = d2.sqrt();
                let weight = blend::weight(level, first, top, d, r);
                if weight > 0.0 {
                    let falloff = if level == first { ball_falloff(d, radius) } else { 1.0 / d2 };
                    f(LightVisit { level, index, light, weight, falloff, distance: d });
                }
            });
        }
    }

    /// Unshadowed illumination Σ B·I·falloff at `x` (fluence, per RGB channel).
    pub fn illumination(&self, params: &QueryParams, x: Vec3) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.query(params, x, |v| sum += v.light.intensity * (v.weight * v.falloff));
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// lgh.md §2: every level is Eq. 1 applied to the level-0 lights. A hierarchy stored from
    /// level 2 or 3 splats that level directly; the full build reaches it by coarsening level 1.
    /// Both give the same lights (to rounding) on every stored level, and the levels below are
    /// empty and carry level 0's total.
    #[test]
    fn a_level_splatted_directly_equals_the_level_coarsened_from_level_one() {
        let h0 = 0.25;
        let origin = Vec3::new(-0.5, 0.25, 0.0);
        let lights: Vec<PointLight> = (0..6000u32)
            .filter_map(|i| {
                let ijk = IVec3::new((i % 23) as i32, ((i / 23) % 17) as i32, (i / 391) as i32 - 3);
                let hash = i.wrapping_mul(2654435761) >> 20;
                (hash % 5 != 0).then(|| PointLight {
                    position: (ijk.as_vec3() + 0.5) * h0,
                    intensity: Vec3::new(1.0 + (hash % 97) as f32, 0.5 + (hash % 13) as f32, (hash % 7) as f32),
                })
            })
            .collect();
        let full = LightHierarchy::build(lights.clone(), h0, &HierarchySettings { origin, ..Default::default() });
        for stored_from in [2, 3] {
            let settings = HierarchySettings { origin, stored_from, ..Default::default() };
            let direct = LightHierarchy::build(lights.clone(), h0, &settings);
            assert_eq!(direct.top_level(), full.top_level());
            for level in 0..=full.top_level() {
                let (a, b) = (full.levels()[level].lights(), direct.levels()[level].lights());
                if level < stored_from {
                    assert!(b.is_empty(), "level {level} below {stored_from} is not kept");
                    if level > 1 {
                        assert_eq!(direct.stats()[level].lights, 0);
                    }
                    assert_eq!(direct.stats()[level].total_intensity, full.stats()[0].total_intensity);
                    continue;
                }
                assert_eq!(a.len(), b.len(), "level {level} from {stored_from}");
                let sort = |v: &[PointLight]| {
                    let mut v = v.to_vec();
                    v.sort_by(|p, q| p.position.to_array().partial_cmp(&q.position.to_array()).unwrap());
                    v
                };
                for (p, q) in sort(a).iter().zip(&sort(b)) {
                    assert!((p.position - q.position).length() < 1e-5 * h0, "level {level}: {p:?} {q:?}");
                    let scale = p.intensity.max_element().max(1.0);
                    assert!((p.intensity - q.intensity).abs().max_element() < 1e-5 * scale, "level {level}");
                }
            }
        }
    }

    #[test]
    fn eq1_weights_sum_to_one_and_reproduce_the_point() {
        // lgh.md §2 Eq. 1: Σ_i w_ij = 1 and Σ_i w_ij q_i = p_j (trilinear).
        let origin = Vec3::new(0.3, -0.2, 0.0);
        for n in 0..1000 {
            let p = Vec3::new((n as f32 * 0.7371).sin() * 3.0, (n as f32 * 1.313).cos() * 2.0, n as f32 * 0.013 - 5.0);
            let h = 0.125 * (1 << (n % 5)) as f32;
            let (k, w) = eq1_weights(p, origin, h);
            let s: f32 = w.iter().sum();
            assert!((s - 1.0).abs() < 1e-5, "{s}");
            let q: Vec3 = (0..8).map(|c| (origin + (k + corner_offset(c)).as_vec3() * h) * w[c]).sum();
            assert!((q - p).length() < 1e-4 * (1.0 + p.length()), "{q} vs {p}");
            assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
        }
    }

    #[test]
    fn level_ranges_partition_the_query() {
        // The lattice cache sums disjoint level ranges: together they are the Eq. 2–4 query.
        let lights: Vec<PointLight> = (0..3000)
            .map(|i| {
                let f = i as f32;
                PointLight {
                    position: Vec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.05).sin()) * 2.0,
                    intensity: Vec3::new(1.0, 0.5, 0.25) * (1.0 + (f * 0.7).sin().abs()),
                }
            })
            .collect();
        let h = LightHierarchy::build(lights, 0.05, &HierarchySettings::default());
        let params = QueryParams { alpha: 2.0, l_min: 1 };
        let top = h.top_level();
        assert!(top >= 4);
        for n in 0..50 {
            let x = Vec3::new((n as f32 * 0.3).sin(), (n as f32 * 0.17).cos(), n as f32 * 0.02) * 2.2;
            let whole = h.illumination(&params, x);
            let mut parts = Vec3::ZERO;
            for levels in [0..=1, 2..=2, 3..=top] {
                h.query_levels(&params, x, levels, |v| parts += v.light.intensity * (v.weight * v.falloff));
            }
            assert!((parts - whole).length() <= 1e-5 * whole.length(), "{parts} vs {whole}");
            let mut none = 0;
            h.query_levels(&params, x, 0..=0, |_| none += 1);
            assert_eq!(none, 0, "level 0 is below l_min");
        }
    }
}
