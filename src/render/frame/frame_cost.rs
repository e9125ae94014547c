//! [`FrameCost`]: what a frame will take, estimated before the work starts from its plan and
//! the loaded grids' sizes — peak memory by structure and seconds by stage — and the
//! [`Limits`] a run refuses to exceed (with the numbers, before any work), so that a typo such
//! as `spp = 4294967295` or `step = 1e-9`, or a cache with a billion active voxels, is a clear
//! refusal rather than hours of work or a crash. The constants are measured on this project's
//! 2-core benchmark machine (`cargo bench --bench render`) and err on the high side.

use glam::Vec3;

use crate::grid::box_corners;
use crate::lgh::{LightHierarchy, MAX_TOP_LEVEL};
use crate::render::frame::frame_plan::{LghPlan, MethodPlan, RenderPlan};
use crate::render::scattering::thick_smoke::densest_cell_depth;
use crate::shadow::{ExactShadowedTwin, ShadowSettings};
use crate::volume::{FrameGrids, GridRole};

/// Bytes per pixel at the render's peak: the image planes (beauty, AOVs, depth: 44 bytes) and
/// the per-tile samples they are gathered from (52 bytes).
const IMAGE_BYTES_PER_PIXEL: f64 = 96.0;
/// Bytes per pixel of the deep EXR's buffers besides its samples: the per-pixel sample lists
/// (24), the writer's sample counts and six channel pointers (52).
const DEEP_BYTES_PER_PIXEL: f64 = 76.0;
/// Bytes per deep sample: six floats, held twice while written (the pixels' lists and the
/// writer's interleaved copy).
const DEEP_BYTES_PER_SAMPLE: f64 = 2.0 * 24.0;
/// Bytes per level-0 light: the light (24) and the hierarchy's vertex sums while it is built.
const BYTES_PER_LIGHT: f64 = 128.0;
/// The same when level 0 is below the first level used and only summed (not stored).
const BYTES_PER_SUMMED_LIGHT: f64 = 48.0;
/// The same when the first level used is 2 or above, splatted directly from the lights (no
/// level-1 sums).
const BYTES_PER_SPLATTED_LIGHT: f64 = 28.0;
/// Seconds of one thread per camera march step (trilinear look-ups, emission, cache).
const SECONDS_PER_MARCH_STEP: f64 = 20e-9;
/// Seconds of one thread per illumination-cache voxel at α = 2 (res-128 dense look: ~270 µs).
const SECONDS_PER_CACHE_VOXEL: f64 = 300e-6;
/// Seconds of one thread per tentative collision of the path tracer (a density and an
/// emission look-up, two random numbers and a logarithm; scattering where it is real),
/// calibrated on mantaflow64 frame 12 at density ×10 000.
const SECONDS_PER_COLLISION: f64 = 100e-9;
/// Seconds of one thread per camera sample of the path tracer besides its collisions,
/// calibrated on the same frame at density ×1.
const SECONDS_PER_PATH: f64 = 3e-6;
/// Seconds of one thread per exact shadow-march sample of the `reference` method.
const SECONDS_PER_SHADOW_SAMPLE: f64 = 10e-9;
/// Bytes per stray density block (one none of whose 26 neighbours is stored: a voxel far from
/// the smoke) at the peak of an `lgh` frame: the structures built over the smoke each hold it
/// on its own — a block per filtered level, the cache's planes, each pass's grids and lights,
/// the march's bricks — with their index entries.
const BYTES_PER_STRAY_BLOCK: f64 = 384.0 * 1024.0;
/// Seconds of one thread per stray block and voxel of its distance from the fire, for the
/// illumination at α = 2: its cache voxels' shadow marches cross that distance at the coarse
/// levels' steps.
const SECONDS_PER_STRAY_BLOCK_DISTANCE: f64 = 2e-5;
/// The same for each multiple-scattering pass, in whose hierarchy every stray voxel is also a
/// light that the smoke's voxels query.
const SECONDS_PER_STRAY_BLOCK_DISTANCE_PASS: f64 = 1e-5;

