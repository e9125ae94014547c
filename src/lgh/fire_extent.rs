//! The extent of a frame's fire, for [`LightHierarchy::fire_top_level`](super::LightHierarchy::fire_top_level):
//! the lights split into fires wherever a gap with no light in it, wider than the pieces on
//! either side, separates them along an axis ([`fire_clusters`]), and the largest of those
//! fires ([`fire_extent`]), leaving out the dimmest ones that together hold at most
//! [`FIRE_STRAY_SHARE`] of the light, and within each fire the lights beyond a gap holding at
//! most that share at an end ([`straggler_free_extent`]). Two fires far apart are each lit at
//! their own scale, not at the span between them. Knows nothing of levels: it measures world
//! extents.

use rayon::prelude::*;
use rustc_hash::{FxHashMap, FxHashSet};

use crate::lights::PointLight;

/// The largest share of the lights' luminance that the dimmest fires may hold together, or
/// the lights beyond a gap at an end of an axis of a fire, and be left out as stragglers (1%).
pub const FIRE_STRAY_SHARE: f64 = 0.01;

/// How many times the larger of two pieces' extents the gap between them must exceed for them
/// to be two fires: the levels that span both are then at least three coarser than either
/// needs (a level doubles the cell), where one fire's puffs a few of its sizes apart stay one.
pub const FIRE_SEPARATION: f32 = 8.0;

/// A gap along an axis wider than this many voxels with no light in it may separate two fires
/// ([`fire_clusters`]) or stragglers from a fire ([`straggler_free_extent`]) (4).
pub const FIRE_GAP_VOXELS: f32 = 4.0;

/// At most this many distinct coordinates per axis are gathered by value (lights on a
/// lattice: a few thousand); beyond, the lights' coordinates are sorted.
const MAX_DISTINCT_COORDINATES: usize = 1 << 16;

/// Whether some axis of `lights` has a gap wider than `gap` (world units) between two
/// consecutive light coordinates: false for one fire in one piece (every shared frame), which
/// is then its own cluster. Memory follows the lattice's extent, not the lights, for lights on
/// a lattice; the three axes on their own threads.
pub fn has_gap(lights: &[PointLight], gap: f32) -> bool {
    (0..3).into_par_iter().any(|axis| {
        let coordinates = distinct_coordinates(lights, axis).unwrap_or_else(|| {
            let mut v: Vec<f32> = lights.iter().map(|l| l.position[axis] + 0.0).collect();
            v.par_sort_unstable_by(f32::total_cmp);
            v
        });
        coordinates.windows(2).any(|w| w[1] - w[0] > gap)
    })
}

/// The lights' distinct coordinates along `axis`, ascending; `None` when there are more than
/// [`MAX_DISTINCT_COORDINATES`] (lights off a lattice).
fn distinct_coordinates(lights: &[PointLight], axis: usize) -> Option<Vec<f32>> {
    let mut by_value: FxHashSet<u32> = FxHashSet::default();
    // +0.0 and −0.0 are one coordinate.
    let bits = |l: &PointLight| (l.position[axis] + 0.0).to_bits();
    // A run of lights at one coordinate (a block's lights share x over 64 voxels, y over 8)
    // costs one look-up.
    for run in lights.chunk_by(|a, b| bits(a) == bits(b)) {
        by_value.insert(bits(&run[0]));
        if by_value.len() > MAX_DISTINCT_COORDINATES {
            return None;
        }
    }
    let mut v: Vec<f32> = by_value.into_iter().map(f32::from_bits).collect();
    v.sort_unstable_by(f32::total_cmp);
    Some(v)
}

/// The lights' distinct coordinates along `axis`, ascending, each with the summed weight of its
/// lights; `None` when there are more than [`MAX_DISTINCT_COORDINATES`] (lights off a lattice).
/// Memory follows the lattice's extent, not the lights (a sum per distinct coordinate, not a
/// sort of every light's).
fn weighted_coordinates(
    lights: &[PointLight],
    axis: usize,
    weight: &dyn Fn(&PointLight) -> f64,
) -> Option<Vec<(f32, f64)>> {
    let mut by_value: FxHashMap<u32, f64> = FxHashMap::default();
    // +0.0 and −0.0 are one coordinate.
    let bits = |l: &PointLight| (l.position[axis] + 0.0).to_bits();
    // A run of lights at one coordinate (a block's lights share x over 64 voxels, y over 8) is
    // added to its sum with one look-up: the same additions in the same order as one a light.
    for run in lights.chunk_by(|a, b| bits(a) == bits(b)) {
        let sum = by_value.entry(bits(&run[0])).or_default();
        *sum = run.iter().fold(*sum, |s, l| s + weight(l));
        if by_value.len() > MAX_DISTINCT_COORDINATES {
            return None;
        }
    }
    let mut v: Vec<(f32, f64)> = by_value.into_iter().map(|(b, w)| (f32::from_bits(b), w)).collect();
    v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    Some(v)
}

