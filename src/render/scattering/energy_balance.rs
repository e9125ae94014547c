//! The multiple-scattering passes' energy balance (`lighting.balance_ms`, lgh.md §5 and the
//! `MultipleScattering` docs): each secondary light's escape from the smoke over the footprint
//! it stands for ([`LightEscapes`], `shadow::footprint_escape`), and the factor that makes a
//! pass stop what its lights keep ([`balance_factor`]). Where the balance applies is
//! `thick_smoke::balance_weight`. Owns the escapes and the factor; knows nothing of the
//! hierarchy or the caches the passes build.

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use crate::grid::{floor_ivec3, SparseGrid};
use crate::lights::PointLight;
use crate::medium::Medium;
use crate::shadow::{footprint_escape, sphere_directions};

/// Standard deviation per axis of the footprint a secondary light stands for, on a grid of
/// voxel size `h`: a light at a vertex of level ℓ carries the density filtered to ℓ there,
/// the voxels weighted by Eq. 6's ¼, ½, ¼ applied ℓ times on lattices of spacing h … h_ℓ−1
/// (`FilteredDensity`), whose variance per axis is Σ_k (2^k·h)²/2 = h²·(4^ℓ − 1)/6; a light
/// per voxel (ℓ 0) is that voxel's point.
pub fn footprint_spread(h: f32, level: usize) -> f32 {
    let l = level.min(30) as i32;
    h * ((4f32.powi(l) - 1.0) / 6.0).sqrt()
}

/// The factor per RGB channel that makes a pass stop `kept` (its lights' power that does not
/// leave the smoke) where it stopped `stopped` (Σ σt·F·ΔV), applied with `weight`
/// ([`balance_weight`](crate::render::scattering::thick_smoke::balance_weight)): 1 + weight·(kept/stopped − 1), 1 for a channel without light.
pub fn balance_factor(kept: DVec3, stopped: DVec3, weight: f32) -> Vec3 {
    let mut k = Vec3::ONE;
    for c in 0..3 {
        let ratio = kept[c] / stopped[c];
        if ratio.is_finite() && ratio > 0.0 {
            k[c] = 1.0 + weight * (ratio as f32 - 1.0);
        }
    }
    k
}

/// The factor per RGB channel that holds a pass to what its secondary lights can emit: the
/// light a pass stops in the smoke, Σ σt·F·ΔV, is at most its lights' power, the light the
/// order before scattered, Σ σs·F_before·ΔV; with σs = albedo·σt, Σ ρ·F ≤ albedo·Σ ρ·F_before
/// (`scattered` and `before` those sums of ρ·F, ρ the density, each pass's fluence read with
/// its factor). 1 for a channel within the bound (or without light); below 1, the share of the
/// pass the bound keeps.
pub fn order_bound(before: DVec3, scattered: DVec3, albedo: Vec3) -> Vec3 {
    let mut k = Vec3::ONE;
    for c in 0..3 {
        let most = albedo[c] as f64 * before[c];
        if scattered[c] > most && scattered[c] > 0.0 {
            k[c] = (most / scattered[c]) as f32;
        }
    }
    k
}

/// Directions of each secondary light's escape: enough that the escape of a power-weighted
/// sum of thousands of lights is steady to a fraction of a per cent.
const ESCAPE_DIRECTIONS: usize = 32;

/// Step of the escape rays' march, in voxels: half the exact march's cost, for an escape that
/// changes the balanced image by a fraction of a per cent.
const ESCAPE_STEP_VOXELS: f32 = 1.0;

/// Each secondary light's escape from the smoke ([`footprint_escape`] over its footprint),
/// found once per light position and kept for the later passes, whose lights sit at the same
/// vertices (or voxels).
pub(super) struct LightEscapes<'m> {
    /// The medium, marched a voxel a step (`ESCAPE_STEP_VOXELS`).
    medium: Medium<'m>,
    transform: crate::grid::GridTransform,
    spread: f32,
    directions: Vec<Vec3>,
    known: FxHashMap<IVec3, f32>,
}

