//! [`MultipleScattering`]: the hierarchy's multiple-scattering passes (lgh.md §5). From the
//! single-scattered illumination cache, every scattering voxel becomes a secondary light
//! (`lights::scattered_lights`: σs · F/(4π) · ΔV); those lights get their own hierarchy and
//! shadows, exactly as the fire's lights (`LightHierarchy`, `ShadowedLighting`), and their
//! fluence at every voxel is the next illumination cache; each pass starts from the one before.
//! The march adds the passes' in-scattered light as the `multiple_scattering` AOV.
//!
//! **First level** (`lighting.l_min_ms`): the secondary lights' hierarchy is queried from
//! level ℓmin_ms, with the Eq. 3 blend there (r_0 replaced by r_ℓmin_ms); the secondary light is
//! smooth, so every level, the first included, is evaluated on the lattice of its spacing and
//! interpolated (`lighting.lattice`), which is where the time goes. Unlike the companion notes,
//! the secondary lights are still made per voxel (the cache holds every voxel's fluence) and
//! stay a hierarchy of their own rather than merging their coarse levels with the fire's.
//!
//! **Anisotropy** (g ≠ 0): the passes keep the fluence only: secondary lights re-emit
//! isotropically (the direction-averaged in-scattered radiance), and the multiply-scattered
//! light is seen as isotropic — the first moment kept for single scattering is dropped from
//! the second order on.

use std::ops::RangeInclusive;
use std::time::Instant;

use glam::{IVec3, Vec3};

use super::illumination_cache::IlluminationCache;
use super::lattice_plan::{lattice_spacing, LatticePlan};
use super::light_source::LightSource;
use crate::grid::{IndexPoint, SparseGrid};
use crate::lgh::{HierarchySettings, LightHierarchy, QueryParams};
use crate::lights::scattered_lights;
use crate::medium::Medium;
use crate::shadow::{ShadowSettings, ShadowedLighting};

/// How the passes are made (from `[lighting]`).
#[derive(Debug, Clone, Copy)]
pub struct MultipleScatteringSettings {
    /// Passes after single scattering (scattering orders 2…bounces + 1).
    pub bounces: usize,
    /// First level of the secondary lights' hierarchy.
    pub l_min_ms: usize,
    pub alpha: f32,
    pub top_level: Option<usize>,
    pub luminance: Vec3,
    /// `lighting.lattice`.
    pub lattice: f32,
    /// σt per unit density when coarse lattices leave the last stretch of each shadow to the
    /// voxels (`lighting.near_shadow`).
    pub near_shadow: Option<f32>,
    pub shadows: ShadowSettings,
}

/// One pass: its illumination, its secondary lights and its time.
pub struct ScatteringPass {
    pub cache: IlluminationCache,
    pub lights: usize,
    pub seconds: f64,
}

pub struct MultipleScattering {
    passes: Vec<ScatteringPass>,
}

/// Every level in `levels` on the lattice of its own spacing, the first included (the plan of
/// the fire's lights keeps its first level at the voxels, where its near field varies).
fn smooth_plan(levels: RangeInclusive<usize>, h0: f32, h_voxel: f32, lattice: f32, near: Option<f32>) -> LatticePlan {
    let first = *levels.start();
    let mut plan = LatticePlan::new(levels, h0, h_voxel, lattice, near);
    let s = lattice_spacing(h0 * (1u64 << first) as f32, h_voxel, lattice);
    if s > 1 {
        // A first level of spacing > 1 sits alone in the first group (the next is coarser).
        plan.groups[0].spacing = s;
        if plan.groups.len() > 1 && plan.groups[1].spacing == s {
            let next = plan.groups.remove(1);
            plan.groups[0].levels = first..=*next.levels.end();
        }
    }
    plan
}

impl MultipleScattering {
    /// Runs the passes from `single` (the single-scattered cache on `density`), stopping early
    /// when a pass has no light left. `progress(bounce, done, total)` per cache block.
    pub fn build(
        density: &SparseGrid,
        medium: &Medium<'_>,
        single: &IlluminationCache,
        s: &MultipleScatteringSettings,
        progress: &(dyn Fn(usize, usize, usize) + Sync),
    ) -> Self {
        let sigma_s_per_density = medium.albedo() * medium.settings.density_scale;
        let h = medium.voxel_size();
        let hs = HierarchySettings {
            top_level: s.top_level,
            origin: density.transform().voxel_centre(IVec3::ZERO),
            luminance: s.luminance,
            ..Default::default()
        };
        let mut passes: Vec<ScatteringPass> = Vec::with_capacity(s.bounces);
        for bounce in 1..=s.bounces {
            let t = Instant::now();
            let previous = passes.last().map_or(single, |p| &p.cache);
            let lights = scattered_lights(density, sigma_s_per_density, |ijk| previous.fluence(ijk));
            if lights.is_empty() {
                break;
            }
            let count = lights.len();
            let hierarchy = LightHierarchy::build(lights, h, &hs);
            let top = hierarchy.top_level();
            let params = QueryParams { alpha: s.alpha, l_min: s.l_min_ms.min(top) };
            let shadowed = ShadowedLighting::build(&hierarchy, medium, params, s.shadows, &|_, _| {});
            let plan = smooth_plan(params.l_min..=top, h, h, s.lattice, s.near_shadow);
            let cache = IlluminationCache::build(density, &LightSource::Lgh(&shadowed), &plan, false, &|d, n| {
                progress(bounce, d, n)
            });
            passes.push(ScatteringPass { cache, lights: count, seconds: t.elapsed().as_secs_f64() });
        }
        MultipleScattering { passes }
    }

    pub fn passes(&self) -> &[ScatteringPass] {
        &self.passes
    }

    /// In-scattered radiance per unit σs of every pass at index point `p` of the density grid
    /// (isotropic: see the module docs).
    #[inline]
    pub fn in_scattered(&self, p: IndexPoint) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for pass in &self.passes {
            sum += pass.cache.in_scattered(p, Vec3::Z, 0.0);
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_level_goes_on_its_lattice_too() {
        let h = 0.03125;
        // Level 0 stays at the voxels at lattice 1 (spacing 1 rounds to 1).
        assert_eq!(smooth_plan(0..=4, h, h, 1.0, None), LatticePlan::new(0..=4, h, h, 1.0, None));
        let p = smooth_plan(2..=5, h, h, 1.0, None);
        let spacings: Vec<(i32, RangeInclusive<usize>)> =
            p.groups.iter().map(|g| (g.spacing, g.levels.clone())).collect();
        assert_eq!(spacings, vec![(4, 2..=2), (8, 3..=3), (16, 4..=4), (32, 5..=5)]);
        // Merged with the next group when their spacings agree (lattice 0: every voxel).
        assert_eq!(smooth_plan(2..=5, h, h, 0.0, None), LatticePlan::per_voxel(2..=5));
    }
}