/// [`weighted_coordinates`] for lights off a lattice: every light's coordinate and weight,
/// ascending (ties in light order), sorted in place and in parallel.
fn sorted_coordinates(lights: &[PointLight], axis: usize, weight: &dyn Fn(&PointLight) -> f64) -> Vec<(f32, f64)> {
    let mut order: Vec<(f32, u32)> =
        lights.iter().enumerate().map(|(i, l)| (l.position[axis] + 0.0, i as u32)).collect();
    order.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    order.into_iter().map(|(x, i)| (x, weight(&lights[i as usize]))).collect()
}

/// The fire's edge seen from one end of an axis, walking its coordinates (and their weights)
/// from that end: the coordinate past the last gap wider than `gap` before the walked weight
/// exceeds `cut`; the first coordinate when there is none.
fn fire_edge(mut coordinates: impl Iterator<Item = (f32, f64)>, cut: f64, gap: f32) -> f32 {
    let Some((first, w)) = coordinates.next() else { return 0.0 };
    let (mut x, mut acc, mut edge) = (first, w, first);
    for (next, w) in coordinates {
        if acc > cut {
            break;
        }
        if (next - x).abs() > gap {
            edge = next;
        }
        x = next;
        acc += w;
    }
    edge
}

/// The extent of one fire in one piece or with stragglers: along each axis, the lights beyond a
/// gap of more than `gap` from the rest are left out as long as they hold at most `cut` of the
/// `weight` at that end; the largest extent over the axes.
pub fn straggler_free_extent(
    lights: &[PointLight],
    weight: &(dyn Fn(&PointLight) -> f64 + Sync),
    cut: f64,
    gap: f32,
) -> f32 {
    (0..3)
        .into_par_iter()
        .map(|axis| {
            let coordinates =
                weighted_coordinates(lights, axis, weight).unwrap_or_else(|| sorted_coordinates(lights, axis, weight));
            fire_edge(coordinates.iter().rev().copied(), cut, gap) - fire_edge(coordinates.iter().copied(), cut, gap)
        })
        .reduce(|| 0.0f32, f32::max)
        .max(0.0)
}

/// The lights (indices into `lights`) split into fires far apart: a set sorted along an axis
/// is cut at the first gap between consecutive coordinates wider than `gap` (world units) and
/// than [`FIRE_SEPARATION`] times the set's larger extent on either side of it along that axis
/// (two fires much farther apart than either is wide), and each piece is split again, until no piece has such a gap along any
/// axis. Nearer pieces stay one fire (its stragglers are [`straggler_free_extent`]'s).
/// Deterministic (sorts break ties by index; no threads), each fire's indices ascending.
pub fn fire_clusters(lights: &[PointLight], gap: f32) -> Vec<Vec<u32>> {
    let mut clusters = Vec::new();
    let mut todo: Vec<Vec<u32>> = vec![(0..lights.len() as u32).collect()];
    while let Some(mut set) = todo.pop() {
        let mut cut = None;
        for axis in 0..3 {
            let x = |i: u32| lights[i as usize].position[axis] + 0.0;
            set.sort_unstable_by(|&a, &b| x(a).total_cmp(&x(b)).then(a.cmp(&b)));
            let (lo, hi) = (x(set[0]), x(set[set.len() - 1]));
            cut = (1..set.len()).find(|&k| {
                let g = x(set[k]) - x(set[k - 1]);
                g > gap && g > FIRE_SEPARATION * (x(set[k - 1]) - lo).max(hi - x(set[k]))
            });
            if cut.is_some() {
                break;
            }
        }
        match cut {
            Some(k) => {
                let right = set.split_off(k);
                todo.push(right);
                todo.push(set);
            }
            None => {
                set.sort_unstable();
                clusters.push(set);
            }
        }
    }
    clusters
}