impl<'m> LightEscapes<'m> {
    pub(super) fn new(density: &SparseGrid, medium: &Medium<'m>, spread: f32) -> Self {
        LightEscapes {
            medium: {
                let mut m = *medium;
                m.step_voxels = ESCAPE_STEP_VOXELS;
                m
            },
            transform: *density.transform(),
            spread,
            directions: sphere_directions(ESCAPE_DIRECTIONS),
            known: FxHashMap::default(),
        }
    }

    /// Σ over `lights` of their power 4π·I × (1 − escape), per RGB channel; the sum in the
    /// lights' order, so it does not depend on the threads.
    pub(super) fn kept_power(&mut self, lights: &[PointLight]) -> DVec3 {
        let key = |l: &PointLight| floor_ivec3(self.transform.index_from_world(l.position).0 + Vec3::splat(0.5));
        let missing: Vec<IVec3> = lights.iter().map(key).filter(|k| !self.known.contains_key(k)).collect();
        let found: Vec<(IVec3, f32)> = missing
            .par_iter()
            .map(|&k| {
                let x = self.transform.voxel_centre(k);
                (k, footprint_escape(&self.medium, x, self.spread, &self.directions))
            })
            .collect();
        self.known.extend(found);
        let per_light: Vec<DVec3> = lights
            .par_iter()
            .map(|l| {
                let escape = self.known[&key(l)] as f64;
                4.0 * std::f64::consts::PI * l.intensity.as_dvec3() * (1.0 - escape)
            })
            .collect();
        per_light.into_iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The footprint of a level-ℓ vertex light: Eq. 6's ¼, ½, ¼ on the voxels has variance h²/2
    /// per axis; each level adds (2^k·h)²/2; a voxel light is a point.
    #[test]
    fn footprint_spread_is_the_filtered_levels_standard_deviation() {
        let h = 0.25;
        assert_eq!(footprint_spread(h, 0), 0.0);
        assert!((footprint_spread(h, 1) - h * 0.5f32.sqrt()).abs() < 1e-6);
        assert!((footprint_spread(h, 2) - h * 2.5f32.sqrt()).abs() < 1e-6);
        // Towards the continuous tent of half-width h_ℓ: h_ℓ/√6.
        assert!((footprint_spread(h, 10) / (h * 1024.0) - 6f32.sqrt().recip()).abs() < 1e-4);
    }

    /// The factor brings a pass's stopped light to what its lights keep, by the weight; a
    /// channel without light (0/0) or a pass that stopped nothing stays unscaled.
    #[test]
    fn balance_factor_scales_the_stopped_light_to_the_kept() {
        let kept = DVec3::new(1.1, 0.5, 0.0);
        let stopped = DVec3::new(1.0, 0.5, 0.0);
        assert!((balance_factor(kept, stopped, 1.0) - Vec3::new(1.1, 1.0, 1.0)).abs().max_element() < 1e-6);
        assert!((balance_factor(kept, stopped, 0.5) - Vec3::new(1.05, 1.0, 1.0)).abs().max_element() < 1e-6);
        assert_eq!(balance_factor(kept, stopped, 0.0), Vec3::ONE);
        assert_eq!(balance_factor(DVec3::ONE, DVec3::ZERO, 1.0), Vec3::ONE);
    }

    /// A pass within the albedo's share of the order before is left as it is; one that
    /// scattered more (secondary lights carrying more than the order before scattered) is
    /// scaled to exactly that share, per channel; a channel without light in either stays
    /// unscaled.
    #[test]
    fn order_bound_holds_a_pass_to_the_albedos_share_of_the_order_before() {
        let albedo = Vec3::new(0.8, 0.5, 1.0);
        let before = DVec3::new(10.0, 10.0, 0.0);
        assert_eq!(order_bound(before, DVec3::new(8.0, 2.0, 0.0), albedo), Vec3::ONE);
        let k = order_bound(before, DVec3::new(570.0, 5.0, 0.0), albedo);
        assert!((k - Vec3::new(8.0 / 570.0, 1.0, 1.0)).abs().max_element() < 1e-7, "{k}");
        assert!((570.0 * k.x as f64 - 8.0).abs() < 1e-5);
        // Without albedo (or from an order without light) nothing may be scattered.
        assert_eq!(order_bound(before, DVec3::new(10.0, 10.0, 1.0), Vec3::ZERO), Vec3::ZERO);
    }
}
