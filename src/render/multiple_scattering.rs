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
//! level ℓmin_ms, with the Eq. 3 blend there (r_0 replaced by r_ℓmin_ms), which rises with the
//! single scattering's first level when `lighting.levels` raises that (the pipeline,
//! `LightingSettings::first_level_ms`). The secondary light is smooth, so every level, the
//! first included, is evaluated on a lattice (`lighting.lattice_ms`, default 1: each level's
//! own spacing, in thick smoke twice it, [`thin_lattice_weight`]) and interpolated, without
//! the near shadow (`lighting.near_shadow_ms`: measured, it costs more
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
//! **Energy balance** (`lighting.balance_ms`, default on): in cells a mean free path thick
//! and more, the centre-to-centre transport loses light a pass should have passed on (2–9%
//! of each pass on mantaflow64 frame 12 ×8–×40), and the losses compound over the orders.
//! Energy conservation says what a pass must stop in the smoke: its lights' power less what
//! leaves the smoke, Σ 4π·I·(1 − e), e the escape of each light's footprint (the exact
//! transmittance to the edge of the volume along 32 directions, from the 8 points that match
//! the footprint's spread, `shadow::footprint_escape`; found once per light position, a voxel
//! a step). Each pass's fluence is scaled per RGB channel so that the light it stops,
//! Σ σt·F·ΔV, is that ([`balance_factor`]) — one factor a pass for the whole frame, so light
//! lost in one region is restored over all of it. It is applied where it was measured to help
//! ([`balance_weight`]: densest cell's σt·h from 0.5 to 8); thinner smoke is left bit for bit.
//!
//! **Tail** (`lighting.tail_ms`, default on): after the last pass, the orders left are taken
//! as a geometric series, F_last · r/(1 − r) per voxel and RGB channel, r the ratio of the
//! light the last pass's fluence scatters to the light the pass before scattered, capped at
//! 0.9 and at the channel's albedo (measured on the dense frame: 2 passes + tail err as 8
//! passes without; `benches/multiple_scattering.rs`). Without it, N passes are exactly orders
//! 2 … N + 1 and one more pass never lowers a voxel.
//!
//! **Diffusion tail** (`lighting.diffusion_ms`, default on): in thick, nearly white smoke
//! each order loses only a few per cent and the ratio between orders grows for hundreds of
//! them (mantaflow64 frame 12 ×40 at albedo 1: orders 2–9 within 1.5% of the path tracer's,
//! then 0.84, 0.62 and 0.34 of its light over orders 10–17, 18–33 and 34–65), which the
//! geometric series of the first orders' ratio cannot follow. There the remaining orders are
//! solved as flux-limited diffusion over the voxels (`DiffusionTail`), blended with the series
//! by [`diffusion_weight`] (the series' ratio, the albedo, and cells not opaque).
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
use rustc_hash::FxHashMap;

