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
//! level ℓmin_ms, with the Eq. 3 blend there (r_0 replaced by r_ℓmin_ms). The secondary light
//! is smooth, so every level, the first included, is evaluated on the lattice of its spacing
//! (`lighting.lattice_ms`, default 2: half the density of the fire's lattices) and
//! interpolated, without the near shadow (`lighting.near_shadow_ms`: measured, it costs more
//! and errs more there). With `lighting.lights_ms = "vertices"` (default; the companion notes'
//! rule) the secondary lights sit at the vertices of level ℓmin_ms, from the density filtered
//! to that level there (one [`FilteredDensity`] for all passes) and the fluence at the vertex;
//! levels ℓmin … ℓmin_ms of their hierarchy then hold the same lights, so the query from
//! ℓmin_ms sees exactly that set with its own blend. `voxels` makes one light per scattering
//! voxel and lets the hierarchy sum them up to ℓmin_ms. The notes also merge the coarser levels
//! of both light sets (the fire's and the secondary ones) into one hierarchy: that saves a
//! query where both are evaluated at the same points (per camera sample); here each pass is
//! its own cache of one order, summed per voxel, so a merged set would re-evaluate the fire's
//! coarse levels in every pass and mix orders into the `multiple_scattering` AOV — the passes
//! keep their own hierarchy.
//!
//! **Thick smoke**: a secondary light is light scattered throughout its cell, and the cell
//! absorbs part of it before it reaches the cell's own centre: the first level's near field
//! is attenuated inside the light's ball (`ShadowedLighting`, `shadow::self_absorption`), so a
//! pass re-absorbs at most the albedo's share of what a cell received and each pass adds less
//! than the one before at any optical thickness (`tests/it/multiple_scattering.rs` sweeps
//! density ×1…×1000 and albedo 0…1 against the path tracer).
//!
//! **Tail** (`lighting.tail_ms`, default on): after the last pass, the orders left are taken
//! as a geometric series, F_last · r/(1 − r) per voxel and RGB channel, r the ratio of the
//! light the last pass's fluence scatters to the light the pass before scattered, capped at
//! 0.9 and at the channel's albedo (measured on the dense frame: 2 passes + tail err as 8
//! passes without; `benches/multiple_scattering.rs`). Without it, N passes are exactly orders
//! 2 … N + 1 and one more pass never lowers a voxel.
//!
//! **Anisotropy** (g ≠ 0): the passes keep the fluence only: secondary lights re-emit
//! isotropically (the direction-averaged in-scattered radiance), and the multiply-scattered
//! light is seen as isotropic — the first moment kept for single scattering is dropped from
//! the second order on. Measured on the dense bundled frame at 32×24 (8 passes, l_min_ms 1,
//! against the path tracer with the same g): g = 0 3.3%, g = 0.5 4.8% luminance relative RMSE
//! (mean +0.8%), single scattering alone at g = 0.5 3.7% against one path-traced order.

use std::time::Instant;

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;

use super::illumination_cache::IlluminationCache;
use super::lattice_plan::LatticePlan;
use super::light_source::LightSource;
use crate::grid::{local_coord, IndexPoint, SparseGrid, BLOCK_VOXELS};
use crate::lgh::{HierarchySettings, LightHierarchy, QueryParams, MAX_TOP_LEVEL};
use crate::lights::{scattered_lights, scattered_vertex_lights};
use crate::medium::Medium;
use crate::scene::{LightingSettings, SecondaryLights};
use crate::shadow::{FilteredDensity, ShadowSettings, ShadowedLighting};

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
    /// `lighting.lattice_ms`.
    pub lattice: f32,
    /// σt per unit density when coarse lattices leave the last stretch of each shadow to the
    /// voxels (`lighting.near_shadow_ms`).
    pub near_shadow: Option<f32>,
    /// After the last pass, the remaining orders as a geometric series (`tail_factor`).
    pub tail: bool,
    /// Secondary lights at the vertices of level ℓmin_ms (`lighting.lights_ms = "vertices"`).
    pub vertex_lights: bool,
    pub shadows: ShadowSettings,
}

