//! [`ShutterEnergy`]: what the motion blur's advection does to the smoke's totals. Reading the
//! frame at x − τ·v(x) is not volume-preserving: where the velocity diverges (an explosion
//! expands) the smoke read at a later time covers more space than it did, at an earlier time
//! less, and the two do not cancel (for a map of Jacobian 1 ∓ a they give 1/(1 − a²) on
//! average); where the advection folds (a displacement longer than the velocity's own scale, a
//! long shutter), smoke is read twice. So the blurred image gains light that no smoke emitted.
//! The frame's total mass ∫ρ and emitted light ∫ε are measured once, advected, at a few shutter
//! times on the density's lattice, for the warning that says so.

use glam::{IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashSet;

use crate::emission::EmissionModel;
use crate::grid::{local_coord, GridTransform, IndexPoint, SparseGrid, BLOCK_DIM, BLOCK_VOXELS};
use crate::medium::Medium;
use crate::motion::Advection;
use crate::sampling::PixelRng;

/// Shutter times the totals are measured at, evenly over the shutter (its ends included).
const TIMES: usize = 9;

/// The most lattice points measured per shutter time: a larger frame is measured on every
/// n-th voxel along each axis (n the smallest that fits), the same points at every time.
const POINTS_PER_TIME: usize = 1 << 19;

/// Seeds the lattice's jitter.
const JITTER_SEED: u64 = 0x53_4855_5454_4552;

/// The advected smoke's mass and emitted light over the shutter, as ratios to the frame's.
#[derive(Debug, Clone, PartialEq)]
pub struct ShutterEnergy {
    /// M(τ)/M(0) and E(τ)/E(0) at the [`TIMES`] times from the shutter's open to its close.
    density: [f32; TIMES],
    emission: [f32; TIMES],
    /// M(τ)/M(0) and E(τ)/E(0) averaged over the shutter, and the largest change of either
    /// (its ratio and time): what the advection alone would do to the image.
    mean_gain: (f32, f32),
    worst: (f32, f32),
}

/// Totals of one shutter time: Σρ and Σ luminance(ε) over the lattice.
fn totals(
    density: Option<&SparseGrid>,
    light: &(dyn Fn(Vec3) -> f32 + Sync),
    advection: &Advection<'_>,
    lattice: &Lattice,
    time: f32,
) -> (f64, f64) {
    // Per block, then summed in the blocks' order: the same sums on any number of threads.
    let sums: Vec<(f64, f64)> = lattice
        .blocks
        .par_iter()
        .map(|&origin| {
            let (mut m, mut e) = (0.0f64, 0.0f64);
            for i in 0..BLOCK_VOXELS {
                let ijk = origin + local_coord(i) * lattice.stride;
                let x = advection.advected(lattice.point(ijk), time);
                if let Some(d) = density {
                    m += d.sample_world(x) as f64;
                }
                e += light(x) as f64;
            }
            (m, e)
        })
        .collect();
    sums.iter().fold((0.0, 0.0), |(m, e), s| (m + s.0, e + s.1))
}

/// Where the totals are measured: about the voxels `origin + stride·local` of `blocks` (blocks
/// of the strided lattice), on the density's index space, every one within the advection's
/// reach of the data.
struct Lattice {
    transform: GridTransform,
    stride: i32,
    blocks: Vec<IVec3>,
}

impl Lattice {
    /// The world point of lattice point `ijk`: jittered within its cell of `stride`³ voxels
    /// (the same offset at every time), so that the totals are those of the trilinear fields
    /// the march reads between voxel centres, not of the voxel values alone (which differ
    /// where ε is a curve of an interpolated grid: the blackbody of the flame).
    #[inline]
    fn point(&self, ijk: IVec3) -> Vec3 {
        let mut rng = PixelRng::new(JITTER_SEED, ijk.x as u32, ijk.y as u32, ijk.z as u32);
        let u = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
        self.transform.world_from_index(IndexPoint(ijk.as_vec3() + u * self.stride as f32))
    }

    fn new(grids: &[&SparseGrid], transform: GridTransform, reach: f32) -> Self {
        // The data's voxels in the lattice's index space, grown by the reach.
        let grow = transform.index_reach(reach).ceil().as_ivec3() + IVec3::ONE;
        let mut voxels: Vec<(IVec3, IVec3)> = Vec::new();
        for g in grids {
            let same = *g.transform() == transform;
            g.for_each_block(|origin, _| {
                let (lo, hi) = (origin, origin + IVec3::splat(BLOCK_DIM - 1));
                if same {
                    voxels.push((lo - grow, hi + grow));
                } else {
                    let (a, b) = (lo.as_vec3() - 1.0, hi.as_vec3() + 1.0);
                    let (mut l, mut h) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
                    for c in crate::grid::box_corners(a, b) {
                        let p = transform.index_from_world(g.transform().world_from_index(IndexPoint(c))).0;
                        (l, h) = (l.min(p), h.max(p));
                    }
                    voxels.push((l.floor().as_ivec3() - grow, h.ceil().as_ivec3() + grow));
                }
            });
        }
        let count = |stride: i32| {
            let mut set: FxHashSet<IVec3> = FxHashSet::default();
            let span = BLOCK_DIM * stride;
            for &(lo, hi) in &voxels {
                let (a, b) = (lo.div_euclid(IVec3::splat(span)), hi.div_euclid(IVec3::splat(span)));
                for x in a.x..=b.x {
                    for y in a.y..=b.y {
                        for z in a.z..=b.z {
                            set.insert(IVec3::new(x, y, z));
                        }
                    }
                }
            }
            set
        };
        let mut stride = 1;
        let mut set = count(stride);
        while set.len() * BLOCK_VOXELS > POINTS_PER_TIME && stride < 64 {
            stride += 1;
            set = count(stride);
        }
        let mut keys: Vec<IVec3> = set.into_iter().collect();
        keys.sort_unstable_by_key(|k| (k.x, k.y, k.z));
        let blocks = keys.into_iter().map(|k| k * BLOCK_DIM * stride).collect();
        Lattice { transform, stride, blocks }
    }
}

impl ShutterEnergy {
    /// [`measure`](Self::measure) for a frame's medium and emission model, its light the
    /// luminance (weights `luminance`) of ε.
    pub fn of_frame(
        medium: &Medium<'_>,
        emission: &EmissionModel<'_>,
        luminance: Vec3,
        advection: &Advection<'_>,
        interval: (f32, f32),
    ) -> Option<Self> {
        let light = |x: Vec3| emission.emission(x).dot(luminance);
        Self::measure(medium.density(), emission.source(), &light, advection, interval)
    }

    /// Measures the totals of `density` and of `light` (the emitted luminance at a world
    /// point; `source` the grid it is non-zero about) advected by `advection` at [`TIMES`]
    /// times over the shutter (`open`, `close`) (frames from the frame). `None` where nothing
    /// moves or the frame holds neither grid.
    pub fn measure(
        density: Option<&SparseGrid>,
        source: Option<&SparseGrid>,
        light: &(dyn Fn(Vec3) -> f32 + Sync),
        advection: &Advection<'_>,
        (open, close): (f32, f32),
    ) -> Option<Self> {
        let grids: Vec<&SparseGrid> = [density, source].into_iter().flatten().collect();
        let transform = *grids.first()?.transform();
        if !(advection.reach() > 0.0) || !(close > open) {
            return None;
        }
        let lattice = Lattice::new(&grids, transform, advection.reach());
        let (m0, e0) = totals(density, light, advection, &lattice, 0.0);
        let (mut d, mut e) = ([1.0f32; TIMES], [1.0f32; TIMES]);
        let (mut gain, mut worst) = ((0.0f64, 0.0f64), (1.0f32, 0.0f32));
        for k in 0..TIMES {
            let time = open + (close - open) * k as f32 / (TIMES - 1) as f32;
            let (m, em) = if time == 0.0 { (m0, e0) } else { totals(density, light, advection, &lattice, time) };
            let ratio = |now: f64, then: f64| if now > 0.0 && then > 0.0 { now / then } else { 1.0 };
            let (rm, re) = (ratio(m, m0), ratio(em, e0));
            d[k] = rm as f32;
            e[k] = re as f32;
            // The trapezoid rule over the shutter.
            let w = if k == 0 || k == TIMES - 1 { 0.5 } else { 1.0 } / (TIMES - 1) as f64;
            gain = (gain.0 + w * rm, gain.1 + w * re);
            for r in [rm, re] {
                if (r.ln()).abs() > (worst.0 as f64).ln().abs() {
                    worst = (r as f32, time);
                }
            }
        }
        Some(ShutterEnergy { density: d, emission: e, mean_gain: (gain.0 as f32, gain.1 as f32), worst })
    }

    /// What the advection alone does to the smoke's mass and emitted light, averaged over the
    /// shutter (ratios to the frame's: 1 keeps them).
    pub fn mean_gain(&self) -> (f32, f32) {
        self.mean_gain
    }

    /// The largest change of either total at one shutter time: (its ratio to the frame's, the
    /// time in frames from the frame).
    pub fn worst(&self) -> (f32, f32) {
        self.worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::VelocityGrid;
    use crate::motion::VelocityUnits;
    use crate::volume::VelocityUnit;

    fn grid(value: impl Fn(IVec3) -> f32, n: i32) -> SparseGrid {
        let mut blocks = Vec::new();
        for bx in 0..n {
            for by in 0..n {
                for bz in 0..n {
                    let origin = IVec3::new(bx, by, bz) * BLOCK_DIM;
                    blocks.push((origin, (0..BLOCK_VOXELS).map(|i| value(origin + local_coord(i))).collect()));
                }
            }
        }
        SparseGrid::from_blocks("g", 0.0, GridTransform::uniform(0.1), blocks)
    }

    fn units() -> VelocityUnits {
        VelocityUnits { unit: VelocityUnit::VoxelsPerFrame, scale: 1.0, fps: 24.0, outlier_threshold: 0.0 }
    }

    /// A uniform velocity moves the smoke without changing its mass: every ratio is 1 (to the
    /// jittered lattice's noise). An expanding one (v = (x − centre)/2) read at x − τ·v gains
    /// mass at τ > 0 and loses it at τ < 0, by the map's Jacobian.
    #[test]
    fn a_translation_keeps_the_mass_and_an_expansion_changes_it() {
        let blob = |v: IVec3| {
            let r = (v.as_vec3() - Vec3::splat(16.0)).length();
            (1.0 - r / 6.0).max(0.0)
        };
        let density = grid(blob, 4);
        let light = |x: Vec3| density.sample_world(x);
        let uniform = VelocityGrid::new([grid(|_| 2.0, 4), grid(|_| 0.0, 4), grid(|_| 0.0, 4)], false);
        let advection = Advection::new(&uniform, units(), 0.5);
        let e = ShutterEnergy::measure(Some(&density), None, &light, &advection, (-0.5, 0.5)).unwrap();
        for k in 0..TIMES {
            assert!((e.density[k] - 1.0).abs() < 5e-3 && (e.emission[k] - 1.0).abs() < 5e-3, "{:?}", e.density);
        }
        let c = |a: i32| a as f32 - 16.0;
        let expanding =
            VelocityGrid::new([grid(|v| 0.5 * c(v.x), 4), grid(|v| 0.5 * c(v.y), 4), grid(|v| 0.5 * c(v.z), 4)], false);
        let advection = Advection::new(&expanding, units(), 0.5);
        let e = ShutterEnergy::measure(Some(&density), None, &light, &advection, (-0.5, 0.5)).unwrap();
        // Two steps of x − τ·0.5·(x − c) read the smoke at c + (1 − τ/2·(1 − τ/2))·(x − c):
        // at τ = ½ the frame's stretched by 1/0.8125, at τ = −½ shrunk by 1/1.3125.
        let (d_close, d_open) = (1.0 / e.density[TIMES - 1], 1.0 / e.density[0]);
        assert!((d_close / 0.8125f32.powi(3) - 1.0).abs() < 0.05, "{d_close}");
        assert!((d_open / 1.3125f32.powi(3) - 1.0).abs() < 0.05, "{d_open}");
        assert_eq!(e.density[TIMES / 2], 1.0);
        assert!(e.mean_gain().0 > 1.05, "{:?}", e.mean_gain());
    }
}