use super::diffusion_tail::DiffusionTail;
use super::illumination_cache::IlluminationCache;
use super::lattice_plan::{LatticeFractions, LatticePlan};
use super::light_source::LightSource;
use crate::grid::{floor_ivec3, local_coord, IndexPoint, SparseGrid, BLOCK_VOXELS};
use crate::lgh::{HierarchySettings, LightHierarchy, QueryParams, MAX_TOP_LEVEL};
use crate::lights::{scattered_lights, scattered_vertex_lights, PointLight};
use crate::medium::Medium;
use crate::scene::{LightingSettings, SecondaryLights};
use crate::shadow::{footprint_escape, sphere_directions, FilteredDensity, ShadowSettings, ShadowedLighting};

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
    /// Each pass's energy balanced against its lights' escape in thick smoke
    /// (`lighting.balance_ms`, [`balance_weight`]).
    pub balance: bool,
    /// With `tail`, the orders after the last pass solved as diffusion where the smoke is
    /// thick and nearly white (`lighting.diffusion_ms`, [`diffusion_weight`]).
    pub diffusion: bool,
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
            balance: l.balance_ms,
            diffusion: l.diffusion_ms,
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
        // The energy balance where cells are optically thick; its escapes only where it applies.
        let tau = densest_cell_depth(density, medium.settings.density_scale);
        let balance = if s.balance { balance_weight(tau) } else { 0.0 };
        let light_level = if filtered.is_some() { vertex_level } else { 0 };
        let mut escapes = (balance > 0.0).then(|| LightEscapes::new(density, medium, footprint_spread(h, light_level)));
        let mut passes: Vec<ScatteringPass> = Vec::with_capacity(s.bounces);
        // Each pass's cache and the factor its fluence is read with.
        let mut caches: Vec<(IlluminationCache, Vec3)> = Vec::with_capacity(s.bounces);
        for bounce in 1..=s.bounces {
            let t = Instant::now();
            let (previous, scale) = caches.last().map_or((single, Vec3::ONE), |(c, k)| (c, *k));
            let fluence = |ijk| previous.fluence(ijk) * scale;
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
            // What the lights do not lose out of the smoke, before they move into the hierarchy.
            let kept = escapes.as_mut().map(|e| e.kept_power(&lights));
            // At least the lights' own top level: a shot's fixed top level (the fire's, from
            // `lighting.top_level`) must not cut the secondary lights' hierarchy short, so a shot's
            // frame and the same frame alone agree.
            let natural = LightHierarchy::natural_top_level(&lights, h);
            let hs = HierarchySettings { top_level: Some(s.top_level.map_or(natural, |t| t.max(natural))), ..hs };
            let hierarchy = LightHierarchy::build(lights, h, &hs);
            let top = hierarchy.top_level();
            let params = QueryParams { alpha: s.alpha, l_min: s.l_min_ms.min(top) };
            let shadowed = ShadowedLighting::build(&hierarchy, medium, params, s.shadows, &|_, _| {});
            let plan =
                LatticePlan::smooth(params.l_min..=top, h, h, LatticeFractions::uniform(s.lattice), s.near_shadow);
            let cache = IlluminationCache::build(density, &LightSource::Lgh(&shadowed), &plan, false, None, &|d, n| {
                progress(bounce, d, n)
            });
            let factor = match kept {
                Some(kept) => {
                    let stopped = density_weighted_fluence(density, &cache)
                        * (medium.settings.density_scale as f64 * density.transform().voxel_volume() as f64);
                    balance_factor(kept, stopped, balance)
                }
                None => Vec3::ONE,
            };
            caches.push((cache, factor));
            passes.push(ScatteringPass { lights: count, seconds: t.elapsed().as_secs_f64() });
        }
        let tail = match (s.tail, caches.len()) {
            (true, n) if n > 0 => {
                let before = if n > 1 { (&caches[n - 2].0, caches[n - 2].1) } else { (single, Vec3::ONE) };
                tail_factor(density, medium.albedo(), before, (&caches[n - 1].0, caches[n - 1].1))
            }
            _ => Vec3::ZERO,
        };
        // Where the geometric tail cannot follow the orders (thick, nearly white smoke), the
        // diffusion solve takes over from it.
        let weight = if s.diffusion { diffusion_weight(tail, tau, medium.albedo()) } else { Vec3::ZERO };
        let diffusion = caches.last().filter(|_| weight != Vec3::ZERO).map(|(last, k)| {
            let source = |ijk| last.fluence(ijk) * *k * sigma_s_per_density * density.value(ijk).max(0.0);
            (DiffusionTail::solve(density, medium.settings.density_scale, medium.albedo(), &source), weight)
        });
        MultipleScattering { fluence: sum_fluence(density, &caches, tail, diffusion.as_ref()), passes, tail }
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

    /// `w`·`thin` + (1 − `w`)·`thick` per voxel of `density` (the grid both were built on): the
    /// passes on the two lattices of [`thin_lattice_weight`]'s band, blended so that a frame
    /// whose smoke thickens changes gradually. Both passes' times are kept, thin first.
    pub fn blended(density: &SparseGrid, thin: Self, thick: Self, w: f32) -> Self {
        let tail = thin.tail * w + thick.tail * (1.0 - w);
        let passes = thin.passes.into_iter().chain(thick.passes).collect();
        let fluence = match (&thin.fluence, &thick.fluence) {
            (None, None) => None,
            (a, b) => {
                let at = |c: &Option<IlluminationCache>, ijk| c.as_ref().map_or(Vec3::ZERO, |c| c.fluence(ijk));
                Some(fluence_on_blocks(density, |_, _, ijk| at(a, ijk) * w + at(b, ijk) * (1.0 - w)))
            }
        };
        MultipleScattering { fluence, passes, tail }
    }
}

