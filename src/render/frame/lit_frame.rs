//! [`LitFrame`]: the medium of an `lgh` or `reference` frame lit, stage by stage, as its plan
//! says — the hierarchy (from the level-0 lights), its shadows through the filtered density or
//! the exact twin, the illumination cache on the density's voxels or its filtered first level,
//! and the multiple-scattering passes — handed to the camera march (`render`) or to the bake.

use std::time::Instant;

use glam::Vec3;

use crate::error::Error;
use crate::grid::SparseGrid;
use crate::lgh::{HierarchySettings, LightHierarchy, QueryParams};
use crate::lights::PointLight;
use crate::medium::Medium;
use crate::render::frame::frame_cost::{shadow_map_bytes, FrameCost};
use crate::render::frame::frame_plan::{LghPlan, MethodPlan, PassesPlan, RenderPlan};
use crate::render::frame::pipeline::{MethodSetup, StageTimings};
use crate::render::lighting::illumination_cache::IlluminationCache;
use crate::render::lighting::lattice_plan::{LatticeFractions, LatticePlan, Refinement};
use crate::render::lighting::light_source::LightSource;
use crate::render::march::integrator::Lighting;
use crate::render::observer::Progress;
use crate::render::scattering::multiple_scattering::{MultipleScattering, MultipleScatteringSettings};
use crate::render::scattering::thick_smoke::{
    coarse_first_level_in_thick_smoke, densest_cell_depth, fitted_passes_in_thick_smoke, thick_smoke_shortfall,
    thin_lattice_weight,
};
use crate::shadow::{ExactShadowedTwin, ShadowedLighting};

/// What the camera march of an `lgh` or `reference` frame reads: the medium, its emission and
/// its lighting (cache or per sample, and the passes), with the frame's stage times so far.
pub struct LitFrame<'b> {
    pub plan: &'b RenderPlan<'b>,
    pub progress: Progress<'b>,
    pub lighting: Lighting<'b>,
    pub multiple: Option<&'b MultipleScattering>,
    /// Where the single scattering's light comes from (the surfaces read it too).
    pub source: Option<LightSource<'b>>,
    pub lights: usize,
    pub cache_voxels: usize,
    pub timings: StageTimings,
}

impl LitFrame<'_> {
    /// Whether anything lights the medium.
    pub fn scatters(&self) -> bool {
        !matches!(self.lighting, Lighting::None) || self.multiple.is_some()
    }

    /// In-scattered radiance per unit σs at world point `x` for the isotropic phase function
    /// (F/(4π) of single and multiple scattering), read as the march reads it.
    pub fn in_scattered_isotropic(&self, x: Vec3) -> Vec3 {
        let single = match self.lighting {
            Lighting::None => Vec3::ZERO,
            Lighting::PerSample(src) => src.in_scattered(x, Vec3::Z, 0.0),
            Lighting::Cache(c) => c.in_scattered(c.transform().index_from_world(x), Vec3::Z, 0.0),
        };
        let multiple = match (self.multiple, self.multiple.and_then(MultipleScattering::transform)) {
            (Some(m), Some(t)) => m.in_scattered(t.index_from_world(x)),
            _ => Vec3::ZERO,
        };
        single + multiple
    }
}

/// The hierarchy's first level and the fire's top level.
#[derive(Debug, Clone, Copy, Default)]
pub struct Levels {
    /// The first level that lights the medium (`LevelPolicy::first_level`).
    pub first: usize,
    /// The fire's top level (`LevelPolicy::fire_level`).
    pub fire: usize,
}

