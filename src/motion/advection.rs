//! Motion blur from the simulation's velocity, as the host renderers do it (Cycles, Arnold,
//! Karma): every camera sample has a shutter time τ (frames, relative to the frame rendered),
//! and the march reads the medium — density, emission and the cached lighting alike — at the
//! point advected back by the velocity, x − τ·v (two semi-Lagrangian steps: v is fetched again
//! at the first step's point, as Cycles does). The lighting is the frame's: it moves with the
//! smoke but is not re-lit per shutter time.
//!
//! Owns the velocity's units ([`VelocityUnits`]) and [`Advection`], read with `[motion_blur]`
//! ([`MotionBlurSettings`](super::MotionBlurSettings)); the grids, the medium and the lighting
//! never learn of shutters.

use glam::{IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashSet;

use crate::grid::{local_coord, IndexPoint, SparseGrid, VelocityGrid, BLOCK_DIM, BLOCK_SHIFT, BLOCK_VOXELS};
use crate::volume::VelocityUnit;

/// How a velocity grid's values become motion: `volume.velocity_unit`, `velocity_scale`,
/// `velocity_outlier_threshold` and `motion_blur.fps`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityUnits {
    pub unit: VelocityUnit,
    pub scale: f32,
    pub fps: f32,
    /// Values longer than this (the grid's units) are shortened to it; 0: none.
    pub outlier_threshold: f32,
}

impl VelocityUnits {
    /// World units (index units for [`VelocityUnit::VoxelsPerFrame`]) per frame per unit of
    /// the grid's value.
    pub fn per_frame(&self) -> f32 {
        match self.unit {
            VelocityUnit::Second => self.scale / self.fps,
            VelocityUnit::Frame | VelocityUnit::VoxelsPerFrame => self.scale,
        }
    }

    fn max_length(&self) -> f32 {
        if self.outlier_threshold > 0.0 {
            self.outlier_threshold
        } else {
            f32::INFINITY
        }
    }

    /// Bound on the displacement (world units) of a velocity no longer than `max_length` (the
    /// grid's units) over `max_time` frames, on a grid of largest voxel edge `voxel`.
    pub fn reach(&self, max_length: f32, voxel: f32, max_time: f32) -> f32 {
        let longest = max_length.min(self.max_length()) * self.per_frame().abs();
        let world_per_unit = if self.unit == VelocityUnit::VoxelsPerFrame { voxel } else { 1.0 };
        // advected(x) = x − τ·v(·): one velocity long, however many steps found it.
        longest * world_per_unit * max_time.abs()
    }
}

/// The velocity field the march advects by: the grid, and how its values become world units
/// per frame (`per_frame` × the value, along the world axes or the grid's index axes), with
/// outliers clamped.
#[derive(Debug, Clone, Copy)]
pub struct Advection<'a> {
    velocity: &'a VelocityGrid,
    /// World units per frame per unit of the grid's value (index units per frame for
    /// [`VelocityUnit::VoxelsPerFrame`]).
    per_frame: f32,
    in_voxels: bool,
    /// Values longer than this (the grid's own units) are shortened to it; ∞: none.
    max_length: f32,
    /// No advected point lies further than this from its point at any shutter time (world).
    reach: f32,
    clamped: bool,
}

/// The furthest (voxels) the blur moves the smoke: the march's empty-space skip and the
/// tracer's majorants grow by the reach, and their cost with its cube.
pub const MAX_REACH_VOXELS: f32 = 32.0;

impl<'a> Advection<'a> {
    /// The advection by `velocity` whose values are in `unit` × `scale`, at `fps` frames per
    /// second, outliers above `outlier_threshold` (the grid's units; 0: none) clamped, over
    /// shutter times up to `max_time` frames away from the frame.
    /// A velocity that would move the smoke further than [`MAX_REACH_VOXELS`] during the
    /// shutter (a simulation's spike with no outlier threshold) is shortened to that reach:
    /// [`clamped`](Self::clamped) says so.
    pub fn new(velocity: &'a VelocityGrid, units: VelocityUnits, max_time: f32) -> Self {
        let per_frame = units.per_frame();
        let in_voxels = units.unit == VelocityUnit::VoxelsPerFrame;
        let (voxel, longest) = (velocity.transform().voxel_size(), velocity.max_length().min(units.max_length()));
        let mut max_length = units.max_length();
        let mut reach = units.reach(longest, voxel.max_element(), max_time);
        let cap = MAX_REACH_VOXELS * voxel.min_element();
        let clamped = !(reach <= cap);
        if clamped {
            max_length = if reach.is_finite() && reach > 0.0 { longest * cap / reach } else { 0.0 };
            reach = cap;
        }
        Advection { velocity, per_frame, in_voxels, max_length, reach, clamped }
    }

    /// Whether the velocity was shortened to keep the reach within [`MAX_REACH_VOXELS`].
    pub fn clamped(&self) -> bool {
        self.clamped
    }

    /// The velocity at index point `p` of the velocity grid, in its index units per frame.
    #[inline]
    fn index_velocity(&self, p: Vec3) -> Vec3 {
        let mut v = self.velocity.sample_index(IndexPoint(p));
        if self.max_length.is_finite() {
            let len = v.length();
            if len > self.max_length {
                v *= self.max_length / len;
            }
        }
        let v = v * self.per_frame;
        if self.in_voxels {
            v
        } else {
            self.velocity.transform().index_direction(v)
        }
    }