/// The world extent of the largest fire: the lights split into fires far apart
/// ([`fire_clusters`] with `gap`), the dimmest fires holding together at most `cut` of the
/// lights' `weight` left out, and the largest [`straggler_free_extent`] of those kept (ties in
/// cluster order). Lights without a gap wider than `gap` are one fire of their whole extent.
pub fn fire_extent(lights: &[PointLight], weight: &(dyn Fn(&PointLight) -> f64 + Sync), cut: f64, gap: f32) -> f32 {
    if !has_gap(lights, gap) {
        return straggler_free_extent(lights, weight, cut, gap);
    }
    let clusters = fire_clusters(lights, gap);
    if clusters.len() == 1 {
        return straggler_free_extent(lights, weight, cut, gap);
    }
    let mut fires: Vec<(f64, f32)> = clusters
        .iter()
        .map(|c| {
            let fire: Vec<PointLight> = c.iter().map(|&i| lights[i as usize]).collect();
            let w: f64 = fire.iter().map(weight).sum();
            (w, straggler_free_extent(&fire, weight, cut, gap))
        })
        .collect();
    // Dimmest first (a stable sort: ties keep the clusters' order).
    fires.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut left_out = 0.0;
    let mut extent = 0.0f32;
    for (w, e) in fires {
        if left_out + w <= cut {
            left_out += w;
            continue;
        }
        // Once one fire is kept, every brighter one is.
        left_out = f64::INFINITY;
        extent = extent.max(e);
    }
    extent
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{IVec3, Vec3};

    fn block(at: IVec3, n: i32, h0: f32, y: f32) -> Vec<PointLight> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = (at + IVec3::new(i, j, k)).as_vec3() * h0 + 0.5 * h0;
                    v.push(PointLight { position: p, intensity: Vec3::splat(y) });
                }
            }
        }
        v
    }

    /// A block of 10³ voxels alone is one fire of its own extent; with a second block a million
    /// voxels away (another fire, as bright), each is a fire and the extent stays the block's;
    /// a dim straggler beyond a gap is left out, a bright one kept (but smaller than the block).
    #[test]
    fn each_fire_keeps_its_own_extent() {
        let h0 = 0.25;
        let gap = FIRE_GAP_VOXELS * h0;
        let weight = |l: &PointLight| l.intensity.x as f64;
        let fire = block(IVec3::ZERO, 10, h0, 1.0);
        assert!(!has_gap(&fire, gap));
        assert_eq!(fire_clusters(&fire, gap).len(), 1);
        let own = 9.0 * h0;
        assert_eq!(fire_extent(&fire, &weight, 10.0, gap), own);
        // Two fires a million voxels apart along x, one of them also higher up.
        let mut two = fire.clone();
        two.extend(block(IVec3::new(1_000_000, 40, 0), 10, h0, 1.0));
        assert!(has_gap(&two, gap));
        let clusters = fire_clusters(&two, gap);
        assert_eq!(clusters.len(), 2);
        assert!(clusters.iter().all(|c| c.len() == 1000));
        assert_eq!(fire_extent(&two, &weight, 20.0, gap), own);
        // Two single voxels far apart (a frame whose light is split between them): a voxel each.
        let pair = [fire[0], PointLight { position: fire[0].position + Vec3::X * 1e6 * h0, ..fire[0] }];
        assert_eq!(fire_extent(&pair, &weight, 0.02, gap), 0.0);
        // Two blocks of 4 voxels 30 apart (over FIRE_SEPARATION times as far as they are wide)
        // are two fires, 6 apart one; blocks of 10 voxels 6 apart are one fire with a gap in
        // it, of their whole extent.
        for (at, fires) in [(33, 2), (9, 1)] {
            let mut apart = block(IVec3::ZERO, 4, h0, 1.0);
            apart.extend(block(IVec3::new(at, 0, 0), 4, h0, 1.0));
            assert_eq!(fire_clusters(&apart, gap).len(), fires, "{at}");
        }
        let mut near = block(IVec3::ZERO, 10, h0, 1.0);
        near.extend(block(IVec3::new(15, 0, 0), 10, h0, 1.0));
        assert!(has_gap(&near, gap));
        assert_eq!(fire_clusters(&near, gap).len(), 1);
        assert_eq!(fire_extent(&near, &weight, 0.0, gap), 24.0 * h0);
        // Fires apart along y only, in a row along x: split by the other axis.
        let mut row = Vec::new();
        for n in 0..3 {
            row.extend(block(IVec3::new(2 * n, 10i32.pow(n as u32 + 1), 0), 2, h0, 1.0));
        }
        assert_eq!(fire_clusters(&row, gap).len(), 3);
        assert_eq!(fire_extent(&row, &weight, 0.0, gap), h0);
        // A dim wide straggler far away (0.5% of the light) is left out; one holding 5% is a fire.
        let total = 1000.0;
        for (y, extent) in [(0.005 * total / 64.0, own), (0.05 * total / 64.0, 63.0 * h0)] {
            let mut with = fire.clone();
            for i in 0..64 {
                with.push(PointLight { position: Vec3::new(i as f32 * h0, 100.0, 0.0), intensity: Vec3::splat(y) });
            }
            let all: f64 = with.iter().map(weight).sum();
            assert_eq!(fire_extent(&with, &weight, all * FIRE_STRAY_SHARE, gap), extent, "{y}");
        }
    }
}