/// `lgh` and `reference` up to the camera: the hierarchy with its shadows (or the exact twin),
/// the illumination cache and the multiple-scattering passes (`lgh`), handed to `then`. With
/// `for_camera`, a `reference` evaluates its cache only where the camera march reads it
/// (`camera_reads`).
pub fn light_marched<R>(
    f: MethodSetup<'_>,
    camera_reads: Option<&dyn Fn(&SparseGrid) -> crate::grid::VoxelSet>,
    then: impl for<'b> FnOnce(LitFrame<'b>) -> Result<R, Error>,
) -> Result<R, Error> {
    let MethodSetup { plan, grids, progress, lights, h0, cost, mut timings, .. } = f;
    let scattering = plan.scatters && !lights.is_empty();
    // The fire lights the surfaces whether or not the smoke scatters.
    let lights_surfaces = plan.surfaces.is_some() && !lights.is_empty();
    let light_count = lights.len();
    let lgh = plan.lgh().filter(|_| scattering || lights_surfaces);
    let (hierarchy, levels, lights) =
        hierarchy_stage(plan, lgh, (lights, h0), &cost, scattering, &mut timings, progress)?;

    let t = Instant::now();
    let shadowed = match (&hierarchy, lgh) {
        (Some(h), Some(lgh)) => Some(build_shadows(plan, lgh, h, levels.first, progress)),
        _ => None,
    };
    split_shadow_time(&mut timings, shadowed.as_ref(), t.elapsed().as_secs_f64());

    let reference = matches!(plan.method, MethodPlan::Reference { .. });
    let twin =
        ((scattering || lights_surfaces) && reference).then(|| ExactShadowedTwin::new(&lights, &plan.medium, h0));
    let source = match (&shadowed, &twin) {
        (Some(sl), _) => Some(LightSource::Lgh(sl)),
        (None, Some(tw)) => Some(LightSource::Reference(tw)),
        _ => None,
    };

    warn_long_step(plan, progress);
    // Where the lighting is cached: the density's voxels, or the density filtered to a raised
    // first level (`lighting.coarse_cache`); the passes follow the same grid.
    let coarse = match (&shadowed, &hierarchy, lgh) {
        (Some(sl), Some(h), Some(lgh)) => coarse_cache_grid(lgh, sl, levels.first, h.top_level(), &plan.medium),
        _ => None,
    };
    let cache_medium = Medium::new(coarse.or(grids.density()), plan.medium.settings);
    // Levels of the cache grid's own voxel size below the density's (0 at the voxels).
    let cache_shift = coarse.map_or(0, |_| levels.first - 1);
    let t = Instant::now();
    // What lights the medium (the surfaces may want the source when the smoke does not scatter).
    let medium_source = source.filter(|_| scattering);
    let lit_by = (hierarchy.as_ref(), lgh, medium_source);
    let cache = illumination_cache(plan, lit_by, levels, &cache_medium, camera_reads, progress);
    timings.illumination = t.elapsed().as_secs_f64();

    let t = Instant::now();
    // `reference` is single scattering by definition (its twin); passes asked for at
    // `placement = "sample"` are not run (`SceneFile::warnings` says so once per run).
    let top = hierarchy.as_ref().map_or(levels.first, |h| h.top_level());
    let at = PassLevels { first: levels.first, top, cache_shift };
    let multiple = multiple_scattering(plan, lgh, (cache.as_ref(), &cache_medium), at, progress);
    if let Some(ms) = &multiple {
        timings.bounces = ms.passes().iter().map(|p| p.seconds).collect();
    }
    timings.multiple_scattering = t.elapsed().as_secs_f64();
    let lighting = match (&cache, medium_source) {
        (Some(c), _) => Lighting::Cache(c),
        (None, Some(src)) => Lighting::PerSample(src),
        _ => Lighting::None,
    };

    let cache_voxels = cache.as_ref().map_or(0, |c| c.voxels());
    then(LitFrame {
        plan,
        progress,
        lighting,
        multiple: multiple.as_ref(),
        source,
        lights: light_count,
        cache_voxels,
        timings,
    })
}

