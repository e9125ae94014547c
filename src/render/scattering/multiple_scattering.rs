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
//! own spacing; in thick smoke twice it whatever the scene says,
//! [`thin_lattice_weight`](crate::render::scattering::thick_smoke::thin_lattice_weight),
//! `LightingSettings::with_fitted_passes`) and interpolated, without
//! the near shadow (`lighting.near_shadow_ms`: measured, it costs more and errs more there;
//! thin smoke only). With `lighting.lights_ms = "vertices"` (default; the companion notes'
//! rule) the secondary lights sit at the vertices of level ℓmin_ms, from the density filtered
//! to that level there (one [`FilteredDensity`] for all passes) and the fluence at the vertex;
//! levels ℓmin … ℓmin_ms of their hierarchy then hold the same lights, so the query from
//! ℓmin_ms sees exactly that set with its own blend (their hierarchy reaches at least level
//! ℓmin_ms however few they are, so each lights its surroundings with its cell's near field).
//! The pipeline keeps ℓmin_ms below the level the smoke's extent spans, where a vertex or two
//! would stand for the whole smoke. `voxels` makes one light per scattering
//! voxel and lets the hierarchy sum them up to ℓmin_ms (thin smoke only). The notes also merge
//! the coarser levels of both light sets (the fire's and the secondary ones) into one
//! hierarchy: that saves a query where both are evaluated at the same points (per camera
//! sample); here each pass is its own cache of one order, summed per voxel, so a merged set
//! would re-evaluate the fire's coarse levels in every pass and mix orders into the
//! `multiple_scattering` AOV — the passes keep their own hierarchy.
//!
//! **Thick smoke**: a secondary light is light scattered throughout its cell, and the cell
//! absorbs part of it before it reaches the cell's own centre: the first level's near field
//! is attenuated inside the light's ball (`ShadowedLighting`, `shadow::self_absorption`), so a
//! pass re-absorbs at most the albedo's share of what a cell received and each pass adds less
//! than the one before at any optical thickness (`tests/it/multiple_scattering.rs` sweeps
//! density ×1…×1000 and albedo 0…1 against the path tracer).
//!
//! **Energy balance** (`lighting.balance_ms`, default on): in cells a mean free path thick
//! and more, the centre-to-centre transport loses light a pass should have passed on, and the
//! losses compound over the orders.
//! Energy conservation says what a pass must stop in the smoke: its lights' power less what
//! leaves the smoke, Σ 4π·I·(1 − e), e the escape of each light's footprint (the exact
//! transmittance to the edge of the volume along 32 directions, from the 8 points that match
//! the footprint's spread, `shadow::footprint_escape`; found once per light position, a voxel
//! a step). Each pass's fluence is scaled per RGB channel so that the light it stops,
//! Σ σt·F·ΔV, is that ([`balance_factor`](crate::render::scattering::energy_balance::balance_factor)) — one factor a pass for the whole frame, so light
//! lost in one region is restored over all of it. It is applied where it was measured to help
//! ([`balance_weight`](crate::render::scattering::thick_smoke::balance_weight): densest cell's σt·h from 0.5 to 8); thinner smoke is left bit for bit.
//!
//! **Order bound**: the light a pass stops in the smoke, Σ σt·F·ΔV, cannot exceed its lights'
//! power, the light the order before scattered, Σ σs·F_before·ΔV; so Σ ρ·F ≤ albedo·Σ ρ·F_before
//! per RGB channel. A pass of the scene's own keys beyond it (its lights carried more than the
//! order before scattered: a wrong setting; never the defaults on the shared frames) is scaled
//! to the bound ([`order_bound`](crate::render::scattering::energy_balance::order_bound)) and the pipeline warns.
//! Thick smoke's fitted passes are left to their balance: in opaque cells (σt·h ≫ 1) their
//! centre-to-centre transport stops more than that in a channel, and their tails and balance
//! were fitted to the path tracer with it.
//!
//! **Tail** (`lighting.tail_ms`, default on): after the last pass, the orders left are taken
//! as a geometric series, F_last · r/(1 − r) per voxel and RGB channel, r the ratio of the
//! light the last pass's fluence scatters to the light the pass before scattered, capped at
//! 0.9 and at the channel's albedo (a few passes and the tail err as many passes without;
//! `benches/multiple_scattering.rs`). Without it, N passes are exactly orders
//! 2 … N + 1 and one more pass never lowers a voxel.
//!
//! **Diffusion tail** (`lighting.diffusion_ms`, default on): in thick, nearly white smoke
//! each order loses only a few per cent and the ratio between orders grows for hundreds of
//! them, which the geometric series of the first orders' ratio cannot follow. There the
//! remaining orders are
//! solved as flux-limited diffusion over the voxels (`DiffusionTail`), blended with the series
//! by [`diffusion_weight`](crate::render::scattering::thick_smoke::diffusion_weight) (the series' ratio, the albedo, and cells not opaque).
//!
//! **Anisotropy** (g ≠ 0): the passes keep the fluence only: secondary lights re-emit
//! isotropically (the direction-averaged in-scattered radiance), and the multiply-scattered
//! light is seen as isotropic — the first moment kept for single scattering is dropped from
//! the second order on (against the path tracer with the same g, the error grows a little
//! with g; benches/RESULTS.md).