impl MultipleScatteringSettings {
    /// The passes' settings from the scene's `[lighting]` keys (the `*_ms` keys and those the
    /// passes share with single scattering): the one place they are lowered. `first_ms` is the
    /// passes' first level in the density's voxel levels (the pipeline raises `l_min_ms` to the
    /// single scattering's first level and caps it at the level the smoke spans); on a coarse
    /// cache the passes count their levels from that cache's grid, `cache_shift` levels up.
    /// σt per unit density is `density_scale`; `luminance` weighs the channels.
    pub fn of_lighting(
        l: &LightingSettings,
        first_ms: usize,
        cache_shift: usize,
        luminance: Vec3,
        density_scale: f32,
    ) -> Self {
        MultipleScatteringSettings {
            bounces: l.bounces,
            l_min_ms: first_ms.saturating_sub(cache_shift),
            alpha: l.alpha,
            top_level: l.top_level.map(|t| t.saturating_sub(cache_shift)),
            luminance,
            lattice: l.lattice_ms,
            near_shadow: l.near_shadow_ms.then_some(density_scale),
            tail: l.tail_ms,
            vertex_lights: l.lights_ms == SecondaryLights::Vertices,
            shadows: l.shadows,
        }
    }
}

/// One pass: its secondary lights and its time.
#[derive(Debug, Clone, Copy)]
pub struct ScatteringPass {
    pub lights: usize,
    pub seconds: f64,
}

pub struct MultipleScattering {
    /// Σ over passes of the fluence per RGB channel (and the tail), on the density grid's voxels.
    fluence: Option<IlluminationCache>,
    passes: Vec<ScatteringPass>,
    tail: Vec3,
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
            origin: density.transform().voxel_centre(IVec3::ZERO),
            luminance: s.luminance,
            ..Default::default()
        };
        // The vertices' filtered density, shared by every pass.
        let vertex_level = s.l_min_ms.min(MAX_TOP_LEVEL);
        let filtered = (s.vertex_lights && vertex_level > 0)
            .then(|| FilteredDensity::build(density, vertex_level, s.shadows.filter_resolution));
        let mut passes: Vec<ScatteringPass> = Vec::with_capacity(s.bounces);
        let mut caches: Vec<IlluminationCache> = Vec::with_capacity(s.bounces);
        for bounce in 1..=s.bounces {
            let t = Instant::now();
            let previous = caches.last().unwrap_or(single);
            let fluence = |ijk| previous.fluence(ijk);
            let lights = match &filtered {
                Some(fd) => scattered_vertex_lights(
                    density,
                    fd.level_grid(vertex_level),
                    vertex_level as u32,
                    sigma_s_per_density,
                    fluence,
                ),
                None => scattered_lights(density, sigma_s_per_density, fluence),
            };
            if lights.is_empty() {
                break;
            }
            let count = lights.len();
            // At least the lights' own top level: a shot's fixed top level (the fire's, from
            // `lighting.top_level`) must not cut the secondary lights' hierarchy short, so a shot's
            // frame and the same frame alone agree.
            let natural = LightHierarchy::natural_top_level(&lights, h);
            let hs = HierarchySettings { top_level: Some(s.top_level.map_or(natural, |t| t.max(natural))), ..hs };
            let hierarchy = LightHierarchy::build(lights, h, &hs);
            let top = hierarchy.top_level();
            let params = QueryParams { alpha: s.alpha, l_min: s.l_min_ms.min(top) };
            let shadowed = ShadowedLighting::build(&hierarchy, medium, params, s.shadows, &|_, _| {});
            let plan = LatticePlan::smooth(params.l_min..=top, h, h, s.lattice, s.near_shadow);
            let cache = IlluminationCache::build(density, &LightSource::Lgh(&shadowed), &plan, false, None, &|d, n| {
                progress(bounce, d, n)
            });
            caches.push(cache);
            passes.push(ScatteringPass { lights: count, seconds: t.elapsed().as_secs_f64() });
        }
        let tail = match (s.tail, caches.len()) {
            (true, n) if n > 0 => {
                let before = if n > 1 { &caches[n - 2] } else { single };
                tail_factor(density, medium.albedo(), before, &caches[n - 1])
            }
            _ => Vec3::ZERO,
        };
        MultipleScattering { fluence: sum_fluence(density, &caches, tail), passes, tail }
    }

    /// The index space the passes' fluence is stored in (the grid they were built on).
    pub fn transform(&self) -> Option<&crate::grid::GridTransform> {
        self.fluence.as_ref().map(IlluminationCache::transform)
    }

    pub fn passes(&self) -> &[ScatteringPass] {
        &self.passes
    }

    /// r/(1 − r) per RGB channel: the remaining orders' fluence as a multiple of the last
    /// pass's (0: no tail).
    pub fn tail(&self) -> Vec3 {
        self.tail
    }

    /// The summed fluence's three planes (R, G, B; always isotropic, see
    /// [`IlluminationCache::isotropic_planes`]), if any pass ran.
    pub fn fluence_planes(&self) -> Option<&[SparseGrid; 3]> {
        self.fluence.as_ref().and_then(IlluminationCache::isotropic_planes)
    }

    /// In-scattered radiance per unit σs of every pass at index point `p` of the grid the
    /// passes were built on ([`transform`](Self::transform)):
    /// F/(4π), isotropic (see the module docs).
    #[inline]
    pub fn in_scattered(&self, p: IndexPoint) -> Vec3 {
        match &self.fluence {
            Some(f) => f.in_scattered(p, Vec3::ZERO, 0.0),
            None => Vec3::ZERO,
        }
    }
}