/// An estimate of a frame's peak memory and time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameCost {
    /// (structure, bytes).
    pub memory: Vec<(&'static str, f64)>,
    /// (stage, seconds on the run's threads).
    pub seconds: Vec<(&'static str, f64)>,
}

impl FrameCost {
    pub fn memory_bytes(&self) -> f64 {
        self.memory.iter().map(|m| m.1).sum()
    }
    pub fn total_seconds(&self) -> f64 {
        self.seconds.iter().map(|s| s.1).sum()
    }

    /// "image 1.2 GiB + lights 30 MiB …".
    pub fn memory_breakdown(&self) -> String {
        let parts: Vec<String> =
            self.memory.iter().filter(|m| m.1 >= 1.0).map(|(n, b)| format!("{n} {}", format_bytes(*b))).collect();
        parts.join(" + ")
    }

    /// "render 3 s + illumination 2 h …".
    pub fn time_breakdown(&self) -> String {
        let parts: Vec<String> =
            self.seconds.iter().filter(|s| s.1 >= 0.01).map(|(n, s)| format!("{n} {}", format_seconds(*s))).collect();
        parts.join(" + ")
    }
}

/// What a run may use. `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub memory_bytes: Option<f64>,
    pub seconds: Option<f64>,
}

impl Limits {
    /// No limits (`--force`).
    pub const NONE: Limits = Limits { memory_bytes: None, seconds: None };

    /// Checks `cost` against the limits: the refusal names the estimate, its breakdown, the
    /// limit and the setting that raises it.
    pub fn check(&self, what: &str, cost: &FrameCost) -> Result<(), String> {
        if let Some(limit) = self.memory_bytes {
            if cost.memory_bytes() > limit {
                return Err(format!(
                    "{what} would need about {} of memory ({}), more than the {} allowed \
                     (render.memory_limit, default 90% of the memory available); lower the resolution, \
                     or pass --force",
                    format_bytes(cost.memory_bytes()),
                    cost.memory_breakdown(),
                    format_bytes(limit)
                ));
            }
        }
        if let Some(limit) = self.seconds {
            if cost.total_seconds() > limit {
                return Err(format!(
                    "{what} would take about {} ({}), more than the {} allowed (render.time_limit); \
                     check render.spp, render.step and the resolution, or pass --force",
                    format_seconds(cost.total_seconds()),
                    cost.time_breakdown(),
                    format_seconds(limit)
                ));
            }
        }
        Ok(())
    }
}

/// Bytes the operating system reports as available (`MemAvailable`), if it says.
pub fn available_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// The process's peak resident memory so far (`VmHWM`), if the system reports it.
pub fn peak_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

