//! [`MultipleScattering`]: the hierarchy's multiple-scattering passes (lgh.md §5). From the
//! single-scattered illumination cache, every scattering voxel becomes a secondary light
//! (`lights::scattered_lights`: σs · F/(4π) · ΔV); those lights get their own hierarchy and
//! shadows, exactly as the fire's lights (`LightHierarchy`, `ShadowedLighting`), and their
//! fluence at every voxel is the next illumination cache; each pass starts from the one before.
//! The passes' fluences are summed per voxel into one field, so the march reads multiple
//! scattering with one look-up per channel however many passes ran, and adds it as the
//! `multiple_scattering` AOV.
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
//! the second order on. Measured on the dense bundled frame at 32×24 (8 passes, l_min_ms 1,
//! against the path tracer with the same g): g = 0 3.3%, g = 0.5 4.8% luminance relative RMSE
//! (mean +0.8%), single scattering alone at g = 0.5 3.7% against one path-traced order.

use std::ops::RangeInclusive;
use std::time::Instant;

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::illumination_cache::IlluminationCache;
use super::lattice_plan::{lattice_spacing, LatticePlan};
use super::light_source::LightSource;
use crate::grid::{local_coord, IndexPoint, SparseGrid, BLOCK_VOXELS};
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

/// One pass: its secondary lights and its time.
#[derive(Debug, Clone, Copy)]
pub struct ScatteringPass {
    pub lights: usize,
    pub seconds: f64,
}

pub struct MultipleScattering {
    /// Σ over passes of the fluence per RGB channel, on the density grid's voxels.
    fluence: Option<[SparseGrid; 3]>,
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
        let mut caches: Vec<IlluminationCache> = Vec::with_capacity(s.bounces);
        for bounce in 1..=s.bounces {
            let t = Instant::now();
            let previous = caches.last().unwrap_or(single);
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
            caches.push(cache);
            passes.push(ScatteringPass { lights: count, seconds: t.elapsed().as_secs_f64() });
        }
        MultipleScattering { fluence: sum_fluence(density, &caches), passes }
    }

    pub fn passes(&self) -> &[ScatteringPass] {
        &self.passes
    }

    /// In-scattered radiance per unit σs of every pass at index point `p` of the density grid:
    /// F/(4π), isotropic (see the module docs).
    #[inline]
    pub fn in_scattered(&self, p: IndexPoint) -> Vec3 {
        match &self.fluence {
            Some(f) => {
                Vec3::new(f[0].sample_index(p), f[1].sample_index(p), f[2].sample_index(p))
                    * (1.0 / (4.0 * std::f32::consts::PI))
            }
            None => Vec3::ZERO,
        }
    }
}

/// Σ of the caches' fluence at every voxel of `density`'s blocks, in pass order (so that one
/// more pass never lowers a voxel), as three grids on its index space; `None` without passes.
fn sum_fluence(density: &SparseGrid, caches: &[IlluminationCache]) -> Option<[SparseGrid; 3]> {
    if caches.is_empty() {
        return None;
    }
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    let blocks: Vec<(IVec3, [Vec<f32>; 3])> = origins
        .par_iter()
        .map(|&o| {
            let mut planes = [vec![0.0f32; BLOCK_VOXELS], vec![0.0f32; BLOCK_VOXELS], vec![0.0f32; BLOCK_VOXELS]];
            for i in 0..BLOCK_VOXELS {
                let ijk = o + local_coord(i);
                let mut f = Vec3::ZERO;
                for c in caches {
                    f += c.fluence(ijk);
                }
                for k in 0..3 {
                    planes[k][i] = f[k];
                }
            }
            (o, planes)
        })
        .collect();
    let t = *density.transform();
    let grid = |k: usize| {
        let bl = blocks.iter().map(|(o, p)| (*o, p[k].clone())).collect();
        SparseGrid::from_blocks(format!("multiple_scattering_{k}"), 0.0, t, bl)
    };
    Some([grid(0), grid(1), grid(2)])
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