/// Where the passes are known to miss light (issue 20's sweep, `tests/it/multiple_scattering.rs`:
/// mantaflow64 frame 12 against the path tracer, mean luminance LGH / path tracer): `tau` is the
/// densest voxel's optical depth across itself (σt·h) and `albedo` the largest channel's. Light
/// passed on between cells that are opaque within themselves is lost by the centre-to-centre
/// transport: at albedo 1, τ 1 → 0.87, τ 2.5 → 0.69, τ 64 → 0.28; at albedo 0.5–0.8 the smoke
/// absorbs most of it and only τ 64 errs (0.90–0.91). `None` where the passes held the sweep's
/// few-per-cent bound (albedo below 0.95 up to τ 2.5, any albedo up to τ ≈ 0.4).
pub fn thick_smoke_shortfall(tau: f32, albedo: f32) -> Option<String> {
    let measured = if albedo >= 0.95 && tau >= 1.0 {
        "at albedo 1 the image's mean was 13% low at τ 1, 31% at 2.5 and 72% at 64"
    } else if albedo > 0.0 && tau >= 30.0 {
        "the image's mean was 9-10% low at τ 64 (albedo 0.5-0.8)"
    } else {
        return None;
    };
    Some(format!(
        "the densest voxels are optically thick (σt·h = {tau:.1}) and scatter up to {albedo:.2} of the light they stop: \
         multiple scattering misses light passed on between such cells ({measured}, against the path \
         tracer); render.method = \"pathtrace\" renders it unbiased"
    ))
}

/// Largest per-pass energy ratio the tail extrapolates with (r/(1 − r) ≤ 9).
const MAX_TAIL_RATIO: f64 = 0.9;

/// The geometric tail of the orders after the last pass, per RGB channel: with r the ratio of
/// the light the last pass's fluence scatters to the light the one before scattered (Σ over
/// voxels of ρ·F, ρ the density), the orders left sum to F_last · r/(1 − r). Returns
/// r/(1 − r). Each order scatters at most the albedo's share of what the order before
/// scattered (the rest is absorbed or leaves the medium), so r is bounded by the channel's
/// albedo as well as by `MAX_TAIL_RATIO`: the tail can never turn a gain into a blow-up.
fn tail_factor(density: &SparseGrid, albedo: Vec3, before: &IlluminationCache, last: &IlluminationCache) -> Vec3 {
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    let (p_before, p_last) = origins
        .par_iter()
        .map(|&o| {
            let (mut a, mut b) = (DVec3::ZERO, DVec3::ZERO);
            for i in 0..BLOCK_VOXELS {
                let ijk = o + local_coord(i);
                let rho = density.value(ijk) as f64;
                if rho > 0.0 {
                    a += before.fluence(ijk).as_dvec3() * rho;
                    b += last.fluence(ijk).as_dvec3() * rho;
                }
            }
            (a, b)
        })
        .reduce(|| (DVec3::ZERO, DVec3::ZERO), |x, y| (x.0 + y.0, x.1 + y.1));
    let mut factor = Vec3::ZERO;
    for c in 0..3 {
        if p_before[c] > 0.0 {
            let cap = MAX_TAIL_RATIO.min(albedo[c] as f64);
            let r = (p_last[c] / p_before[c]).clamp(0.0, cap);
            factor[c] = (r / (1.0 - r)) as f32;
        }
    }
    factor
}