    /// The velocity at world point `x` in world units per frame.
    #[inline]
    pub fn velocity(&self, x: Vec3) -> Vec3 {
        let t = self.velocity.transform();
        t.world_direction(self.index_velocity(t.index_from_world(x).0))
    }

    /// Where the medium seen at `x` at shutter time `time` (frames from the frame) was at the
    /// frame: x − τ·v(x − τ·v(x)), computed in the velocity grid's index space.
    #[inline]
    pub fn advected(&self, x: Vec3, time: f32) -> Vec3 {
        if time == 0.0 {
            return x;
        }
        let t = self.velocity.transform();
        let p = t.index_from_world(x).0;
        let first = p - time * self.index_velocity(p);
        t.world_from_index(IndexPoint(p - time * self.index_velocity(first)))
    }

    /// Bound on |advected(x, τ) − x| over the shutter (world units).
    pub fn reach(&self) -> f32 {
        self.reach
    }
}

/// The motion-blur twin's sub-frame: `grid` explicitly advected to shutter time `time` on a
/// lattice `refine` times finer (voxel j of the result at `grid`'s index j / refine, so at zero
/// displacement a refined grid holds the trilinear field exactly) — every voxel within the
/// advection's reach of the data takes the value at its centre's advected point, so a render of
/// it without blur is the frame at that time, relit from scratch. Resampling smooths what the
/// lattice cannot hold; a finer lattice smooths less.
pub fn advected_grid(grid: &SparseGrid, advection: &Advection<'_>, time: f32, refine: i32) -> SparseGrid {
    let refine = refine.max(1);
    let t = grid.transform().coarsened(1.0 / refine as f32);
    let reach_voxels = (advection.reach() / t.voxel_size().min_element()).ceil() as i32 + refine;
    let grow = (reach_voxels + BLOCK_DIM - 1) / BLOCK_DIM;
    let mut blocks: FxHashSet<IVec3> = FxHashSet::default();
    grid.for_each_block(|origin, _| {
        // The source block's voxels on the fine lattice, from its first to past its last.
        let (lo, hi) = ((origin * refine) >> BLOCK_SHIFT, ((origin + BLOCK_DIM) * refine) >> BLOCK_SHIFT);
        for x in lo.x - grow..=hi.x + grow {
            for y in lo.y - grow..=hi.y + grow {
                for z in lo.z - grow..=hi.z + grow {
                    blocks.insert(IVec3::new(x, y, z));
                }
            }
        }
    });
    let mut keys: Vec<IVec3> = blocks.into_iter().collect();
    keys.sort_unstable_by_key(|k| (k.x, k.y, k.z));
    let out: Vec<(IVec3, Vec<f32>)> = keys
        .into_par_iter()
        .filter_map(|b| {
            let origin = b * BLOCK_DIM;
            let values: Vec<f32> = (0..BLOCK_VOXELS)
                .map(|i| grid.sample_world(advection.advected(t.voxel_centre(origin + local_coord(i)), time)))
                .collect();
            values.iter().any(|&v| v != grid.background()).then_some((origin, values))
        })
        .collect();
    SparseGrid::from_blocks(grid.name(), grid.background(), t, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridTransform;

    fn uniform(v: f32, h: f64) -> SparseGrid {
        let blocks = (0..2).flat_map(|x| (0..2).map(move |y| (IVec3::new(x * 8, y * 8, 0), vec![v; 512]))).collect();
        SparseGrid::from_blocks("c", 0.0, GridTransform::uniform(h), blocks)
    }

    /// A uniform velocity moves every point by exactly τ·v, in each unit; outliers are clamped.
    #[test]
    fn uniform_velocities_displace_by_time_times_velocity_in_each_unit() {
        let h = 0.25;
        let grid = VelocityGrid::new([uniform(2.0, h), uniform(0.0, h), uniform(0.0, h)], false);
        let x = Vec3::new(1.0, 1.0, 0.5);
        let units = |unit, scale, outlier_threshold| VelocityUnits { unit, scale, fps: 24.0, outlier_threshold };
        let second = Advection::new(&grid, units(VelocityUnit::Second, 1.0, 0.0), 0.25);
        assert!((second.advected(x, 0.25) - (x - Vec3::X * 2.0 / 24.0 * 0.25)).length() < 1e-6);
        let frame = Advection::new(&grid, units(VelocityUnit::Frame, 0.5, 0.0), 0.25);
        assert!((frame.advected(x, -0.5) - (x + Vec3::X * 0.5)).length() < 1e-6);
        let voxels = Advection::new(&grid, units(VelocityUnit::VoxelsPerFrame, 1.0, 0.0), 0.25);
        assert!((voxels.advected(x, 0.25) - (x - Vec3::X * 2.0 * h as f32 * 0.25)).length() < 1e-6);
        assert!((voxels.reach() - 2.0 * h as f32 * 0.25).abs() < 1e-6);
        let clamped = Advection::new(&grid, units(VelocityUnit::Frame, 1.0, 1.0), 0.25);
        assert!((clamped.velocity(x) - Vec3::X).length() < 1e-6);
        assert_eq!(second.advected(x, 0.0), x);
    }
}
