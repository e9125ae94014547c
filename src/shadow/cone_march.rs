//! The on-the-fly shadow march of a level-ℓ light through ρ(x, δ) (lgh.md §4): the filter
//! width narrows linearly from h_ℓ at the light to h0 at the receiver, and the step follows it.

use glam::Vec3;

use super::filtered_density::FilteredDensity;
use crate::grid::{DenseBrick, IndexPoint, SparseGrid};

/// Filter width at distance `t` from the light on a shadow ray of length `d`, narrowing to
/// `h0` (the receiver's width) at the receiver: δ(t) = h0 + (h_ℓ − h0)·(1 − t/d).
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

/// A level's density: a dense copy or the sparse grid (the same values).
#[derive(Clone, Copy)]
enum Source<'a, 'g> {
    Brick(&'a DenseBrick<'g>),
    Grid(&'a SparseGrid),
}

impl Source<'_, '_> {
    #[inline]
    fn sample(&self, p: IndexPoint) -> f32 {
        match self {
            Source::Brick(b) => b.sample_index(p),
            Source::Grid(g) => g.sample_index(p),
        }
    }
}

/// Σ ρ·dt along the index-space ray `o + dv·t`, t ∈ [0, d], midpoint rule with steps of at
/// most `step_factor·h0` (the level-0 march: δ = h0 all along). `sample` reads ρ.
#[inline]
fn level0_march(sample: impl Fn(IndexPoint) -> f32, o: Vec3, dv: Vec3, d: f32, h0: f32, step_factor: f32) -> f32 {
    let n = (d / (step_factor * h0)).ceil().max(1.0) as usize;
    let dt = d / n as f32;
    let mut sum = 0.0;
    for k in 0..n {
        sum += sample(IndexPoint(o + dv * ((k as f32 + 0.5) * dt)));
    }
    sum * dt
}

/// Optical depth from `light` to `x` through the filtered density (times `density_scale`),
/// midpoint rule with step `step_factor · δ`. The number of steps grows with the logarithm of
/// h_ℓ/h0, so coarse lights far away cost a few tens of samples. Marches each level's grid in
/// its own index space, and the filter width only shrinks along the ray, so the Eq. 7 level
/// pair is found by stepping down, not by a logarithm per sample.
///
/// The width narrows to `h_end` at the receiver (at least h0; at most h_ℓ): h0 for a receiver
/// at the voxels, the spacing of the grid it lives on for a cache coarser than the voxels
/// (`ShadowedLighting::set_receiver_spacing`), whose values are no sharper than that.
///
/// Level ℓ's filtered density is read from `bricks[ℓ]` where given (a dense copy of that
/// level's grid around the receivers; the same values, no block look-ups), else from `fd`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn cone_optical_depth(
    fd: &FilteredDensity,
    bricks: &[Option<DenseBrick>],
    density_scale: f32,
    light: Vec3,
    x: Vec3,
    h_level: f32,
    h_end: f32,
    step_factor: f32,
) -> f32 {
    // Where level l's density is read: its dense copy, else its grid (resolved once per level).
    let source = |l: usize| match bricks.get(l) {
        Some(Some(b)) => Source::Brick(b),
        _ => Source::Grid(fd.level_grid(l)),
    };
    let v = x - light;
    let d = v.length();
    if d <= 0.0 {
        return 0.0;
    }
    let dir = v / d;
    let h0 = fd.h0();
    let h_end = h_end.min(h_level).max(h0);
    let top = fd.top_level();
    // Index-space ray of level l's grid: origin and direction per unit of t.
    let ray = |l: usize| {
        let t = fd.level_grid(l).transform();
        (t.index_from_world(light).0, t.index_direction(dir))
    };
    if h_level <= h0 * 1.0001 {
        // Level 0: δ = h0 all along.
        let (o, dv) = ray(0);
        let src = source(0);
        return level0_march(|p| src.sample(p), o, dv, d, h0, step_factor) * density_scale;
    }
    // Current level pair (l, l+1) with h_l ≤ δ < h_l+1, starting from δ(0) = h_level.
    let mut l = ((h_level / h0).log2().floor() as usize).min(top);
    let mut lo = ray(l);
    let mut hi = if l < top { Some(ray(l + 1)) } else { None };
    let (mut src_lo, mut src_hi) = (source(l), source((l + 1).min(top)));
    let mut t = 0.0f32;
    let mut sum = 0.0f32;
    while t < d {
        let delta = cone_width(t, d, h_level, h_end);
        let dt = (step_factor * delta).min(d - t);
        let tm = t + 0.5 * dt;
        let dm = cone_width(tm, d, h_level, h_end);
        let mut hl = h0 * (1u64 << l) as f32;
        while l > 0 && dm < hl {
            l -= 1;
            hl *= 0.5;
            hi = Some(lo);
            lo = ray(l);
            src_hi = src_lo;
            src_lo = source(l);
        }
        let a = src_lo.sample(IndexPoint(lo.0 + lo.1 * tm));
        let f = ((dm - hl) / hl).min(1.0);
        let rho = match hi {
            Some(h) if f > 0.0 && l < top => a + (src_hi.sample(IndexPoint(h.0 + h.1 * tm)) - a) * f,
            _ => a,
        };
        sum += rho * dt;
        t += dt;
    }
    sum * density_scale
}