use std::time::Instant;

use glam::{DVec3, IVec3, Vec3};
use rayon::prelude::*;

use crate::grid::{local_coord, IndexPoint, SparseGrid, BLOCK_VOXELS};
use crate::lgh::{HierarchySettings, LightHierarchy, QueryParams, MAX_TOP_LEVEL};
use crate::lights::{scattered_lights, scattered_vertex_lights, PointLight};
use crate::medium::Medium;
use crate::render::lighting::illumination_cache::IlluminationCache;
use crate::render::lighting::lattice_plan::{LatticeFractions, LatticePlan};
use crate::render::lighting::light_source::LightSource;
use crate::render::scattering::diffusion_tail::DiffusionTail;
use crate::render::scattering::energy_balance::{balance_factor, footprint_spread, order_bound, LightEscapes};
use crate::render::scattering::thick_smoke::{balance_weight, densest_cell_depth, diffusion_weight};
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
    /// Each pass's energy balanced against its lights' escape in thick smoke
    /// (`lighting.balance_ms`, `thick_smoke::balance_weight`).
    pub balance: bool,
    /// With `tail`, the orders after the last pass solved as diffusion where the smoke is
    /// thick and nearly white (`lighting.diffusion_ms`, `thick_smoke::diffusion_weight`).
    pub diffusion: bool,
    /// Each pass held to what the order before scattered (`energy_balance::order_bound`): the
    /// passes the scene's keys set; thick smoke's fitted passes (`with_fitted_passes`) keep
    /// their balance against the path tracer.
    pub order_bound: bool,
    pub shadows: ShadowSettings,
}

impl MultipleScatteringSettings {
    /// These settings with the passes' first level `first_ms`, counted in the density's voxel
    /// levels (the pipeline raises `l_min_ms` to the single scattering's first level and caps it
    /// at the level the smoke spans): on a coarse cache the passes count their levels, and the
    /// top level, from that cache's grid, `cache_shift` levels up.
    pub fn at_levels(&self, first_ms: usize, cache_shift: usize) -> Self {
        MultipleScatteringSettings {
            l_min_ms: first_ms.saturating_sub(cache_shift),
            top_level: self.top_level.map(|t| t.saturating_sub(cache_shift)),
            ..*self
        }
    }
}

/// One pass: its secondary lights, its time, and the factor per RGB channel that held it to
/// what the order before scattered (`energy_balance::order_bound`; 1 for a pass within it).
#[derive(Debug, Clone, Copy)]
pub struct ScatteringPass {
    pub lights: usize,
    pub seconds: f64,
    pub bound: Vec3,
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
        let setup = PassSetup::new(density, medium, s);
        let mut escapes = (setup.balance > 0.0)
            .then(|| LightEscapes::new(density, medium, footprint_spread(setup.h, setup.light_level)));
        let mut passes: Vec<ScatteringPass> = Vec::with_capacity(s.bounces);
        // Each pass's cache and the factor its fluence is read with.
        let mut caches: Vec<(IlluminationCache, Vec3)> = Vec::with_capacity(s.bounces);
        // Σ ρ·F of the order before the next pass (its fluence read with its factor).
        let mut before = density_weighted_fluence(density, single);
        for bounce in 1..=s.bounces {
            let t = Instant::now();
            let (previous, scale) = caches.last().map_or((single, Vec3::ONE), |(c, k)| (c, *k));
            let lights = setup.secondary_lights(|ijk| previous.fluence(ijk) * scale);
            if lights.is_empty() {
                break;
            }
            let count = lights.len();
            // What the lights do not lose out of the smoke, before they move into the hierarchy.
            let kept = escapes.as_mut().map(|e| e.kept_power(&lights));
            let cache = setup.pass_cache(lights, &|d, n| progress(bounce, d, n));
            let scattered = density_weighted_fluence(density, &cache);
            let (factor, bound) = setup.pass_factor(kept, scattered, before);
            before = scattered * factor.as_dvec3();
            caches.push((cache, factor));
            passes.push(ScatteringPass { lights: count, seconds: t.elapsed().as_secs_f64(), bound });
        }
        let tail = match (s.tail, caches.len()) {
            (true, n) if n > 0 => {
                let before = if n > 1 { (&caches[n - 2].0, caches[n - 2].1) } else { (single, Vec3::ONE) };
                tail_factor(density, medium.albedo(), before, (&caches[n - 1].0, caches[n - 1].1))
            }
            _ => Vec3::ZERO,
        };
        let diffusion = setup.diffusion(&caches, tail);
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
    /// passes on the two lattices of `thick_smoke::thin_lattice_weight`'s band, blended so that a frame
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

/// Largest per-pass energy ratio the tail extrapolates with (r/(1 − r) ≤ 9).
const MAX_TAIL_RATIO: f64 = 0.9;

/// What every pass of one [`MultipleScattering::build`] reads: the density and medium, the
/// settings, σs per unit density (RGB), the voxel size `h` (world units), the hierarchy's
/// settings, the vertices' level and filtered density (`None`: a light per voxel), the level
/// the lights sit at, the densest cell's optical depth `tau` and the energy balance's weight.
struct PassSetup<'a, 'm> {
    density: &'a SparseGrid,
    medium: &'a Medium<'m>,
    s: &'a MultipleScatteringSettings,
    sigma_s_per_density: Vec3,
    h: f32,
    hs: HierarchySettings,
    vertex_level: usize,
    filtered: Option<FilteredDensity<'a>>,
    light_level: usize,
    tau: f32,
    balance: f32,
}

impl<'a, 'm> PassSetup<'a, 'm> {
    /// The passes' shared setup for `s` on `density` in `medium`.
    fn new(density: &'a SparseGrid, medium: &'a Medium<'m>, s: &'a MultipleScatteringSettings) -> Self {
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
        PassSetup { density, medium, s, sigma_s_per_density, h, hs, vertex_level, filtered, light_level, tau, balance }
    }

