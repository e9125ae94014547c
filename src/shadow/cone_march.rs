//! The on-the-fly shadow march of a level-ℓ light through ρ(x, δ) (lgh.md §4): the filter
//! width narrows linearly from h_ℓ at the light to h0 at the receiver, and the step follows it.

use glam::Vec3;

use super::filtered_density::FilteredDensity;

/// Filter width at distance `t` from the light on a shadow ray of length `d`:
/// δ(t) = h0 + (h_ℓ − h0)·(1 − t/d).
///
/// A width that varies along the ray does not conserve the optical depth of thin dense
/// features (the Eq. 7 blend weight changes across them, and a wide filter spreads them past
/// the ends of the ray): light leaks, by more the coarser the level. That is why the coarse
/// levels use shadow maps of unfiltered density (see `cube_shadow_map.rs`) and this march is
/// meant for the fine levels, whose widths stay within a few voxels.
#[inline]
pub fn cone_width(t: f32, d: f32, h_level: f32, h0: f32) -> f32 {
    h0 + (h_level - h0) * (1.0 - t / d).max(0.0)
}

/// Optical depth from `light` to `x` through the filtered density (times `density_scale`),
/// midpoint rule with step `step_factor · δ`. The number of steps grows with the logarithm of
/// h_ℓ/h0, so coarse lights far away cost a few tens of samples.
pub fn cone_optical_depth(
    fd: &FilteredDensity,
    density_scale: f32,
    light: Vec3,
    x: Vec3,
    h_level: f32,
    step_factor: f32,
) -> f32 {
    let v = x - light;
    let d = v.length();
    if d <= 0.0 {
        return 0.0;
    }
    let dir = v / d;
    let h0 = fd.h0();
    let mut t = 0.0f32;
    let mut sum = 0.0f32;
    while t < d {
        let delta = cone_width(t, d, h_level, h0);
        let dt = (step_factor * delta).min(d - t);
        let tm = t + 0.5 * dt;
        sum += fd.density(light + dir * tm, cone_width(tm, d, h_level, h0)) * dt;
        t += dt;
    }
    sum * density_scale
}
