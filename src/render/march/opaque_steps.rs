//! [`OpaqueSteps`]: how thin the camera march's steps must be in opaque smoke. A step's one
//! sample stands for the whole step; where the step is many mean free paths thick, that sample
//! stands for the lit skin the step skips, where the light is born and scattered, and the image
//! loses it. So no step along a ray is thicker than [`OPAQUE_STEP`] mean free paths at the
//! densest smoke the ray can meet (its 8³ blocks' bounds of σt, `MajorantGrid`), down to
//! [`FINEST_STEP`] of `render.step`: a step grown to the pixel's footprint (`render.footprint`)
//! grows no further, and `render.step` itself shrinks.
//!
//! The step is set per ray before it is marched, from the ray alone: refining a step where a
//! sample finds the smoke opaque would follow the march's jitter (it rendered dark). A frame
//! whose densest voxel is thinner than this at every step it takes builds nothing and renders
//! bit for bit as without (the evaluation's and the benchmarks' looks). Measured:
//! `benches/RESULTS.md`, "Opaque smoke: the camera's steps".
//!
//! With motion blur the bounds are spread by the advection's reach ([`OpaqueSteps::build`]),
//! so they hold for the advected smoke the blurred samples read.
//!
//! Owns the rule and the bounds it reads; knows nothing of what the march samples.

use glam::Vec3;

use crate::grid::{MajorantGrid, MajorantSource, SparseGrid};

/// The optical depth σt·dt at the densest smoke along a ray that none of its steps exceeds.
pub const OPAQUE_STEP: f32 = 1.0;

/// The finest step [`OPAQUE_STEP`] shrinks a ray's march to, in `render.step`s: an opaque
/// frame's march costs at most 1/this of its cost at `render.step`.
pub const FINEST_STEP: f32 = 0.25;

/// The most samples a ray can take for each one it would take at steps of `step` world units
/// through smoke whose densest σt is `sigma_max` (per world unit): 1 where that step is thin,
/// else as many as keep it [`OPAQUE_STEP`] mean free paths thin, at most 1/[`FINEST_STEP`].
/// What a frame's time estimate counts (`FrameCost`), before any ray exists.
pub fn worst_march_factor(sigma_max: f32, step: f32) -> f32 {
    step / thin_step(sigma_max, step, step)
}

/// The rule: a step of `dt` through smoke of σt `sigma` stays `dt` unless that is more than
/// [`OPAQUE_STEP`] mean free paths, then thins to one, never below [`FINEST_STEP`] × `step`
/// (`render.step`) nor above `dt`.
#[inline]
fn thin_step(sigma: f32, dt: f32, step: f32) -> f32 {
    if sigma * dt > OPAQUE_STEP {
        (OPAQUE_STEP / sigma).max(step * FINEST_STEP).min(dt)
    } else {
        dt
    }
}

/// The bounds of σt per block of a frame some of whose steps would be opaque.
#[derive(Debug, Clone)]
pub struct OpaqueSteps {
    bounds: MajorantGrid,
    /// σt of the densest voxel: no block's bound exceeds it.
    sigma_max: f32,
}

impl OpaqueSteps {
    /// The rule for the extinction `density` × `density_scale` (per world unit), where a step
    /// may be as long as `widest` world units, for a march that reads the smoke up to `reach`
    /// world units from its samples (motion blur's advection; 0 without): every block's bound
    /// spread that far, so a ray that the moving smoke crosses steps thin where the frame's own
    /// smoke lies beside it. `None` if no step that long is opaque anywhere.
    pub fn build(density: &SparseGrid, density_scale: f32, widest: f32, reach: f32) -> Option<Self> {
        let sigma_max = density.max_value() * density_scale;
        if !(sigma_max * widest > OPAQUE_STEP) {
            return None;
        }
        let source = MajorantSource { grid: density, scale: density_scale, floor: 0.0 };
        Some(OpaqueSteps { bounds: MajorantGrid::build_dilated(*density.transform(), &[source], reach), sigma_max })
    }

