//! [`escape_transmittance`]: how much of a point light's light leaves the smoke — the exact
//! transmittance from the point to the edge of the density's bounds, averaged over a fixed set
//! of directions spread evenly over the sphere ([`sphere_directions`]). A light rig folds it
//! into each light's intensity so that a renderer without the smoke sees the fire's light as
//! it reaches the set. [`footprint_escape`] is the same for light born spread about a point:
//! the multiple-scattering passes' energy balance.

use glam::Vec3;

use crate::medium::Medium;

/// `n` unit vectors spread evenly over the sphere (the Fibonacci lattice): fixed, so the
/// result does not depend on anything but `n`.
pub fn sphere_directions(n: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f32 + 1.0) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Distance along `d` (unit) from `p` to where the ray leaves the box `lo`–`hi` (0 if it never
/// is inside it ahead of `p`).
fn box_exit_distance(p: Vec3, d: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    let inv = d.recip();
    let (t0, t1) = ((lo - p) * inv, (hi - p) * inv);
    let far = t0.max(t1).min_element();
    let near = t0.min(t1).max_element();
    if far < near.max(0.0) {
        0.0
    } else {
        far.max(0.0)
    }
}

/// The mean over `directions` of the exact transmittance exp(−∫σt) from `p` to the edge of the
/// density's world bounds (grown by a voxel: the trilinear support). 1 without density.
pub fn escape_transmittance(medium: &Medium<'_>, p: Vec3, directions: &[Vec3]) -> f32 {
    mean_escape(medium, p, 0.0, directions, f32::INFINITY)
}

/// Optical depth past which an escaping ray counts as stopped (e^(−16) ≈ 1e-7): marching a ray
/// through thick smoke further changes nothing measurable.
const STOPPED_TAU: f32 = 16.0;

/// How much of the light born around `p` leaves the smoke: the mean of the exact transmittance
/// to the edge of the density's bounds (grown by a voxel) along `directions`, the k-th from
/// the point `p` + (±`spread`, ±`spread`, ±`spread`) of sign pattern k mod 8 — the eight
/// points of a source spread about `p` with standard deviation `spread` per axis, which match
/// its first three moments, each taking every eighth direction (`spread` 0: `p` alone). A
/// multiple-scattering pass's secondary light stands for light scattered throughout its
/// footprint; in optically thick cells the part born near the smoke's edge leaves far more
/// often than the part born at the centre. Rays stop at optical depth 16. 1 without density.
pub fn footprint_escape(medium: &Medium<'_>, p: Vec3, spread: f32, directions: &[Vec3]) -> f32 {
    mean_escape(medium, p, spread, directions, STOPPED_TAU)
}

/// The mean transmittance to the edge of the density's bounds (grown by a voxel) along
/// `directions`, the k-th from `p` + (±`spread`)³ of sign pattern k mod 8, each ray's optical
/// depth marched up to `cap`.
fn mean_escape(medium: &Medium<'_>, p: Vec3, spread: f32, directions: &[Vec3], cap: f32) -> f32 {
    let Some((lo, hi)) = medium.density().and_then(|d| d.world_bounds()) else { return 1.0 };
    let grow = Vec3::splat(medium.voxel_size());
    let (lo, hi) = (lo - grow, hi + grow);
    let sum: f32 = directions
        .iter()
        .enumerate()
        .map(|(k, &d)| {
            let sign = |bit: usize| if k & bit != 0 { spread } else { -spread };
            let q = if spread > 0.0 { p + Vec3::new(sign(4), sign(2), sign(1)) } else { p };
            let t = box_exit_distance(q, d, lo, hi);
            if t > 0.0 {
                (-medium.optical_depth_capped(q, q + d * t, None, cap)).exp()
            } else {
                1.0
            }
        })
        .sum();
    sum / directions.len().max(1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::IVec3;

    #[test]
    fn directions_cover_the_sphere_evenly() {
        let d = sphere_directions(256);
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-5));
        // The mean of unit vectors over an even cover is ~0, and each octant holds ~1/8.
        let mean = d.iter().copied().sum::<Vec3>() / 256.0;
        assert!(mean.length() < 0.01, "{mean}");
        let octant = d.iter().filter(|v| v.x > 0.0 && v.y > 0.0 && v.z > 0.0).count();
        assert!((24..=40).contains(&octant), "{octant}");
    }

    #[test]
    fn exits_a_box_from_inside_and_misses_it_from_outside() {
        let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
        assert!((box_exit_distance(Vec3::splat(0.5), Vec3::X, lo, hi) - 0.5).abs() < 1e-6);
        assert_eq!(box_exit_distance(Vec3::new(2.0, 0.5, 0.5), Vec3::X, lo, hi), 0.0);
        assert!((box_exit_distance(Vec3::new(-1.0, 0.5, 0.5), Vec3::X, lo, hi) - 2.0).abs() < 1e-6);
    }

    /// The footprint's escape: all of it without smoke; from the centre of a thick uniform
    /// block, none; spread about a point near the block's face, more than from the point
    /// itself (the part born nearer the edge leaves more often).
    #[test]
    fn footprint_escape_grows_toward_the_smoke_edge() {
        use crate::grid::{GridTransform, SparseGrid, BLOCK_VOXELS};
        use crate::medium::MediumSettings;
        let t = GridTransform::uniform(1.0);
        let blocks =
            (0..8).map(|n| (IVec3::new((n >> 2) & 1, (n >> 1) & 1, n & 1) * 8, vec![1.0; BLOCK_VOXELS])).collect();
        let density = SparseGrid::from_blocks("density", 0.0, t, blocks);
        let dirs = sphere_directions(32);
        let thin = Medium::new(Some(&density), MediumSettings { density_scale: 1e-6, ..Default::default() });
        assert!((footprint_escape(&thin, Vec3::splat(8.0), 1.0, &dirs) - 1.0).abs() < 1e-4);
        let thick = Medium::new(Some(&density), MediumSettings { density_scale: 4.0, ..Default::default() });
        assert!(footprint_escape(&thick, Vec3::splat(8.0), 1.0, &dirs) < 1e-6);
        // One voxel inside the x = 0 face (the voxel centres lie on the integers).
        let near_face = Vec3::new(0.5, 8.0, 8.0);
        let (point, spread) =
            (footprint_escape(&thick, near_face, 0.0, &dirs), footprint_escape(&thick, near_face, 0.4, &dirs));
        assert!(point > 1e-4 && spread > 2.0 * point, "{point} {spread}");
        let none = Medium::new(None, MediumSettings::default());
        assert_eq!(footprint_escape(&none, Vec3::ZERO, 1.0, &dirs), 1.0);
    }
}