pub fn format_bytes(b: f64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// The bytes a [`format_bytes`] text at the start of `text` says ("59.7 MiB …" → 62 600 397),
/// for tools that read the messages; `None` without a number and a unit.
pub fn parse_bytes(text: &str) -> Option<f64> {
    const UNITS: [(&str, f64); 5] =
        [("B", 1.0), ("KiB", 1024.0), ("MiB", 1048576.0), ("GiB", 1073741824.0), ("TiB", 1099511627776.0)];
    let mut parts = text.split_whitespace();
    let value: f64 = parts.next()?.parse().ok()?;
    let unit = parts.next()?.trim_end_matches(|c: char| !c.is_ascii_alphabetic());
    UNITS.iter().find(|(u, _)| *u == unit).map(|(_, scale)| value * scale)
}

pub fn format_seconds(s: f64) -> String {
    if !s.is_finite() {
        "forever".into()
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 48.0 * 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s < 3.0e9 {
        format!("{:.0} days", s / 86400.0)
    } else {
        format!("{:.1e} years", s / 3.156e7)
    }
}

/// The camera march's time with motion blur over its time without (`docs/eval/motion_blur.md`).
const MOTION_BLUR_MARCH_FACTOR: f64 = 1.5;

/// The frame's cost before anything but the grids is built. `lights` is the number of
/// emissive voxels (an upper bound of the level-0 lights); `threads` the worker threads.
pub fn estimate_frame_cost(plan: &RenderPlan<'_>, grids: &FrameGrids, lights: u64, threads: usize) -> FrameCost {
    let threads = threads.max(1) as f64;
    let mut cost = FrameCost::default();
    let load = march_cost(plan, grids, threads, &mut cost);
    let density = grids.density();
    let path_traced = matches!(plan.method, MethodPlan::Pathtrace { .. });
    let scattering = plan.scatters && lights > 0;
    if !scattering {
        // The march still packs the density and the emission source, and the fire's lights
        // exist when it lights a surface.
        if let (Some(d), true) = (density, !path_traced) {
            cost.memory.push(("march fields", march_field_bytes(d.block_count() as f64, 2.0)));
        }
        if plan.surfaces.is_some() {
            cost.memory.push(("lights", lights as f64 * BYTES_PER_LIGHT));
        }
        return cost;
    }
    let lights = lights as f64;
    let density = density.expect("scattering needs density");
    let blocks = density.block_count() as f64;
    let g = plan.medium.settings.g;
    match &plan.method {
        MethodPlan::Lgh(lgh) => lgh_cost(plan, lgh, (grids, density), lights, threads, load, &mut cost),
        MethodPlan::Pathtrace { .. } => {
            // Its time follows the collisions its paths make, which only paths tell: the
            // pipeline measures them on pilot paths ([`path_tracer_cost`]).
        }
        MethodPlan::Manylight => {
            // One exact shadow ray per camera sample (the march itself is counted above).
            cost.memory.push(("lights", lights * 40.0));
            cost.memory.push(("dense density copy", ExactShadowedTwin::brick_bytes(Some(density)) as f64));
            let samples = load.pixels * load.spp * shadow_ray_samples(density);
            cost.seconds.push(("scattering", samples * SECONDS_PER_SHADOW_SAMPLE / threads));
        }
        MethodPlan::Reference { cache } => {
            if *cache {
                let channels = if g != 0.0 { 12.0 } else { 3.0 };
                cost.memory.push(("illumination cache", blocks * 2048.0 * channels));
            }
            cost.memory.push(("lights", lights * 24.0));
            cost.memory.push(("dense density copy", ExactShadowedTwin::brick_bytes(grids.density()) as f64));
            let samples = estimate_reference_cost(plan, grids, lights as usize);
            cost.seconds.push(("illumination", samples * SECONDS_PER_SHADOW_SAMPLE / threads));
        }
    }
    cost
}

/// What the camera march costs per pixel: the film's pixels (one for a bake), its samples per
/// pixel and the march steps of a ray.
#[derive(Debug, Clone, Copy)]
struct MarchLoad {
    pixels: f64,
    spp: f64,
    steps_per_ray: f64,
}

/// The image, velocity, footprint pyramid and deep image's memory and the camera march's and
/// deep pass's time, into `cost`.
fn march_cost(plan: &RenderPlan<'_>, grids: &FrameGrids, threads: f64, cost: &mut FrameCost) -> MarchLoad {
    // A bake makes no image: its film is one pixel.
    let pixels = if plan.makes_image() { plan.film.camera.width as f64 * plan.film.camera.height as f64 } else { 1.0 };
    let spp = plan.film.spp as f64;
    cost.memory.push(("image", pixels * IMAGE_BYTES_PER_PIXEL));
    let density = grids.density();
    let bounds = grids
        .roles()
        .filter_map(|(_, g)| g.world_bounds())
        .fold(None, |acc: Option<(Vec3, Vec3)>, b| Some(acc.map_or(b, |a| (a.0.min(b.0), a.1.max(b.1)))));
    let voxel = grids.roles().map(|(_, g)| g.transform().voxel_size().min_element()).fold(f32::INFINITY, f32::min);
    let diag_voxels = bounds.map_or(0.0, |(lo, hi)| ((hi - lo).length() / voxel) as f64);
    // Rays cross about half the box diagonal; empty-space skipping leaves about half the steps.
    // Through opaque smoke the steps are thinner (`OpaqueSteps`): counted as if every ray met
    // the densest voxel.
    let sigma_max = density.map_or(0.0, |d| d.max_value() * plan.medium.settings.density_scale);
    let step = plan.march.step_voxels;
    let opaque = crate::render::march::opaque_steps::worst_march_factor(sigma_max, step * voxel) as f64;
    let steps_per_ray = (0.5 * diag_voxels / step as f64).max(1.0) * 0.5 * opaque;
    // Motion blur: the velocity grid, and the march's velocity look-ups.
    let blurred = plan.march.motion.is_some();
    if let Some(v) = grids.velocity() {
        cost.memory.push(("velocity", v.memory_bytes() as f64));
    }
    let march = if blurred { MOTION_BLUR_MARCH_FACTOR } else { 1.0 };
    if let (Some(d), Some((lo, hi)), Some(pyramid)) = (density, bounds, plan.march.pyramid) {
        // The footprint pyramid, where some pixel reads a level: three full-resolution
        // channels while a field is reduced, then about a seventh of the blocks over all
        // levels, each 12 packed floats on 9³ bricks and four skip grids.
        let (eye, pixel, bias) = (plan.march.eye, pyramid.pixel_footprint, pyramid.bias);
        if crate::render::footprint_levels_needed(eye, &box_corners(lo, hi), pixel, voxel, bias) > 0 {
            let blocks = d.block_count() as f64;
            cost.memory.push((
                "footprint pyramid",
                blocks * 2048.0 * 3.0 + blocks / 7.0 * (1.3 * 729.0 * 48.0 + 4.0 * 2048.0),
            ));
        }
    }
    if !matches!(plan.method, MethodPlan::Pathtrace { .. }) {
        cost.seconds.push(("render", pixels * spp * steps_per_ray * SECONDS_PER_MARCH_STEP * march / threads));
    }
    let deep_samples = if plan.makes_image() { plan.film.deep_samples } else { 0 };
    if deep_samples > 0 {
        // The deep pass marches the camera rays again; a pixel's samples are at most its bins,
        // and at most the steps its rays take through the volume (each step lands in one bin).
        let samples = (deep_samples as f64).min(spp * steps_per_ray.max(1.0));
        cost.memory.push(("deep image", pixels * (DEEP_BYTES_PER_PIXEL + samples * DEEP_BYTES_PER_SAMPLE)));
        cost.seconds.push(("deep", pixels * spp * steps_per_ray * SECONDS_PER_MARCH_STEP * march / threads));
    }

    MarchLoad { pixels, spp, steps_per_ray }
}

/// The `lgh` method's lights, filtered densities, stray voxels, cache and passes, into `cost`.
fn lgh_cost(
    plan: &RenderPlan<'_>,
    lgh: &LghPlan,
    (grids, density): (&FrameGrids, &crate::grid::SparseGrid),
    lights: f64,
    threads: f64,
    load: MarchLoad,
    cost: &mut FrameCost,
) {
    // The first level the hierarchy is expected to light from (`lighting.levels`), read from
    // the emitting grid's extent before any light exists: the cache, the passes and the stored
    // lights follow it.
    let first = expected_first_level(lgh, plan, grids);
    let coarse = lgh.levels.coarse_cache_applies(first, MAX_TOP_LEVEL);
    // A coarse cache holds 1/8 of the voxels per level above 1 (ρ_ℓ stored at 2^(ℓ−1) voxels).
    let cache_share = if coarse { 0.125f64.powi(first as i32 - 1) } else { 1.0 };
    let blocks = density.block_count() as f64;
    let (stray, stray_distance) = stray_blocks(density, grids.get(plan.fire_grid));
    let cache_blocks = (blocks * cache_share).max(1.0);
    let cache_voxels = density.active_voxels() as f64 * 1.5 * cache_share;
    let g = plan.medium.settings.g;
    let (pixels, spp, steps_per_ray) = (load.pixels, load.spp, load.steps_per_ray);
    let per_light = match first {
        0 => BYTES_PER_LIGHT,
        1 => BYTES_PER_SUMMED_LIGHT,
        _ => BYTES_PER_SPLATTED_LIGHT,
    };
    cost.memory.push(("lights", lights * per_light));
    // Filtered densities: about a third of the density's blocks over all levels.
    cost.memory.push(("filtered density", blocks * 2048.0 * 0.35));
    cost.memory.push(("stray voxels", stray * BYTES_PER_STRAY_BLOCK));
    let a = lgh.alpha as f64 / 2.0;
    match lgh.cache {
        true => {
            let channels = if g != 0.0 { 12.0 } else { 3.0 };
            cost.memory.push(("illumination cache", cache_blocks * 2048.0 * channels));
            // The march's packed fields: 8 floats a voxel, or the density and the
            // source alone (2 floats) beside a coarse or anisotropic cache.
            let floats = if !coarse && g == 0.0 { 8.0 } else { 2.0 };
            cost.memory.push(("march fields", march_field_bytes(blocks, floats)));
            // Coarse lattices leave the first levels at the voxels (measured at lattice 1:
            // about a sixth of the per-voxel time).
            let lattice = if lgh.lattices.fraction >= 1.0 {
                1.0 / 6.0
            } else if lgh.lattices.fraction > 0.0 {
                0.5
            } else {
                1.0
            };
            cost.seconds.push(("illumination", cache_voxels * SECONDS_PER_CACHE_VOXEL * lattice * a * a * a / threads));
            if let Some(passes) = &lgh.passes {
                // Per pass every scattering voxel is a light: the passes' time relative to the
                // single-scattering illumination, by `l_min_ms` and `lattice_ms`
                // (benches/RESULTS.md, "Cost model constants").
                let lattice_ms = match (passes.thin.lattice, passes.thin.near_shadow.is_some()) {
                    (x, _) if x <= 0.0 => 3.0,
                    (x, false) if x >= 2.0 => 0.2,
                    (x, true) if x >= 2.0 => 0.35,
                    (_, false) => 0.6,
                    _ => 1.0,
                };
                let per_pass = [1.5, 0.5, 0.15][passes.thin.l_min_ms.min(2)] * lattice_ms;
                let single = cache_voxels * SECONDS_PER_CACHE_VOXEL * lattice * a * a * a / threads;
                cost.seconds.push(("multiple scattering", single * per_pass * passes.thin.bounces as f64));
            }
            let far = stray * stray_distance * a * a * a / threads;
            let bounces = lgh.passes.as_ref().map_or(0, |p| p.thin.bounces);
            let passes = bounces as f64 * SECONDS_PER_STRAY_BLOCK_DISTANCE_PASS;
            cost.seconds.push(("stray voxels", far * (SECONDS_PER_STRAY_BLOCK_DISTANCE + passes)));
        }
        false => {
            let queries = pixels * spp * steps_per_ray * 0.5;
            cost.seconds.push(("illumination", queries * SECONDS_PER_CACHE_VOXEL * a * a * a / threads));
        }
    }
}

/// The stray blocks of `density` ([`SparseGrid::for_each_stray_block`]) and their mean distance
/// in voxels from the centre of `fire` (the emitting grid; the density's own centre without).
fn stray_blocks(density: &crate::grid::SparseGrid, fire: Option<&crate::grid::SparseGrid>) -> (f64, f64) {
    let t = density.transform();
    let h = t.voxel_size().min_element();
    let Some((lo, hi)) = fire.and_then(|g| g.world_bounds()).or_else(|| density.world_bounds()) else {
        return (0.0, 0.0);
    };
    let centre = 0.5 * (lo + hi);
    let (mut n, mut sum) = (0.0f64, 0.0f64);
    density.for_each_stray_block(|origin| {
        n += 1.0;
        sum += ((t.voxel_centre(origin) - centre).length() / h) as f64;
    });
    (n, if n > 0.0 { sum / n } else { 0.0 })
}

/// The march's packed fields (`Integrator::with_packed_fields`) of a density with `blocks`
/// blocks, `floats` a voxel: 9³ voxels a brick over the density's blocks and those just below
/// them (about 1.3× as many).
fn march_field_bytes(blocks: f64, floats: f64) -> f64 {
    blocks * 1.3 * 729.0 * 4.0 * floats
}

/// The `pathtrace` method's time from the mean tentative collisions of one camera sample
/// (measured on pilot paths, [`PathTracer::pilot_collisions`](crate::render::PathTracer::pilot_collisions)):
/// pixels × spp × (collisions × [`SECONDS_PER_COLLISION`] + [`SECONDS_PER_PATH`]), in `cost`
/// (the frame's estimate, whose memory it keeps).
pub fn path_tracer_cost(
    mut cost: FrameCost,
    plan: &RenderPlan<'_>,
    collisions_per_sample: f64,
    threads: usize,
) -> FrameCost {
    let camera = &plan.film.camera;
    let samples = camera.width as f64 * camera.height as f64 * plan.film.spp as f64;
    cost.seconds.push((
        "path tracing",
        samples * (collisions_per_sample * SECONDS_PER_COLLISION + SECONDS_PER_PATH) / threads.max(1) as f64,
    ));
    cost
}

/// Rough cost of the `reference` method in shadow-march samples: shading points × lights ×
/// samples per exact shadow ray, for the plan's placement.
pub fn estimate_reference_cost(plan: &RenderPlan<'_>, grids: &FrameGrids, lights: usize) -> f64 {
    let Some(density) = grids.density() else { return 0.0 };
    let h = density.transform().voxel_size().max_element();
    let (lo, hi) = density.world_bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
    let diag = (hi - lo).length();
    let steps_per_shadow_ray = shadow_ray_samples(density);
    let points = match plan.caches_lighting() {
        true => density.active_voxels() as f64 * 1.5,
        false => {
            let (w, hgt) = (plan.film.camera.width, plan.film.camera.height);
            w as f64 * hgt as f64 * plan.film.spp as f64 * (diag / (plan.march.step_voxels * h)) as f64 * 0.3
        }
    };
    points * lights as f64 * steps_per_shadow_ray
}

/// Samples of one exact shadow ray: a third of the density's diagonal at half-voxel steps, half
/// of them skipped as empty.
fn shadow_ray_samples(density: &crate::grid::SparseGrid) -> f64 {
    let h = density.transform().voxel_size().max_element();
    let (lo, hi) = density.world_bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
    ((hi - lo).length() / 3.0 / (0.5 * h) * 0.5) as f64
}

/// The first hierarchy level an `lgh` frame is expected to light from
/// (`LightingSettings::first_level`), before any light exists: from the level the emitting
/// grid's active voxels span (the shot's fire level in a batch), one level lower for the
/// fire's voxels below the emission threshold. A stray emissive voxel far from the fire widens
/// the grid's extent but not the fire's, so such a frame is expected coarser than it is. 0
/// without an emitting grid.
pub fn expected_first_level(lgh: &LghPlan, plan: &RenderPlan<'_>, grids: &FrameGrids) -> usize {
    let source = grids.get(plan.fire_grid);
    let Some((lo, hi)) = source.and_then(|g| g.voxel_bounds()) else { return 0 };
    let h0 = source.map_or(1.0, |g| g.transform().voxel_size().max_element());
    let extent = (hi - lo).max_element() as f32 * h0 + h0;
    let spanned = LightHierarchy::level_spanning(extent, h0);
    let l = &lgh.levels;
    let fire = l.shot_fire_level.unwrap_or(spanned);
    let top = l.top_level.unwrap_or(spanned).max(fire);
    // The densest voxel bounds the frame's fire depth from above (a shot's may be larger), so
    // the level is not expected coarser than it is.
    let densest = plan.medium.density().map_or(0.0, |d| densest_cell_depth(d, plan.medium.settings.density_scale));
    let tau = densest.max(l.shot_fire_depth.unwrap_or(0.0));
    l.first_level_thin(fire, top, tau).saturating_sub(1).max(l.l_min.min(top))
}

/// An upper bound of a frame's level-0 lights: the active voxels of the largest grid its
/// emission reads (every light is an emissive voxel).
pub fn emissive_voxel_bound(grids: &FrameGrids, emission_roles: &[GridRole]) -> u64 {
    emission_roles.iter().filter_map(|&r| grids.get(r)).map(|g| g.active_voxels()).max().unwrap_or(0)
}

/// Memory the level-0 lights and the hierarchy's build need for `lights` lights.
pub fn lights_memory_bytes(lights: u64) -> f64 {
    lights as f64 * BYTES_PER_LIGHT
}

/// The default memory limit: 90% of what the system reports available (none if it does not).
pub fn default_memory_limit() -> Option<f64> {
    available_memory_bytes().map(|b| 0.9 * b)
}

/// Bytes of the cube shadow maps the hierarchy's levels will get (exact: lights per level are
/// known once the hierarchy is built).
pub fn shadow_map_bytes(hierarchy: &LightHierarchy, s: &ShadowSettings) -> f64 {
    if !s.enabled {
        return 0.0;
    }
    let per_light = 6.0 * (s.map_resolution * s.map_resolution * s.depth_samples) as f64 * 2.0;
    hierarchy.levels().iter().skip(s.map_from_level).map(|l| l.lights().len() as f64 * per_light).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsed_bytes_are_what_was_formatted() {
        for b in [0.0, 900.0, 5000.0, 62.6e6, 3.3e9, 2.0e13] {
            let text = format!("{} of memory", format_bytes(b));
            let back = parse_bytes(&text).unwrap();
            assert!((back - b).abs() <= 0.05 * b.max(1.0), "{b} -> {text} -> {back}");
        }
        assert_eq!(parse_bytes("1.5 GiB,"), Some(1.5 * 1073741824.0));
        assert_eq!((parse_bytes("about"), parse_bytes("3 apples")), (None, None));
    }

    #[test]
    fn refusals_carry_the_numbers() {
        let cost = FrameCost {
            memory: vec![("image", 21.0 * 1024f64.powi(3)), ("lights", 1e6)],
            seconds: vec![("render", 5.0), ("illumination", 3.0e5)],
        };
        let e =
            Limits { memory_bytes: Some(8.0 * 1024f64.powi(3)), seconds: None }.check("frame 3", &cost).unwrap_err();
        assert!(
            e.contains("frame 3") && e.contains("21.0 GiB") && e.contains("8.0 GiB") && e.contains("image 21.0 GiB"),
            "{e}"
        );
        let e = Limits { memory_bytes: None, seconds: Some(86400.0) }.check("frame 3", &cost).unwrap_err();
        assert!(e.contains("3 days") && e.contains("24.0 h"), "{e}");
        assert!(Limits::NONE.check("frame 3", &cost).is_ok());
        assert_eq!(format_seconds(1e12), "3.2e4 years");
    }
}