/// The illumination cache of the medium lit by `source` on `cache_medium`'s grid, where the
/// plan caches the lighting (`placement = "cache"`): on the lattices of the hierarchy's levels
/// (`lgh`), or every voxel (`reference`, only where the camera reads it when `camera_reads`).
fn illumination_cache(
    plan: &RenderPlan<'_>,
    (hierarchy, lgh, source): (Option<&LightHierarchy>, Option<&LghPlan>, Option<LightSource<'_>>),
    levels: Levels,
    cache_medium: &Medium<'_>,
    camera_reads: Option<&dyn Fn(&SparseGrid) -> crate::grid::VoxelSet>,
    progress: Progress<'_>,
) -> Option<IlluminationCache> {
    match (source, plan.caches_lighting(), cache_medium.density()) {
        (Some(src), true, Some(density)) => {
            let lattices = match (hierarchy, lgh) {
                (Some(h), Some(lgh)) => lattice_plan(lgh, h, levels, cache_medium),
                _ => LatticePlan::per_voxel(0..=0),
            };
            // The exact twin costs a frame's worth of shadow marches per voxel, and only the
            // camera reads its cache (it is single scattering by definition): it is evaluated
            // where the march reads it, which gives the same image.
            let reads = camera_reads.filter(|_| matches!(src, LightSource::Reference(_))).map(|reads| reads(density));
            let anisotropic = plan.medium.settings.g != 0.0;
            Some(IlluminationCache::build(density, &src, &lattices, anisotropic, reads.as_ref(), &|d, n| {
                progress.progress("illumination", d, n)
            }))
        }
        _ => None,
    }
}

/// The multiple-scattering passes of the single-scattered `cache` on `cache_medium`'s grid,
/// where the `lgh` plan has passes and the lighting is cached.
fn multiple_scattering(
    plan: &RenderPlan<'_>,
    lgh: Option<&LghPlan>,
    (cache, cache_medium): (Option<&IlluminationCache>, &Medium<'_>),
    at: PassLevels,
    progress: Progress<'_>,
) -> Option<MultipleScattering> {
    let (lgh, passes) = lgh.and_then(|lgh| lgh.passes.as_ref().map(|p| (lgh, p)))?;
    let (single, density) = (cache?, cache_medium.density()?);
    Some(run_passes(plan, lgh, passes, (density, cache_medium, single), at, progress))
}

/// The hierarchy of the level-0 `lights` where the `lgh` plan lights the medium or a surface
/// (the lights move into it; otherwise they are handed back), its levels checked and its
/// shadow maps priced against the limits.
fn hierarchy_stage(
    plan: &RenderPlan<'_>,
    lgh: Option<&LghPlan>,
    (lights, h0): (Vec<PointLight>, f32),
    cost: &FrameCost,
    scattering: bool,
    timings: &mut StageTimings,
    progress: Progress<'_>,
) -> Result<(Option<LightHierarchy>, Levels, Vec<PointLight>), Error> {
    let t = Instant::now();
    let (hierarchy, levels, lights) = match lgh {
        Some(lgh) => {
            let (h, levels) = build_hierarchy(lgh, lights, h0, plan.film.luminance, &plan.medium);
            (Some(h), levels, Vec::new())
        }
        None => (None, Levels::default(), lights),
    };
    timings.hierarchy = t.elapsed().as_secs_f64();
    if let (Some(h), Some(lgh)) = (&hierarchy, lgh) {
        warn_levels(plan, lgh, h, levels, scattering, progress);
        let mut with_maps = cost.clone();
        with_maps.memory.push(("shadow maps", shadow_map_bytes(h, &lgh.shadows)));
        plan.limits.check(&plan.what, &with_maps).map_err(Error::Refused)?;
    }

    Ok((hierarchy, levels, lights))
}

/// The hierarchy of the level-0 `lights` (voxel size `h0`) and the levels that light the
/// medium. The first level is found from the lights before they move into the hierarchy (no
/// copy of them is made: 24 bytes a light); the levels below it are never queried, so only
/// their sums are built.
fn build_hierarchy(
    lgh: &LghPlan,
    lights: Vec<PointLight>,
    h0: f32,
    luminance: Vec3,
    medium: &Medium<'_>,
) -> (LightHierarchy, Levels) {
    let hs = &lgh.hierarchy;
    let top = hs.top_level.unwrap_or_else(|| LightHierarchy::natural_top_level(&lights, h0));
    let fire = lgh.levels.fire_level(&lights, h0, luminance);
    let tau_fire = lgh.levels.fire_depth(&lights, medium, h0, luminance);
    let first = lgh.levels.first_level_thin(fire, top, tau_fire);
    let h = LightHierarchy::build(lights, h0, &HierarchySettings { stored_from: first, ..*hs });
    debug_assert_eq!(h.top_level(), top);
    (h, Levels { first, fire })
}

/// Warns of an `l_min` above the hierarchy's top level, and of a first level raised above the
/// defaults' in smoke thick enough that it darkens (`coarse_first_level_in_thick_smoke`).
fn warn_levels(
    plan: &RenderPlan<'_>,
    lgh: &LghPlan,
    h: &LightHierarchy,
    levels: Levels,
    scattering: bool,
    progress: Progress<'_>,
) {
    let what = &plan.what;
    if lgh.levels.l_min > h.top_level() {
        progress.warning(&format!(
            "{what}: lighting.l_min {} is above the hierarchy's top level {}; level {} is used alone",
            lgh.levels.l_min,
            h.top_level(),
            h.top_level()
        ));
    }
    let (default_first, keys) = lgh.levels.first_level_at_defaults(levels.fire, h.top_level());
    let tau = plan.medium.density().map_or(0.0, |d| densest_cell_depth(d, plan.medium.settings.density_scale));
    if let Some(why) = coarse_first_level_in_thick_smoke(tau, levels.first, default_first, &keys).filter(|_| scattering)
    {
        progress.warning(&format!("{what}: {why}"));
    }
}

/// The hierarchy's shadows from level `first` (filtered density, shadow maps), reaching as far
/// as the surfaces' query looks; a coarse cache's receivers end their shadows at its spacing.
fn build_shadows<'h>(
    plan: &'h RenderPlan<'_>,
    lgh: &LghPlan,
    h: &'h LightHierarchy,
    first: usize,
    progress: Progress<'_>,
) -> ShadowedLighting<'h> {
    let params = QueryParams { alpha: lgh.alpha, l_min: first };
    // Surfaces query with their own α: the maps reach as far as it looks.
    let map_alpha = plan.surfaces.as_ref().map_or(params.alpha, |s| s.query.alpha);
    let mut sl = ShadowedLighting::build_reaching(h, &plan.medium, params, lgh.shadows, map_alpha, &|d, n| {
        progress.progress("shadows", d, n)
    });
    let spacing = coarse_cache_grid(lgh, &sl, first, h.top_level(), &plan.medium)
        .map(|g| g.transform().voxel_size().max_element());
    if let Some(spacing) = spacing {
        sl.set_receiver_spacing(spacing);
    }
    sl
}