/// The share of the passes evaluated on `lighting.lattice_ms` rather than on twice it, from
/// the densest cell's σt·h `tau` on the passes' grid: 1 up to τ 0.5, 0 from τ 1, smooth
/// between — the complement of the energy balance's rise ([`balance_weight`]). Thin smoke
/// (every shared cache at the looks the evaluation uses: res-128 dense τ 0.17, res-256 0.10)
/// follows the light of a level best on a lattice of its own spacing (res-128 frame 16 dense
/// against the converged path tracer at 64×48: 2.20% → 1.68%); where cells are a mean free
/// path thick and more, the balance, the geometric tail and the diffusion tail were fitted
/// to the passes on twice that spacing, and on their own spacing the passes gain light
/// (mantaflow64 frame 12 ×1000, albedo 0.8: 1.061 of the path tracer against 0.871;
/// `benches/RESULTS.md`).
pub fn thin_lattice_weight(tau: f32) -> f32 {
    // NaN (no density) takes the thin lattice, as it takes no balance.
    1.0 - smoothstep(0.5, 1.0, tau)
}

/// The optical depth σt·h across the densest voxel of `density` (the grid the passes live on),
/// σt = density × `density_scale`: what the energy balance ([`balance_weight`]) and the
/// thick-smoke warning ([`thick_smoke_shortfall`]) go by.
pub fn densest_cell_depth(density: &SparseGrid, density_scale: f32) -> f32 {
    density.max_value() * density_scale * density.transform().voxel_size().max_element()
}

/// Where the passes are known to miss light (issue 20's sweep, `tests/it/multiple_scattering.rs`,
/// and `opaque_nearly_white_smoke_keeps_its_light`: mantaflow64 frame 12 against the path
/// tracer, mean luminance LGH / path tracer): `tau` is the densest voxel's optical depth across
/// itself (σt·h) and `albedo` the largest channel's. At albedo 1 light is passed on through
/// hundreds of orders, which the passes and the tails follow only in part: τ 1 → 0.90, τ 2.6 →
/// 0.85, τ 12.8 → 0.97, τ 26 → 0.90, τ 64 → 1.07 (against 65536 bounces; uncertain by several
/// per cent); at albedo 0.98–0.99 τ 26–64 → 0.85 (res-128 frame 16 at τ 64, albedo 0.98: 0.72);
/// at albedo 0.95 τ 1–2.5 → 0.95–0.97, τ 64 → 0.90. At albedo 0.5–0.8 the smoke absorbs most
/// of it and only τ 64 errs (0.90–0.91: the fire's voxel lights sit at the centres of cells 64
/// mean free paths thick, and the light the path tracer's fire sends from each cell's skin is
/// missed). `None` where the passes held the sweep's few-per-cent bound (albedo below 0.95 up
/// to τ 2.5, any albedo up to τ ≈ 0.4).
pub fn thick_smoke_shortfall(tau: f32, albedo: f32) -> Option<String> {
    let (missed, measured, bounces) = if albedo >= 0.95 && tau >= 1.0 {
        (
            "multiple scattering misses light passed on between such cells",
            "at albedo 1 the image's mean was 10-15% low at τ 1-2.6 and up to 10% off at τ 13-64; \
             at albedo 0.98-0.99 15-28% low at τ 26-64; at albedo 0.95 3-5% low at τ 1-2.5 and 10% at τ 64",
            ", given render.max_bounces in the thousands (1024 hold 0.45 of the light at τ 64, albedo 1)",
        )
    } else if albedo > 0.0 && tau >= 30.0 {
        (
            "the fire's lights sit at the centres of cells whose own smoke stops their light, and the \
             light their skins send out is missed",
            "the image's mean was 9-10% low at τ 64, albedo 0.5-0.8",
            "",
        )
    } else {
        return None;
    };
    Some(format!(
        "the densest voxels are optically thick (σt·h = {tau:.1}) and scatter up to {albedo:.2} of the light \
         they stop: {missed} ({measured}, against the path tracer); render.method = \"pathtrace\" renders it \
         unbiased{bounces}"
    ))
}

/// Largest per-pass energy ratio the tail extrapolates with (r/(1 − r) ≤ 9).
const MAX_TAIL_RATIO: f64 = 0.9;