    /// The step (world units) for the ray `o + t·d` (unit `d`), where it would march at `dt`
    /// and `render.step` is `step`: `dt`, or thinner where the densest block the ray crosses
    /// makes `dt` more than [`OPAQUE_STEP`] mean free paths, never below [`FINEST_STEP`] ×
    /// `step` (nor above `dt`).
    #[inline]
    pub fn step_for_ray(&self, o: Vec3, d: Vec3, dt: f32, step: f32) -> f32 {
        // A step thin at the densest voxel is thin along any ray: no walk (the steps near the
        // camera, grown least).
        if !(self.sigma_max * dt > OPAQUE_STEP) {
            return dt;
        }
        // The walk stops at the densest voxel's σt, which no block exceeds.
        let mut sigma = 0.0f32;
        self.bounds.walk(o, d, f32::INFINITY, |_, _, s| {
            sigma = sigma.max(s);
            sigma < self.sigma_max
        });
        thin_step(sigma, dt, step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridTransform, BLOCK_VOXELS};
    use glam::IVec3;

    /// One 8³ block of `value` at the origin (unit voxels), empty elsewhere.
    fn one_dense_block(value: f32) -> SparseGrid {
        SparseGrid::from_blocks(
            "density",
            0.0,
            GridTransform::uniform(1.0),
            vec![(IVec3::ZERO, vec![value; BLOCK_VOXELS])],
        )
    }

    #[test]
    fn the_worst_factor_counts_the_thinner_steps_up_to_four() {
        // σt·step ≤ 1: the steps stand.
        assert_eq!(worst_march_factor(0.5, 1.0), 1.0);
        assert_eq!(worst_march_factor(1.0, 1.0), 1.0);
        assert_eq!(worst_march_factor(f32::NAN, 1.0), 1.0);
        // σt·step 2: steps of half, twice the samples; past 4 the finest step bounds them.
        assert_eq!(worst_march_factor(2.0, 1.0), 2.0);
        assert_eq!(worst_march_factor(64.0, 1.0), 1.0 / FINEST_STEP);
        // As many as the rule's steps through the densest block take.
        let rule = OpaqueSteps::build(&one_dense_block(2.0), 1.0, 1.0, 0.0).unwrap();
        let dt = rule.step_for_ray(Vec3::new(-10.0, 3.0, 3.0), Vec3::X, 1.0, 1.0);
        assert_eq!(worst_march_factor(2.0, 1.0), 1.0 / dt);
    }

    #[test]
    fn thin_smoke_builds_nothing() {
        // σt·dt = 0.5 · 1 at the densest voxel: not opaque.
        assert!(OpaqueSteps::build(&one_dense_block(0.5), 1.0, 1.0, 0.0).is_none());
        assert!(OpaqueSteps::build(&one_dense_block(0.5), 1.0, 4.0, 0.0).is_some());
    }

    #[test]
    fn a_ray_through_opaque_smoke_steps_one_mean_free_path_down_to_the_finest() {
        let rule = OpaqueSteps::build(&one_dense_block(2.0), 1.0, 1.0, 0.0).unwrap();
        let d = Vec3::X;
        // Through the dense block: σt = 2, so 0.5 at dt 1 (≥ ¼ of step 1).
        let through = rule.step_for_ray(Vec3::new(-10.0, 3.0, 3.0), d, 1.0, 1.0);
        assert_eq!(through, 0.5);
        // Denser still: the finest step bounds it.
        let dense = OpaqueSteps::build(&one_dense_block(100.0), 1.0, 1.0, 0.0).unwrap();
        assert_eq!(dense.step_for_ray(Vec3::new(-10.0, 3.0, 3.0), d, 1.0, 1.0), 0.25);
        // A grown step of 4 falls to 0.5 as well.
        assert_eq!(rule.step_for_ray(Vec3::new(-10.0, 3.0, 3.0), d, 4.0, 1.0), 0.5);
        // A ray that passes far from the block keeps its step.
        let far = rule.step_for_ray(Vec3::new(-10.0, 40.0, 40.0), d, 4.0, 1.0);
        assert_eq!(far, 4.0);
    }

    #[test]
    fn moving_smoke_spreads_the_bounds_by_its_reach() {
        // A ray 12 voxels beside the block: no bound of the still block reaches it; smoke that
        // moves up to 16 voxels can cross it, and it steps as through the block.
        let o = Vec3::new(-10.0, 3.0, 20.0);
        let still = OpaqueSteps::build(&one_dense_block(2.0), 1.0, 1.0, 0.0).unwrap();
        assert_eq!(still.step_for_ray(o, Vec3::X, 1.0, 1.0), 1.0);
        let moving = OpaqueSteps::build(&one_dense_block(2.0), 1.0, 1.0, 16.0).unwrap();
        assert_eq!(moving.step_for_ray(o, Vec3::X, 1.0, 1.0), 0.5);
        assert_eq!(moving.step_for_ray(Vec3::new(-10.0, 3.0, 60.0), Vec3::X, 1.0, 1.0), 1.0);
    }
}