/// Splits the shadow stage's `seconds` into the filtered densities' build and the rest.
fn split_shadow_time(timings: &mut StageTimings, shadowed: Option<&ShadowedLighting<'_>>, seconds: f64) {
    if let Some(sl) = shadowed {
        // A fold from +0: f64's `sum` of no levels (a one-level hierarchy) is −0, printed "-0.00 s".
        timings.filtered_density =
            sl.filtered().map_or(0.0, |f| f.stats().iter().fold(0.0, |total, s| total + s.build_seconds));
    }
    // Two clocks: their difference may be a hair below 0.
    let shadows = seconds - timings.filtered_density;
    timings.shadows = if shadows > 0.0 { shadows } else { 0.0 };
}

/// Where the illumination cache evaluates each level of `hierarchy` from `levels.first` with
/// the fire's top level `levels.fire` (lgh.md §9, `LatticePlan`).
pub fn lattice_plan(lgh: &LghPlan, hierarchy: &LightHierarchy, levels: Levels, medium: &Medium<'_>) -> LatticePlan {
    let top = hierarchy.top_level();
    let first = levels.first;
    let k = &lgh.lattices;
    let plan = if lgh.levels.first_on_its_lattice(first, top) { LatticePlan::smooth } else { LatticePlan::new };
    plan(
        first..=top,
        hierarchy.h0(),
        medium.voxel_size(),
        LatticeFractions { fraction: k.fraction, top: k.top, far: levels.fire },
        k.near_shadow.then_some(medium.settings.density_scale),
    )
    .refined(
        (k.refine_depth > 0.0)
            .then_some(Refinement { depth: k.refine_depth, sigma_t_per_density: medium.settings.density_scale }),
    )
}

/// The grid the illumination cache and the passes are evaluated on when `lighting.coarse_cache`
/// applies: a first level ℓ ≥ 2 that `lighting.levels` raised and `first_on_lattice` put on its
/// lattice lights the medium no finer than h_ℓ, and ρ_ℓ, the density filtered to it and stored
/// at h_ℓ/2 (`FilterResolution::Reduced`), holds what that lighting needs at 1/8^(ℓ−1) of the
/// voxels. `None`: the cache stays on the density's voxels.
fn coarse_cache_grid<'a>(
    lgh: &LghPlan,
    shadowed: &'a ShadowedLighting<'_>,
    first: usize,
    top: usize,
    medium: &Medium<'_>,
) -> Option<&'a SparseGrid> {
    if !lgh.levels.coarse_cache_applies(first, top) {
        return None;
    }
    let fd = shadowed.filtered()?;
    let grid = (first <= fd.top_level()).then(|| fd.level_grid(first))?;
    // Only a reduced level is coarser than the voxels.
    (grid.transform().voxel_size().max_element() > 1.5 * medium.voxel_size()).then_some(grid)
}