    /// A pass's secondary lights, from the order before's `fluence` at each voxel: at the
    /// vertices of the vertices' level, or one per scattering voxel.
    fn secondary_lights(&self, fluence: impl Fn(IVec3) -> Vec3) -> Vec<PointLight> {
        match &self.filtered {
            Some(fd) => scattered_vertex_lights(
                self.density,
                fd.level_grid(self.vertex_level),
                self.vertex_level as u32,
                self.sigma_s_per_density,
                fluence,
            ),
            None => scattered_lights(self.density, self.sigma_s_per_density, fluence),
        }
    }

    /// A pass's cache: `lights` in their own hierarchy, shadowed, evaluated on lattices at
    /// every voxel; `progress(done, total)` per cache block.
    fn pass_cache(&self, lights: Vec<PointLight>, progress: &(dyn Fn(usize, usize) + Sync)) -> IlluminationCache {
        let (density, medium, s, h) = (self.density, self.medium, self.s, self.h);
        // At least the lights' own top level: a shot's fixed top level (the fire's, from
        // `lighting.top_level`) must not cut the secondary lights' hierarchy short, so a shot's
        // frame and the same frame alone agree. And at least the level the lights sit at: a
        // few vertex lights (one, in smoke no wider than a cell of theirs) span fewer levels
        // than that, and a hierarchy topped below it lit with each one's near field as a
        // voxel's, its whole cell's light within a voxel's ball.
        let natural = LightHierarchy::natural_top_level(&lights, h).max(self.light_level);
        let hs = HierarchySettings { top_level: Some(s.top_level.map_or(natural, |t| t.max(natural))), ..self.hs };
        let hierarchy = LightHierarchy::build(lights, h, &hs);
        let top = hierarchy.top_level();
        let params = QueryParams { alpha: s.alpha, l_min: s.l_min_ms.min(top) };
        let shadowed = ShadowedLighting::build(&hierarchy, medium, params, s.shadows, &|_, _| {});
        let plan = LatticePlan::smooth(params.l_min..=top, h, h, LatticeFractions::uniform(s.lattice), s.near_shadow);
        IlluminationCache::build(density, &LightSource::Lgh(&shadowed), &plan, false, None, progress)
    }

    /// The factor a pass's fluence is read with (RGB) and, in it, the order bound's: the
    /// energy balance's where the lights `kept` power (`None`: no balance), from the light it
    /// stops (`scattered`, Σ ρ·F) against the order `before`'s.
    fn pass_factor(&self, kept: Option<DVec3>, scattered: DVec3, before: DVec3) -> (Vec3, Vec3) {
        let (density, medium, s) = (self.density, self.medium, self.s);
        let factor = match kept {
            Some(kept) => {
                let stopped =
                    scattered * (medium.settings.density_scale as f64 * density.transform().voxel_volume() as f64);
                balance_factor(kept, stopped, self.balance)
            }
            None => Vec3::ONE,
        };
        // No pass stops more light than the order before scattered.
        let bound =
            if s.order_bound { order_bound(before, scattered * factor.as_dvec3(), medium.albedo()) } else { Vec3::ONE };
        (factor * bound, bound)
    }

    /// The diffusion tail after the passes `caches` and its weight, where the geometric `tail`
    /// cannot follow the orders (thick, nearly white smoke; `None`: off or not needed).
    fn diffusion(&self, caches: &[(IlluminationCache, Vec3)], tail: Vec3) -> Option<(DiffusionTail, Vec3)> {
        let (density, medium) = (self.density, self.medium);
        let sigma_s_per_density = self.sigma_s_per_density;
        // Where the geometric tail cannot follow the orders (thick, nearly white smoke), the
        // diffusion solve takes over from it.
        let weight = if self.s.diffusion { diffusion_weight(tail, self.tau, medium.albedo()) } else { Vec3::ZERO };
        caches.last().filter(|_| weight != Vec3::ZERO).map(|(last, k)| {
            let source = |ijk| last.fluence(ijk) * *k * sigma_s_per_density * density.value(ijk).max(0.0);
            (DiffusionTail::solve(density, medium.settings.density_scale, medium.albedo(), &source), weight)
        })
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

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