/// The geometric tail of the orders after the last pass, per RGB channel: with r the ratio of
/// the light the last pass's fluence scatters to the light the one before scattered (Σ over
/// voxels of ρ·F, ρ the density; each pass's fluence read with its balance factor), the orders
/// left sum to F_last · r/(1 − r). Returns r/(1 − r). Each order scatters at most the albedo's
/// share of what the order before scattered (the rest is absorbed or leaves the medium), so r
/// is bounded by the channel's albedo as well as by `MAX_TAIL_RATIO`: the tail can never turn
/// a gain into a blow-up.
fn tail_factor(
    density: &SparseGrid,
    albedo: Vec3,
    (before, k_before): (&IlluminationCache, Vec3),
    (last, k_last): (&IlluminationCache, Vec3),
) -> Vec3 {
    let p_before = density_weighted_fluence(density, before) * k_before.as_dvec3();
    let p_last = density_weighted_fluence(density, last) * k_last.as_dvec3();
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

/// Σ over the voxels of `density` of ρ·F per RGB channel, F the fluence of `cache`: the light
/// it scatters per unit albedo, up to σ_t-per-density × ΔV (what it stops in the smoke). Summed
/// per block, the blocks in order, so it does not depend on the threads.
fn density_weighted_fluence(density: &SparseGrid, cache: &IlluminationCache) -> DVec3 {
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    let per_block: Vec<DVec3> = origins
        .par_iter()
        .map(|&o| {
            let mut sum = DVec3::ZERO;
            for i in 0..BLOCK_VOXELS {
                let ijk = o + local_coord(i);
                let rho = density.value(ijk) as f64;
                if rho > 0.0 {
                    sum += cache.fluence(ijk).as_dvec3() * rho;
                }
            }
            sum
        })
        .collect();
    per_block.into_iter().sum()
}

/// Σ of the caches' fluence (each × its balance factor) at every voxel of `density`'s blocks,
/// in pass order (so that one more pass never lowers a voxel), plus `tail` × the last pass's,
/// as one isotropic cache on its index space; `None` without passes.
fn sum_fluence(
    density: &SparseGrid,
    caches: &[(IlluminationCache, Vec3)],
    tail: Vec3,
    diffusion: Option<&(DiffusionTail, Vec3)>,
) -> Option<IlluminationCache> {
    let (last, k_last) = caches.last()?;
    Some(fluence_on_blocks(density, |n, i, ijk| {
        let mut f = Vec3::ZERO;
        for (c, k) in caches {
            f += c.fluence(ijk) * *k;
        }
        match diffusion {
            Some((d, w)) => f += last.fluence(ijk) * *k_last * tail * (Vec3::ONE - *w) + d.fluence(n, i) * *w,
            None if tail != Vec3::ZERO => f += last.fluence(ijk) * *k_last * tail,
            None => {}
        }
        f
    }))
}

/// A cache on `density`'s blocks holding `fluence(n, i, ijk)` at voxel `i` of the `n`-th block
/// (`for_each_block`'s order), index `ijk`; blocks in parallel.
fn fluence_on_blocks(density: &SparseGrid, fluence: impl Fn(usize, usize, IVec3) -> Vec3 + Sync) -> IlluminationCache {
    let mut origins = Vec::new();
    density.for_each_block(|o, _| origins.push(o));
    let blocks: Vec<(IVec3, Vec<Vec<f32>>)> = origins
        .par_iter()
        .enumerate()
        .map(|(n, &o)| {
            let mut planes = vec![vec![0.0f32; BLOCK_VOXELS]; 3];
            for i in 0..BLOCK_VOXELS {
                let f = fluence(n, i, o + local_coord(i));
                for k in 0..3 {
                    planes[k][i] = f[k];
                }
            }
            (o, planes)
        })
        .collect();
    IlluminationCache::from_fluence(*density.transform(), blocks)
}

/// How much of the energy balance a frame gets from the optical depth `tau` = σt·h across the
/// densest cell of the passes' grid: none up to 0.5, all from 1 to 3, none again from 8,
/// smoothly between — where it was measured to help (mantaflow64 frame 12 at 32×24 against the
/// path tracer, mean luminance, albedo 0.8; unbalanced → balanced in full):
/// - thin cells conserve energy already (res-128 frame 16 ×8, τ 0.25: the balance would scale
///   its passes by 0.996–1.002; ×8, τ 0.5: 0.997 → 1.002), and the balance's own estimate is
///   least sure where little of the light is stopped;
/// - from τ 1 the centre-to-centre transport loses light that the balance restores (×16, τ 1:
///   0.982 → 1.001; ×40, τ 2.5: 0.978 → 1.000; at albedo 1 0.88 → 0.91 and 0.70 → 0.75);
/// - in cells many mean free paths thick the light is born in each cell's lit skin, which the
///   footprint ([`footprint_spread`]) does not locate, and the balance overshoots the other way
///   (×100, τ 6.4: 1.009 → 0.984; ×200, τ 12.8: 0.984 → 0.947; ×1000: 0.90 → 0.84).
pub fn balance_weight(tau: f32) -> f32 {
    // NaN (no density) weighs nothing.
    smoothstep(0.5, 1.0, tau) * (1.0 - smoothstep(3.0, 8.0, tau))
}

/// How much of the tail is the diffusion solve (`DiffusionTail`) rather than the geometric
/// series, per RGB channel, from the series' own factor `tail` = r/(1 − r) (r the measured
/// ratio of the last two orders, [`tail_factor`]), the densest cell's σt·h `tau` on the passes'
/// grid and the channel's albedo: the product of a rise with r from 0.75 to 0.85 (the orders
/// after the passes outweigh them several times: a property of the smoke, not of its
/// voxels, so a finer cache of the same fire gets the same tail), a rise with the albedo from
/// 0.9 to 0.97, and a fall with `tau` from 8 to 30 except from albedo 0.98 (the fall fades
/// in below 0.98, down to 0.95; a quarter of it above 0.995, in full at 1); smooth in all
/// three, so a frame whose smoke thickens or whitens changes gradually. Measured on mantaflow64 frame 12 at 32×24
/// against the path tracer (2048 spp, 512 bounces), mean luminance and luminance relative
/// RMSE, geometric → diffusion in full:
/// - albedo 1: ×16 (r 0.80) 0.922, 48% → 0.913, 40%; ×40 (r 0.89) 0.752, 100% → 0.880, 48%;
///   ×100 (r capped at 0.9, 512 spp) 0.40, 202% → 1.000, 49%; ×4 (r 0.47) 0.998, 16.0% →
///   0.987, 17.5% — hence none below r 0.75; res-256 frame 16 ×40 at 64×48 (r capped, 256
///   spp) 0.750, 111% → 0.873, 57%;
/// - albedo 0.95: ×16 0.966, 32% → 0.945, 29%; ×40 0.951, 39% → 0.925, 35%;
/// - albedo 0.8, where the geometric tail is right: ×16 1.002, 18.6% → 0.986, 18.2%; ×40
///   1.003, 20.7% → 0.969, 21.7% — hence none below albedo 0.9;
/// - ×1000 (τ 64), albedo 0.95: 0.893 → 0.807 (the light is born in a skin much thinner than
///   a voxel, as for the balance) — hence the fall above τ 8;
/// - but not from albedo 0.98, where the geometric tail misses most of the light and the
///   solve keeps it. Measured with the camera marched a mean free path thin in opaque smoke
///   (`render::opaque_steps`), against path tracers that converge there (256 spp; 1024
///   bounces below albedo 0.995, 4096 at 0.995, 65536 at 1), the fall in full → none:
///   mantaflow64 frame 12 ×1000 albedo 0.95 0.899 → 0.788 (so the fall stays below 0.98),
///   0.995 0.673 → 0.921, albedo 1 ×1000 0.082 → 1.39, ×400 0.249 → 1.121, ×200 (τ 12.8)
///   0.898 → 0.988; res-128 frame 16 (32×24) ×3100 (τ 64) albedo 0.995 0.591 → 0.877, albedo 1
///   0.037 → 1.437, ×1200 (τ 25) 0.204 → 1.025. At albedo 1 the solve alone gains light in
///   the most opaque smoke, so a quarter of the fall is kept there: ×1000 1.065, ×400 0.903,
///   ×200 0.966; res-128 ×3100 1.087, ×1200 0.820 (the path tracers still gain light from
///   16384 to 65536 bounces at ×1000: 0.81 → 0.90 of 65536's mean at 128 spp). Before the
///   camera's steps were thin there, the fall was measured needed above 0.99 (albedo 1 ×400
///   2.1, ×1000 5.2 times path tracers at 1024 bounces, which leave most of the light out):
///   those steps read the smoke below its lit skin. At 0.98–0.99 it is 0.846 (0.98 ×400) and
///   0.845 (0.99 ×1000); res-128 ×3100 albedo 0.98 0.722.
pub fn diffusion_weight(tail: Vec3, tau: f32, albedo: Vec3) -> Vec3 {
    let fade = smoothstep(8.0, 30.0, tau);
    let mut w = Vec3::ZERO;
    for c in 0..3 {
        let r = tail[c] / (1.0 + tail[c]);
        let a = albedo[c];
        // Opaque cells keep the solve where it was measured right: from albedo 0.98, three
        // quarters of it at 1.
        let kept = smoothstep(0.95, 0.98, a) * (1.0 - 0.25 * smoothstep(0.995, 1.0, a));
        let opaque = 1.0 - fade * (1.0 - kept);
        w[c] = smoothstep(0.75, 0.85, r) * smoothstep(0.9, 0.97, a) * opaque;
    }
    w
}

/// 0 below `lo`, 1 above `hi`, 3x² − 2x³ between (0 for NaN).
fn smoothstep(lo: f32, hi: f32, v: f32) -> f32 {
    let x = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    if x.is_nan() {
        0.0
    } else {
        x * x * (3.0 - 2.0 * x)
    }
}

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
/// ([`balance_weight`]): 1 + weight·(kept/stopped − 1), 1 for a channel without light.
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

/// Directions of each secondary light's escape: enough that the escape of a power-weighted
/// sum of thousands of lights is steady to a fraction of a per cent.
const ESCAPE_DIRECTIONS: usize = 32;

/// Step of the escape rays' march, in voxels: half the exact march's cost, for an escape that
/// changes the balanced image by a fraction of a per cent.
const ESCAPE_STEP_VOXELS: f32 = 1.0;

/// Each secondary light's escape from the smoke ([`footprint_escape`] over its footprint),
/// found once per light position and kept for the later passes, whose lights sit at the same
/// vertices (or voxels).
struct LightEscapes<'m> {
    /// The medium, marched a voxel a step (`ESCAPE_STEP_VOXELS`).
    medium: Medium<'m>,
    transform: crate::grid::GridTransform,
    spread: f32,
    directions: Vec<Vec3>,
    known: FxHashMap<IVec3, f32>,
}