/// Warns when the camera march's step is longer than a quarter of the density's smallest
/// extent: the march then samples the volume a few times along a ray, and the image means
/// little.
fn warn_long_step(plan: &RenderPlan<'_>, progress: Progress<'_>) {
    let medium = &plan.medium;
    let Some((lo, hi)) = medium.density().and_then(|d| d.world_bounds()) else { return };
    let smallest = (hi - lo).min_element() / medium.voxel_size();
    let step = plan.march.step_voxels;
    if step > 0.25 * smallest {
        progress.warning(&format!(
            "{}: render.step {step} voxels is over a quarter of the volume's smallest extent ({smallest:.0} voxels): \
             the march samples it a few times along a ray",
            plan.what
        ));
    }
}

/// The levels the passes are placed by: the single scattering's first level, the hierarchy's
/// top level, and the cache grid's levels above the voxels.
#[derive(Debug, Clone, Copy)]
struct PassLevels {
    first: usize,
    top: usize,
    cache_shift: usize,
}

/// The multiple-scattering passes of `single` (the single-scattered cache on `density`, the
/// grid of `cache_medium`): the scene's in thin smoke, the fitted ones in thick smoke, blended
/// between (`thin_lattice_weight` of the densest cell's optical depth), each held to what the
/// order before scattered (warned where that bound acts).
fn run_passes(
    plan: &RenderPlan<'_>,
    lgh: &LghPlan,
    passes: &PassesPlan,
    (density, cache_medium, single): (&SparseGrid, &Medium<'_>, &IlluminationCache),
    at: PassLevels,
    progress: Progress<'_>,
) -> MultipleScattering {
    let what = &plan.what;
    // The secondary lights fill the smoke: a first level above the level its extent spans has
    // no vertices to put them at, and there a few vertices each stand for a cell as wide as
    // half the smoke. The passes start at most one level finer.
    let smoke_level = density
        .world_bounds()
        .map_or(0, |(lo, hi)| LightHierarchy::level_spanning((hi - lo).max_element(), plan.medium.voxel_size()));
    let coarsest_ms = smoke_level.saturating_sub(1);
    // The optical depth across the densest cell of the grid the passes live on: thick smoke
    // runs them with the keys its rules were fitted to.
    let tau = densest_cell_depth(density, plan.medium.settings.density_scale);
    let w = thin_lattice_weight(tau);
    if passes.thin.l_min_ms >= smoke_level && smoke_level > 0 && w > 0.0 {
        progress.warning(&format!(
            "{what}: lighting.l_min_ms {} is at or above the level the smoke spans ({smoke_level}); the passes \
             start at level {coarsest_ms}",
            passes.thin.l_min_ms
        ));
    }
    if let Some(why) = thick_smoke_shortfall(tau, cache_medium.albedo().max_element()) {
        progress.warning(&format!("{what}: {why}"));
    }
    // The passes follow the fire as the single scattering does: `l_min_ms` rises with the
    // levels `lighting.levels` raises the first level by, never finer than the first level.
    let placed = |s: &MultipleScatteringSettings| {
        let first_ms = lgh.levels.first_level_ms(s.l_min_ms, at.first, at.top).min(coarsest_ms);
        s.at_levels(first_ms, at.cache_shift)
    };
    let (thin, thick) = (placed(&passes.thin), placed(&passes.thick));
    let run = |s: &MultipleScatteringSettings| {
        MultipleScattering::build(density, cache_medium, single, s, &|b, d, n| {
            progress.progress(&format!("multiple scattering {b}"), d, n)
        })
    };
    if let Some(why) = (w < 1.0).then(|| fitted_passes_in_thick_smoke(tau, &passes.unfitted)).flatten() {
        progress.warning(&format!("{what}: {why}"));
    }
    let ms = if w >= 1.0 {
        run(&thin)
    } else if w <= 0.0 {
        run(&thick)
    } else {
        MultipleScattering::blended(density, run(&thin), run(&thick), w)
    };
    warn_held_passes(plan, passes, &ms, progress);
    ms
}

/// Warns where a pass was held to what the order before scattered (`energy_balance::order_bound`).
fn warn_held_passes(plan: &RenderPlan<'_>, passes: &PassesPlan, ms: &MultipleScattering, progress: Progress<'_>) {
    let held = ms.passes().iter().map(|p| p.bound.min_element()).fold(1.0f32, f32::min);
    if held < 1.0 {
        let keys = &passes.unfitted;
        let with = if keys.is_empty() { String::new() } else { format!(" (with {})", keys.join(", ")) };
        progress.warning(&format!(
            "{}: a multiple-scattering pass stopped {:.3}× the light the order before scattered{with}, \
             more than energy allows; it is scaled down to that",
            plan.what,
            1.0 / held
        ));
    }
}