/// Σ of the caches' fluence at every voxel of `density`'s blocks, in pass order (so that one
/// more pass never lowers a voxel), plus `tail` × the last pass's, as one isotropic cache on
/// its index space; `None` without passes.
fn sum_fluence(density: &SparseGrid, caches: &[IlluminationCache], tail: Vec3) -> Option<IlluminationCache> {
    let last = caches.last()?;
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    let blocks: Vec<(IVec3, Vec<Vec<f32>>)> = origins
        .par_iter()
        .map(|&o| {
            let mut planes = vec![vec![0.0f32; BLOCK_VOXELS]; 3];
            for i in 0..BLOCK_VOXELS {
                let ijk = o + local_coord(i);
                let mut f = Vec3::ZERO;
                for c in caches {
                    f += c.fluence(ijk);
                }
                if tail != Vec3::ZERO {
                    f += last.fluence(ijk) * tail;
                }
                for k in 0..3 {
                    planes[k][i] = f[k];
                }
            }
            (o, planes)
        })
        .collect();
    Some(IlluminationCache::from_fluence(*density.transform(), blocks))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule follows the sweep's measurements: the thick, near-white looks that missed the
    /// bound warn; the looks that held it (the bundled dense frame: τ ≈ 0.25, albedo 0.8;
    /// mantaflow64 ×40 at albedo 0.8: τ 2.5) do not.
    #[test]
    fn thick_near_white_smoke_is_warned_where_the_sweep_missed() {
        for (tau, albedo) in [(1.0, 1.0), (2.5, 1.0), (64.0, 1.0), (64.0, 0.8), (64.0, 0.5)] {
            let m = thick_smoke_shortfall(tau, albedo);
            assert!(m.as_deref().is_some_and(|m| m.contains("pathtrace")), "τ {tau}, albedo {albedo}: {m:?}");
        }
        for (tau, albedo) in [(0.25, 0.8), (2.5, 0.8), (16.0, 0.5), (0.4, 1.0), (64.0, 0.0)] {
            assert_eq!(thick_smoke_shortfall(tau, albedo), None, "τ {tau}, albedo {albedo}");
        }
    }
    use crate::grid::GridTransform;

    fn uniform_cache(t: GridTransform, f: f32) -> IlluminationCache {
        IlluminationCache::from_fluence(t, vec![(IVec3::ZERO, vec![vec![f; BLOCK_VOXELS]; 3])])
    }

    /// A pass scattering half the light of the one before leaves orders summing to as much as
    /// the last pass (r/(1 − r) = 1); density weights the ratio; the ratio is capped at 0.9 and
    /// at each channel's albedo (no order scatters more than that share of the one before).
    #[test]
    fn the_tail_is_the_geometric_series_of_the_last_ratio() {
        let t = GridTransform::uniform(0.1);
        let density = SparseGrid::from_blocks("density", 0.0, t, vec![(IVec3::ZERO, vec![2.0; BLOCK_VOXELS])]);
        let white = Vec3::ONE;
        let (one, half) = (uniform_cache(t, 1.0), uniform_cache(t, 0.5));
        assert!((tail_factor(&density, white, &one, &half) - Vec3::ONE).abs().max_element() < 1e-6);
        assert!(
            (tail_factor(&density, white, &one, &uniform_cache(t, 0.2)) - Vec3::splat(0.25)).abs().max_element() < 1e-6
        );
        assert!(
            (tail_factor(&density, white, &half, &one) - Vec3::splat(9.0)).abs().max_element() < 1e-4,
            "capped at r = 0.9"
        );
        // A pass that gained light (r = 2) is extrapolated with the albedo's ratio at most.
        let albedo = Vec3::new(0.8, 0.5, 0.0);
        let capped = tail_factor(&density, albedo, &half, &one);
        assert!((capped - Vec3::new(4.0, 1.0, 0.0)).abs().max_element() < 1e-4, "{capped}");
        assert_eq!(tail_factor(&density, white, &uniform_cache(t, 0.0), &one), Vec3::ZERO);
        let summed = sum_fluence(&density, &[uniform_cache(t, 1.0), uniform_cache(t, 0.5)], Vec3::ONE).unwrap();
        assert!((summed.fluence(IVec3::new(3, 4, 5)).x - 2.0).abs() < 1e-6);
    }
}