impl<'m> LightEscapes<'m> {
    fn new(density: &SparseGrid, medium: &Medium<'m>, spread: f32) -> Self {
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
    fn kept_power(&mut self, lights: &[PointLight]) -> DVec3 {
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

    /// The thin lattice's share: all up to τ 0.5, none from 1, the balance's complement between.
    #[test]
    fn the_thin_lattice_gives_way_where_the_balance_begins() {
        assert_eq!([0.0, 0.1, 0.5].map(thin_lattice_weight), [1.0; 3]);
        assert_eq!([1.0, 2.5, 64.0].map(thin_lattice_weight), [0.0; 3]);
        assert_eq!(thin_lattice_weight(f32::NAN), 1.0);
        let w = thin_lattice_weight(0.75);
        assert!((w - 0.5).abs() < 1e-6, "{w}");
        // Where one lattice leaves off the other (with the balance) takes over.
        for tau in [0.6f32, 0.75, 0.9] {
            assert!((thin_lattice_weight(tau) + balance_weight(tau) - 1.0).abs() < 1e-6);
        }
    }

    /// The balance's weight: none in thin cells (up to τ 0.5) and in cells many mean free paths
    /// thick (from τ 8), all from 1 to 3; continuous and within [0, 1] everywhere (a frame whose
    /// densest cell thickens from one frame to the next changes its lighting smoothly).
    #[test]
    fn balance_weight_is_one_between_thin_and_opaque_cells() {
        for tau in [0.0, 0.25, 0.5, 8.0, 64.0, f32::INFINITY] {
            assert_eq!(balance_weight(tau), 0.0, "τ {tau}");
        }
        for tau in [1.0, 2.0, 3.0] {
            assert_eq!(balance_weight(tau), 1.0, "τ {tau}");
        }
        let mut prev = 0.0;
        for i in 1..=1000 {
            let w = balance_weight(i as f32 * 0.01);
            assert!((0.0..=1.0).contains(&w) && (w - prev).abs() < 0.04, "τ {}: {w} after {prev}", i as f32 * 0.01);
            prev = w;
        }
        assert_eq!(balance_weight(f32::NAN), 0.0);
    }

    /// The diffusion tail's share: none below albedo 0.9, where the orders after the passes
    /// are few (r ≤ 0.75, r/(1 − r) = 3) or in cells opaque within a voxel (τ ≥ 30) below
    /// albedo 0.95; all of it from albedo 0.97 and r 0.85 up to τ 8, and in opaque cells from
    /// albedo 0.98 (three quarters at 1); per channel; continuous in each.
    #[test]
    fn the_diffusion_tail_takes_over_in_thick_white_smoke_only() {
        let long = Vec3::splat(9.0); // r 0.9
        for (tail, tau, a) in [
            (long, 2.0, 0.9),
            (long, 2.0, 0.5),
            (Vec3::splat(3.0), 0.5, 1.0),
            (Vec3::splat(0.2), 0.06, 1.0),
            (long, 30.0, 0.95),
            (Vec3::ZERO, 2.0, 1.0),
            (long, 2.0, f32::NAN),
            (Vec3::splat(f32::NAN), 2.0, 1.0),
        ] {
            assert_eq!(diffusion_weight(tail, tau, Vec3::splat(a)), Vec3::ZERO, "{tail} τ {tau}, albedo {a}");
        }
        for tau in [0.0, 0.5, 2.5, 8.0] {
            let w = diffusion_weight(long, tau, Vec3::new(1.0, 0.97, 0.8));
            assert_eq!(w, Vec3::new(1.0, 1.0, 0.0), "τ {tau}");
        }
        // Opaque cells (τ 64) keep the solve from albedo 0.98, three quarters of it at 1,
        // continuously.
        let opaque = |a: f32| diffusion_weight(long, 64.0, Vec3::splat(a)).x;
        let kept = (opaque(0.95), opaque(0.98), opaque(0.99), opaque(0.995), opaque(1.0));
        assert_eq!(kept, (0.0, 1.0, 1.0, 1.0, 0.75));
        for i in 0..10000 {
            let a = 0.9 + 0.1 * i as f32 / 10000.0;
            assert!((opaque(a + 1e-5) - opaque(a)).abs() < 0.01, "albedo {a}");
        }
        let (mut prev_tau, mut prev_r, mut prev_a) = (1.0, 0.0, 0.0);
        for i in 0..=4000 {
            let x = i as f32 / 4000.0;
            let w_tau = diffusion_weight(long, 40.0 * x, Vec3::ONE).x;
            let w_r = diffusion_weight(Vec3::splat(x / (1.0 - x).max(1e-6)), 2.0, Vec3::ONE).x;
            let w_a = diffusion_weight(long, 2.0, Vec3::splat(x)).x;
            for (w, prev, rising) in [(w_tau, prev_tau, false), (w_r, prev_r, true), (w_a, prev_a, true)] {
                assert!((0.0..=1.0).contains(&w) && (w - prev).abs() < 0.01, "{x}: {w} after {prev}");
                assert!(if rising { w >= prev } else { w <= prev }, "{x}: {w} after {prev}");
            }
            (prev_tau, prev_r, prev_a) = (w_tau, w_r, w_a);
        }
    }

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
        assert!(
            (tail_factor(&density, white, (&one, Vec3::ONE), (&half, Vec3::ONE)) - Vec3::ONE).abs().max_element()
                < 1e-6
        );
        assert!(
            (tail_factor(&density, white, (&one, Vec3::ONE), (&uniform_cache(t, 0.2), Vec3::ONE)) - Vec3::splat(0.25))
                .abs()
                .max_element()
                < 1e-6
        );
        assert!(
            (tail_factor(&density, white, (&half, Vec3::ONE), (&one, Vec3::ONE)) - Vec3::splat(9.0))
                .abs()
                .max_element()
                < 1e-4,
            "capped at r = 0.9"
        );
        // A pass that gained light (r = 2) is extrapolated with the albedo's ratio at most.
        let albedo = Vec3::new(0.8, 0.5, 0.0);
        let capped = tail_factor(&density, albedo, (&half, Vec3::ONE), (&one, Vec3::ONE));
        assert!((capped - Vec3::new(4.0, 1.0, 0.0)).abs().max_element() < 1e-4, "{capped}");
        assert_eq!(tail_factor(&density, white, (&uniform_cache(t, 0.0), Vec3::ONE), (&one, Vec3::ONE)), Vec3::ZERO);
        let summed = sum_fluence(
            &density,
            &[(uniform_cache(t, 1.0), Vec3::ONE), (uniform_cache(t, 0.5), Vec3::ONE)],
            Vec3::ONE,
            None,
        )
        .unwrap();
        assert!((summed.fluence(IVec3::new(3, 4, 5)).x - 2.0).abs() < 1e-6);
    }
}
