//! The frame pipeline: scene file → loaded grids → medium, emission and lights (common to every
//! method) → by `render.method`, one function each: `lgh` and `reference`, hierarchy → filtered
//! density and shadows (or the exact twin) → illumination → passes (both on the density's voxels,
//! or on its filtered first level for a fine simulation: `coarse_cache_grid`) → camera march; `pathtrace`,
//! pilot paths → path tracer; `manylight`, lights sampled by power → march. Each stage is
//! timed. The film (tiles, overflow policy) is `film.rs`; the observer, `observer.rs`.

use std::time::Instant;

use glam::{IVec3, Vec3};
use serde::Serialize;

use crate::render::film::camera::Camera;
use crate::render::film::film::{check_finite, render_deep, render_image, render_image_every_sample};
use crate::render::frame::frame_cost::{
    emissive_voxel_bound, estimate_frame_cost, format_seconds, path_tracer_cost, shadow_map_bytes, FrameCost, Limits,
};
use crate::render::film::frame_image::FrameImage;
use crate::render::frame::frame_inputs::{advection, hierarchy_settings, velocity_units, FrameInputs};
use crate::render::lighting::illumination_cache::IlluminationCache;
use crate::render::march::integrator::RaySample;
use crate::render::march::integrator::{Integrator, Lighting};
use crate::render::lighting::lattice_plan::{LatticeFractions, LatticePlan, Refinement};
use crate::render::lighting::light_source::{LightSource, SurfaceQuery};
use crate::render::march::many_light::ManyLight;
use crate::render::scattering::multiple_scattering::{MultipleScattering, MultipleScatteringSettings};
use crate::render::frame::observer::{Progress, Silent};
use crate::render::march::path_tracer::PathTracer;
use crate::render::lighting::scatter_field::ScatterField;
use crate::render::frame::shutter_energy::ShutterEnergy;
use crate::render::lighting::surface_lighting::SurfaceLighting;
use crate::render::scattering::thick_smoke::{
    coarse_first_level_in_thick_smoke, densest_cell_depth, fitted_passes_in_thick_smoke, thick_smoke_shortfall,
    thin_lattice_weight,
};
use crate::emission::EmissionModel;
use crate::error::Error;
use crate::grid::{floor_ivec3, SparseGrid, VoxelSet};
use crate::lgh::{HierarchySettings, LightHierarchy};
use crate::lights::{emissive_lights, PointLight};
use crate::medium::Medium;
use crate::motion::Advection;
use crate::scene::{LightingSettings, Method, Placement, SceneFile};
use crate::shadow::{ExactShadowedTwin, ShadowedLighting};
use crate::surface::{nearest_hit, Surface};
use crate::vdb::{CacheFile, VdbError};
use crate::volume::{FrameGrids, GridRole, VelocitySource};

/// Seconds per stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StageTimings {
    pub load: f64,
    pub lights: f64,
    pub hierarchy: f64,
    pub filtered_density: f64,
    pub shadows: f64,
    pub illumination: f64,
    /// All multiple-scattering passes (secondary lights, their hierarchy, shadows and cache).
    pub multiple_scattering: f64,
    /// Seconds of each multiple-scattering pass, first bounce first.
    pub bounces: Vec<f64>,
    pub render: f64,
    pub write: f64,
}

impl StageTimings {
    pub fn rows(&self) -> [(&'static str, f64); 9] {
        [
            ("load", self.load),
            ("lights", self.lights),
            ("hierarchy", self.hierarchy),
            ("filtered density", self.filtered_density),
            ("shadows", self.shadows),
            ("illumination", self.illumination),
            ("multiple scattering", self.multiple_scattering),
            ("render", self.render),
            ("write", self.write),
        ]
    }
}

/// A rendered frame and what it took.
pub struct FrameRender {
    pub image: FrameImage,
    pub timings: StageTimings,
    pub file: CacheFile,
    pub lights: usize,
    pub cache_voxels: usize,
}

/// Estimates above this many seconds are announced before the work starts.
const ANNOUNCE_SECONDS: f64 = 600.0;

/// "frame 16 (explosion.0016.vdb)" or the file name alone.
fn frame_name(file: &CacheFile) -> String {
    let name = file.path.file_name().map_or_else(|| file.path.display().to_string(), |n| n.to_string_lossy().into());
    match file.frame {
        Some(f) => format!("frame {f} ({name})"),
        None => name,
    }
}

/// Warns of every grid role the render reads that the file does not have (naming the file,
/// frame and the names looked for); a file with neither density nor emission is an error.
fn warn_missing_grids(scene: &SceneFile, grids: &FrameGrids, observer: Progress<'_>) -> Result<(), Error> {
    let missing: Vec<GridRole> = scene.volume.roles().into_iter().filter(|&r| grids.get(r).is_none()).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let emission_roles = scene.volume.emission.roles();
    let nothing_emits = emission_roles.iter().all(|r| missing.contains(r));
    let looked_for = |r: GridRole| match scene.volume.grids.name_of(r) {
        Some(name) => format!("'{name}'"),
        None => scene.volume.grids.aliases_of(r).join(", "),
    };
    if nothing_emits && missing.contains(&GridRole::Density) {
        return Err(Error::Vdb(VdbError::NothingToRender {
            file: grids.file.clone(),
            detail: format!(
                "no density grid (looked for {}) and no emission grid (looked for {})",
                looked_for(GridRole::Density),
                emission_roles.iter().map(|&r| looked_for(r)).collect::<Vec<_>>().join("; ")
            ),
        }));
    }
    for r in missing {
        let effect = match r {
            GridRole::Density => "the volume neither absorbs nor scatters: emission only",
            _ if nothing_emits => "nothing emits: only smoke lit by the background",
            _ => "rendered without it",
        };
        observer.warning(&format!("{}: no {} grid (looked for {}): {effect}", grids.file, r.as_str(), looked_for(r)));
    }
    Ok(())
}

/// Where the illumination cache evaluates each level of `hierarchy` from level `first`
/// (`LightingSettings::first_level`) and the fire's top level `fire` (`SceneFile::fire_level`;
/// lgh.md §9, `LatticePlan`).
pub fn lattice_plan(
    scene: &SceneFile,
    hierarchy: &LightHierarchy,
    (first, fire): (usize, usize),
    medium: &Medium<'_>,
) -> LatticePlan {
    let top = hierarchy.top_level();
    let plan = if scene.lighting.first_on_its_lattice(first, top) { LatticePlan::smooth } else { LatticePlan::new };
    plan(
        first..=top,
        hierarchy.h0(),
        medium.voxel_size(),
        LatticeFractions { fraction: scene.lighting.lattice, top: scene.lighting.top_lattice, far: fire },
        scene.lighting.near_shadow.then_some(medium.settings.density_scale),
    )
    .refined((scene.lighting.refine_depth > 0.0).then_some(Refinement {
        depth: scene.lighting.refine_depth,
        sigma_t_per_density: medium.settings.density_scale,
    }))
}

/// The grid the illumination cache and the passes are evaluated on when `lighting.coarse_cache`
/// applies: a first level ℓ ≥ 2 that `lighting.levels` raised and `first_on_lattice` put on its
/// lattice lights the medium no finer than h_ℓ, and ρ_ℓ, the density filtered to it and stored
/// at h_ℓ/2 (`FilterResolution::Reduced`), holds what that lighting needs at 1/8^(ℓ−1) of the
/// voxels. `None`: the cache stays on the density's voxels.
fn coarse_cache_grid<'a>(
    scene: &SceneFile,
    shadowed: &'a ShadowedLighting<'_>,
    first: usize,
    top: usize,
    medium: &Medium<'_>,
) -> Option<&'a SparseGrid> {
    if !scene.lighting.coarse_cache_applies(first, top) {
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
fn warn_long_step(scene: &SceneFile, what: &str, medium: &Medium<'_>, progress: Progress<'_>) {
    let Some((lo, hi)) = medium.density().and_then(|d| d.world_bounds()) else { return };
    let smallest = (hi - lo).min_element() / medium.voxel_size();
    if scene.render.step > 0.25 * smallest {
        progress.warning(&format!(
            "{what}: render.step {} voxels is over a quarter of the volume's smallest extent ({smallest:.0} voxels): \
             the march samples it a few times along a ray",
            scene.render.step
        ));
    }
}

/// Refuses a frame whose estimate exceeds the limits; warns when it is long.
fn check_and_announce(
    limits: &Limits,
    what: &str,
    cost: &FrameCost,
    threads: usize,
    progress: Progress<'_>,
) -> Result<(), Error> {
    limits.check(what, cost).map_err(Error::Refused)?;
    if cost.total_seconds() > ANNOUNCE_SECONDS {
        progress.warning(&format!(
            "{what} is estimated at {} on {threads} threads ({})",
            format_seconds(cost.total_seconds()),
            cost.time_breakdown()
        ));
    }
    Ok(())
}

/// The frame being rendered, as every stage after the load names and reads it: its scene, the
/// observer, its cache file, its name for messages and its grids.
struct FrameContext<'a> {
    scene: &'a SceneFile,
    progress: Progress<'a>,
    file: CacheFile,
    /// "frame 16 (explosion.0016.vdb)", for messages.
    what: String,
    grids: &'a FrameGrids,
}

impl FrameContext<'_> {
    /// The frame's image, checked (no NaN or infinite pixel), with its stage times: the render
    /// stage is the time since `render_start`.
    fn finish(
        self,
        image: FrameImage,
        mut timings: StageTimings,
        render_start: Instant,
        lights: usize,
        cache_voxels: usize,
    ) -> Result<FrameRender, Error> {
        timings.render = render_start.elapsed().as_secs_f64();
        check_finite(self.scene, &self.what, &image)?;
        Ok(FrameRender { image, timings, file: self.file, lights, cache_voxels })
    }
}

/// What every method starts from: the frame's grids lowered into its medium, emission model and
/// level-0 lights, the cost estimate with the limits it is checked against, and the stage
/// times so far.
struct FrameSetup<'a> {
    frame: FrameContext<'a>,
    medium: Medium<'a>,
    model: EmissionModel<'a>,
    lights: Vec<PointLight>,
    /// The emission grid's voxel size (the density's without one).
    h0: f32,
    /// Scattering is on and the medium has density and a non-zero albedo.
    scatters: bool,
    cost: FrameCost,
    limits: Limits,
    threads: usize,
    timings: StageTimings,
}

/// Renders the frame a scene describes: loads and checks its grids, estimates its cost, and
/// renders it by its method.
pub fn render_frame(scene: &SceneFile, progress: Progress<'_>) -> Result<FrameRender, Error> {
    let mut timings = StageTimings::default();
    let t = Instant::now();
    let inputs = FrameInputs::load(scene)?;
    timings.load = t.elapsed().as_secs_f64();
    let setup = frame_setup(scene, &inputs, progress, timings, true)?;
    match scene.render.method {
        Method::Pathtrace => render_path_traced(setup),
        Method::Manylight => render_many_light(setup),
        Method::Lgh | Method::Reference => render_marched(setup),
    }
}

/// A frame's light baked into its medium (`pyrolight bake`): the field and what it took.
pub struct FrameBake {
    pub scatter: ScatterField,
    pub timings: StageTimings,
    pub file: CacheFile,
    pub lights: usize,
    /// The file's grid whose index space the field is in: the density's (the emission
    /// source's in a frame without density).
    pub grid: Option<String>,
}

/// A bake lights the medium with the hierarchy: `render.method` must be `lgh` (a usage error
/// otherwise, before any frame is read).
pub fn check_bake_method(scene: &SceneFile) -> Result<(), Error> {
    if scene.render.method == Method::Lgh {
        return Ok(());
    }
    Err(Error::Usage(format!(
        "bake lights the medium with the hierarchy: render.method must be \"lgh\", not \"{}\"",
        format!("{:?}", scene.render.method).to_lowercase()
    )))
}

/// Lights the frame a scene describes as `render` does with `render.method = "lgh"` (the
/// hierarchy, shadows, illumination and passes; no camera) and evaluates the light it scatters
/// at every voxel of the density ([`ScatterField`]). A frame without density or scattering
/// bakes an empty field. A cache with a grid the bake cannot copy whole and finite is refused
/// before the light is computed (`crate::vdb::check_bake_input`).
pub fn bake_frame(scene: &SceneFile, progress: Progress<'_>) -> Result<FrameBake, Error> {
    check_bake_method(scene)?;
    let mut timings = StageTimings::default();
    let t = Instant::now();
    let inputs = FrameInputs::load(scene)?;
    // The bake copies every grid of the file: each must read whole and finite before any
    // light is computed.
    crate::vdb::check_bake_input(&inputs.file)?;
    timings.load = t.elapsed().as_secs_f64();
    let setup = frame_setup(scene, &inputs, progress, timings, false)?;
    let sigma_s_per_density = setup.medium.settings.density_scale * setup.medium.albedo();
    let grid = setup.frame.grids.density().or(setup.model.source()).map(|g| g.name().to_string());
    light_marched(setup, false, |lit| {
        let t = Instant::now();
        let scatter = match lit.medium.density() {
            Some(density) if lit.scatters() => {
                ScatterField::evaluate(density, sigma_s_per_density, &|x| lit.in_scattered_isotropic(x))
            }
            _ => ScatterField::default(),
        };
        let mut timings = lit.timings;
        timings.render = t.elapsed().as_secs_f64();
        Ok(FrameBake { scatter, timings, file: lit.frame.file, lights: lit.lights, grid })
    })
}

/// What a bake's cost is of: the frame without its film (one pixel, no deep image, no footprint
/// pyramid), so that a camera image the bake never makes is not priced.
fn without_film(scene: &SceneFile) -> SceneFile {
    let mut s = scene.clone();
    s.camera.resolution = [1, 1];
    s.output.deep_samples = 0;
    s.render.footprint_filter = false;
    s
}

/// Checks a loaded frame (missing grids, velocity, cost) and lowers it into what every method
/// starts from. `film`: the frame makes an image (a bake makes none, and its cost has no film).
fn frame_setup<'a>(
    scene: &'a SceneFile,
    inputs: &'a FrameInputs<'a>,
    progress: Progress<'a>,
    mut timings: StageTimings,
    film: bool,
) -> Result<FrameSetup<'a>, Error> {
    let (file, grids) = (inputs.file.clone(), &inputs.grids);
    warn_missing_grids(scene, grids, progress)?;
    if let Some(velocity) = grids.velocity().filter(|_| scene.motion_blur.blurs()) {
        if advection(scene, velocity).clamped() {
            progress.warning(&format!(
                "{}: the velocity (up to {} of the grid's units) would move the smoke more than {} voxels during the \
                 shutter: it is shortened to that; set volume.velocity_outlier_threshold to choose the limit",
                grids.file,
                crate::error::shown_f64(velocity.max_length_f64()),
                crate::motion::MAX_REACH_VOXELS
            ));
        }
    }
    if scene.output.motion_vectors && scene.render.method == Method::Pathtrace {
        progress.warning(&format!(
            "{}: render.method = \"pathtrace\" writes no motion vectors (motion.u/v are 0)",
            grids.file
        ));
    }
    if (scene.motion_blur.blurs() || scene.output.motion_vectors) && grids.velocity().is_none() {
        let wanted = match (scene.motion_blur.blurs(), scene.output.motion_vectors) {
            (true, true) => "motion blur and motion vectors are on",
            (true, false) => "motion blur is on",
            _ => "output.motion_vectors is on",
        };
        let explicit = scene.volume.grids.velocity.as_deref();
        let why = match explicit {
            Some("") => VelocitySource::looked_for(explicit),
            _ => format!("the file has no velocity (looked for {})", VelocitySource::looked_for(explicit)),
        };
        progress.warning(&format!("{}: {wanted} but {why}: rendered without blur, motion vectors 0", grids.file));
    }

    let threads = rayon::current_num_threads();
    let limits = Limits::of(&scene.render);
    let what = frame_name(&file);
    let priced = if film { std::borrow::Cow::Borrowed(scene) } else { std::borrow::Cow::Owned(without_film(scene)) };
    let cost = estimate_frame_cost(&priced, grids, emissive_voxel_bound(grids, &scene.volume.emission), threads);
    // The path tracer's time is known once pilot paths ran (`render_path_traced`).
    if scene.render.method != Method::Pathtrace {
        check_and_announce(&limits, &what, &cost, threads, progress)?;
    }

    let t = Instant::now();
    let medium = inputs.medium();
    let model = inputs.emission();
    let scatters = scene.smoke_scatters() && grids.density().is_some();
    // Nothing reads the lights of a frame whose smoke scatters nothing and that lights no
    // surface (emission only): none are made (res-256 x4: 15 M lights, 0.4 GB, 0.6 s).
    let lights = if scatters || !scene.surface.is_empty() { emissive_lights(&model) } else { Vec::new() };
    let h0 = model.voxel_size().unwrap_or(medium.voxel_size());
    timings.lights = t.elapsed().as_secs_f64();
    warn_shutter_energy(scene, grids, &medium, &model, progress);

    Ok(FrameSetup {
        frame: FrameContext { scene, progress, file, what, grids },
        medium,
        model,
        lights,
        h0,
        scatters,
        cost,
        limits,
        threads,
        timings,
    })
}

/// Where the blur's advection would change the smoke's mass or light by more than this at a
/// shutter time (a ratio's distance from 1), a warning says so.
const SHUTTER_ENERGY_WARNING: f32 = 0.1;

/// With motion blur, warns (naming the frame) where the advection changes the smoke's mass or
/// emitted light ([`ShutterEnergy`]) by more than [`SHUTTER_ENERGY_WARNING`] at some shutter
/// time: the blurred image then gains light no smoke emitted.
fn warn_shutter_energy(
    scene: &SceneFile,
    grids: &FrameGrids,
    medium: &Medium<'_>,
    model: &EmissionModel<'_>,
    progress: Progress<'_>,
) {
    let Some(velocity) = grids.velocity().filter(|_| scene.motion_blur.blurs()) else { return };
    let luminance = scene.volume.emission.color_space.luminance_weights();
    let interval = scene.motion_blur.interval();
    let Some(energy) = ShutterEnergy::of_frame(medium, model, luminance, &advection(scene, velocity), interval) else {
        return;
    };
    let (worst, at) = energy.worst();
    if (worst - 1.0).abs() > SHUTTER_ENERGY_WARNING {
        let (mass, light) = energy.mean_gain();
        let percent = |r: f32| format!("{:+.1}%", (r - 1.0) * 100.0);
        progress.warning(&format!(
            "{}: over the {}-frame shutter the advection by one frame's velocity would change the smoke's mass by \
             {} and its emitted light by {} on average ({} at {:+} frames): reading x − τ·v is not volume-preserving \
             where the smoke expands, and the blurred image gains light with it (often more: thinner smoke absorbs \
             less of its fire); one frame's velocity cannot \
             tell where the smoke is that far from the frame: shorten motion_blur.shutter",
            grids.file,
            scene.motion_blur.shutter,
            percent(mass),
            percent(light),
            percent(worst),
            at
        ));
    }
}

/// `pathtrace`: pilot paths for the time estimate, then every pixel path traced.
fn render_path_traced(f: FrameSetup<'_>) -> Result<FrameRender, Error> {
    let FrameSetup { frame, medium, model, lights, scatters, cost, limits, threads, timings, .. } = f;
    let FrameContext { scene, progress, grids, .. } = frame;
    // render.max_bounces N renders N + 1 scattering orders, as Cycles' "volume bounces N".
    let orders = if scatters { scene.render.max_bounces.saturating_add(1) } else { 0 };
    let mut tracer = PathTracer::new(medium, &model, orders, Vec3::from(scene.render.background));
    if let Some(velocity) = grids.velocity().filter(|_| scene.motion_blur.blurs()) {
        tracer = tracer.with_motion(advection(scene, velocity));
    }
    let collisions = tracer.pilot_collisions(&Camera::new(&scene.camera), scene.render.seed);
    check_and_announce(&limits, &frame.what, &path_tracer_cost(cost, scene, collisions, threads), threads, progress)?;
    let t = Instant::now();
    let image = render_image(scene, &|r, rng| tracer.trace(r.origin, r.dir, r.time, rng), progress);
    frame.finish(image, timings, t, lights.len(), 0)
}

/// `manylight`: the march with one light sampled by power and one exact shadow ray per sample.
fn render_many_light(f: FrameSetup<'_>) -> Result<FrameRender, Error> {
    let FrameSetup { frame, medium, model, lights, h0, scatters, mut timings, .. } = f;
    let FrameContext { scene, progress, grids, .. } = frame;
    // `lighting.bounces` is ignored here: `SceneFile::warnings` says so once per run.
    let scattering = scatters && !lights.is_empty();
    let no_lights = [];
    let twin = ExactShadowedTwin::new(if scattering { &lights } else { &no_lights }, &medium, h0);
    let t = Instant::now();
    let many = ManyLight::new(march(scene, medium, &model, Lighting::None, grids), twin);
    timings.lights += t.elapsed().as_secs_f64();
    let t = Instant::now();
    let image = render_image(scene, &|r, rng| many.trace(r.origin, r.dir, r.jitter, r.time, rng), progress);
    frame.finish(image, timings, t, lights.len(), 0)
}

/// What the camera march of an `lgh` or `reference` frame reads: the medium, its emission and
/// its lighting (cache or per sample, and the passes), with the frame's stage times so far.
struct LitFrame<'b> {
    frame: FrameContext<'b>,
    medium: Medium<'b>,
    model: &'b EmissionModel<'b>,
    lighting: Lighting<'b>,
    multiple: Option<&'b MultipleScattering>,
    /// Where the single scattering's light comes from (the surfaces read it too).
    source: Option<LightSource<'b>>,
    lights: usize,
    cache_voxels: usize,
    timings: StageTimings,
}

impl LitFrame<'_> {
    /// Whether anything lights the medium.
    fn scatters(&self) -> bool {
        !matches!(self.lighting, Lighting::None) || self.multiple.is_some()
    }

    /// In-scattered radiance per unit σs at world point `x` for the isotropic phase function
    /// (F/(4π) of single and multiple scattering), read as the march reads it.
    fn in_scattered_isotropic(&self, x: Vec3) -> Vec3 {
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

/// `lgh` and `reference`: the lit medium, then the camera march (and the surfaces behind it,
/// lit by the same light source).
fn render_marched(f: FrameSetup<'_>) -> Result<FrameRender, Error> {
    light_marched(f, true, |lit| {
        let LitFrame { frame, medium, model, lighting, multiple, source, timings, lights, cache_voxels } = lit;
        let FrameContext { scene, progress, grids, .. } = frame;
        let t = Instant::now();
        let mut integrator = march(scene, medium, model, lighting, grids);
        integrator.multiple = multiple;
        let mut integrator = integrator.with_packed_fields();
        if scene.render.method == Method::Lgh && scene.render.footprint_filter {
            let camera = Camera::new(&scene.camera);
            let eye = Vec3::from(scene.camera.position);
            integrator = integrator.with_footprint_pyramid(eye, camera.pixel_footprint(), scene.render.footprint_bias);
        }
        let surfaces = surface_lighting(scene, source, medium, progress);
        let image = match &surfaces {
            None => render_image(scene, &|r, _| integrator.trace(r.origin, r.dir, r.jitter, r.time), progress),
            Some(sl) => render_image(
                scene,
                &|r, _| match nearest_hit(sl.surfaces(), r.origin, r.dir) {
                    None => integrator.trace(r.origin, r.dir, r.jitter, r.time),
                    Some(hit) => {
                        let (fire_light, unshadowed) = sl.irradiance(r.pixel[0], r.pixel[1], &hit);
                        let surface = sl.surfaces()[hit.index].reflected(fire_light);
                        let s = integrator.trace_to(r.origin, r.dir, r.jitter, r.time, hit.t, surface);
                        RaySample { surface, fire_light, unshadowed, ..s }
                    }
                },
                progress,
            ),
        };
        let mut image = image;
        if scene.output.deep_samples > 0 {
            // A second pass over the same camera rays: the volume in front of the surfaces (which
            // are not deep themselves).
            image.deep = Some(render_deep(
                scene,
                &|o, d| integrator.clip(o, d),
                &|r, pixel| {
                    let end = surfaces
                        .as_ref()
                        .and_then(|sl| nearest_hit(sl.surfaces(), r.origin, r.dir))
                        .map_or(f32::INFINITY, |h| h.t);
                    integrator.trace_visiting_to(r.origin, r.dir, r.jitter, r.time, end, |s| {
                        pixel.add(s.t, s.radiance, s.transmittance_after)
                    });
                },
                scene.output.deep_samples as usize,
                progress,
            ));
        }
        frame.finish(image, timings, t, lights, cache_voxels)
    })
}

/// `lgh` and `reference` up to the camera: the hierarchy with its shadows (or the exact twin),
/// the illumination cache and the multiple-scattering passes (`lgh`), handed to `then`. With
/// `for_camera`, a `reference` evaluates its cache only where the camera march reads it.
fn light_marched<R>(
    f: FrameSetup<'_>,
    for_camera: bool,
    then: impl for<'b> FnOnce(LitFrame<'b>) -> Result<R, Error>,
) -> Result<R, Error> {
    let FrameSetup { frame, medium, model, lights, h0, scatters, cost, limits, mut timings, .. } = f;
    let FrameContext { scene, progress, grids, .. } = frame;
    let what = &frame.what;
    let ms = medium.settings;
    let scattering = scatters && !lights.is_empty();
    let hs = hierarchy_settings(scene, &model);
    // The fire lights the surfaces whether or not the smoke scatters.
    let lights_surfaces = !scene.surface.is_empty() && !lights.is_empty();
    let lgh_needed = (scattering || lights_surfaces) && scene.render.method == Method::Lgh;
    let light_count = lights.len();
    let t = Instant::now();
    // The first level that lights the medium is found from the level-0 lights before they move
    // into the hierarchy (no copy of them is made: 24 bytes a light, 370 MB at 15 M lights).
    let (hierarchy, (first, fire), lights) = if lgh_needed {
        let top = hs.top_level.unwrap_or_else(|| LightHierarchy::natural_top_level(&lights, h0));
        let fire = scene.fire_level(&lights, h0);
        let first = scene.lighting.first_level(fire, top);
        // The levels below the first are never queried: only their sums are built.
        let h = LightHierarchy::build(lights, h0, &HierarchySettings { stored_from: first, ..hs });
        debug_assert_eq!(h.top_level(), top);
        (Some(h), (first, fire), Vec::new())
    } else {
        (None, (0, 0), lights)
    };
    timings.hierarchy = t.elapsed().as_secs_f64();

    if let Some(h) = &hierarchy {
        if scene.lighting.l_min > h.top_level() {
            progress.warning(&format!(
                "{what}: lighting.l_min {} is above the hierarchy's top level {}; level {} is used alone",
                scene.lighting.l_min,
                h.top_level(),
                h.top_level()
            ));
        }
        // A first level raised above the defaults' in thick smoke darkens it (issue 20).
        let (default_first, keys) = scene.lighting.first_level_at_defaults(fire, h.top_level());
        let tau = medium.density().map_or(0.0, |d| densest_cell_depth(d, ms.density_scale));
        if let Some(why) = coarse_first_level_in_thick_smoke(tau, first, default_first, &keys).filter(|_| scattering) {
            progress.warning(&format!("{what}: {why}"));
        }
        let mut with_maps = cost.clone();
        with_maps.memory.push(("shadow maps", shadow_map_bytes(h, &scene.lighting.shadows)));
        limits.check(what, &with_maps).map_err(Error::Refused)?;
    }

    let t = Instant::now();
    let mut shadowed = hierarchy.as_ref().map(|h| {
        let params = scene.query_params(first);
        // Surfaces query with their own α: the maps reach as far as it looks.
        let map_alpha = if scene.surface.is_empty() { params.alpha } else { scene.lighting.surface_alpha };
        ShadowedLighting::build_reaching(h, &medium, params, scene.lighting.shadows, map_alpha, &|d, n| {
            progress.progress("shadows", d, n)
        })
    });
    // A coarse cache's receivers sit on its grid: their shadows end at its spacing.
    if let (Some(sl), Some(h)) = (&mut shadowed, &hierarchy) {
        let spacing = coarse_cache_grid(scene, sl, first, h.top_level(), &medium)
            .map(|g| g.transform().voxel_size().max_element());
        if let Some(spacing) = spacing {
            sl.set_receiver_spacing(spacing);
        }
    }
    let shadow_seconds = t.elapsed().as_secs_f64();
    if let Some(sl) = &shadowed {
        // A fold from +0: f64's `sum` of no levels (a one-level hierarchy) is −0, printed "-0.00 s".
        timings.filtered_density =
            sl.filtered().map_or(0.0, |f| f.stats().iter().fold(0.0, |total, s| total + s.build_seconds));
    }
    // Two clocks: their difference may be a hair below 0.
    let shadows = shadow_seconds - timings.filtered_density;
    timings.shadows = if shadows > 0.0 { shadows } else { 0.0 };

    let twin = ((scattering || lights_surfaces) && scene.render.method == Method::Reference)
        .then(|| ExactShadowedTwin::new(&lights, &medium, h0));
    let source = match (&shadowed, &twin) {
        (Some(sl), _) => Some(LightSource::Lgh(sl)),
        (None, Some(tw)) => Some(LightSource::Reference(tw)),
        _ => None,
    };

    warn_long_step(scene, what, &medium, progress);
    // Where the lighting is cached: the density's voxels, or the density filtered to a raised
    // first level (`lighting.coarse_cache`); the passes follow the same grid.
    let coarse = match (&shadowed, &hierarchy) {
        (Some(sl), Some(h)) => coarse_cache_grid(scene, sl, first, h.top_level(), &medium),
        _ => None,
    };
    let cache_medium = Medium::new(coarse.or(grids.density()), ms);
    // Levels of the cache grid's own voxel size below the density's (0 at the voxels).
    let cache_shift = coarse.map_or(0, |_| first - 1);
    let t = Instant::now();
    // What lights the medium (the surfaces may want the source when the smoke does not scatter).
    let medium_source = source.filter(|_| scattering);
    let cache = match (medium_source, scene.lighting.placement, cache_medium.density()) {
        (Some(src), Placement::Cache, Some(density)) => {
            let plan = match &hierarchy {
                Some(h) => lattice_plan(scene, h, (first, fire), &cache_medium),
                None => LatticePlan::per_voxel(0..=0),
            };
            // The exact twin costs a frame's worth of shadow marches per voxel, and only the
            // camera reads its cache (it is single scattering by definition): it is evaluated
            // where the march reads it, which gives the same image.
            let reads = (for_camera && matches!(src, LightSource::Reference(_)))
                .then(|| camera_reads(scene, &march(scene, medium, &model, Lighting::None, grids), density));
            Some(IlluminationCache::build(density, &src, &plan, ms.g != 0.0, reads.as_ref(), &|d, n| {
                progress.progress("illumination", d, n)
            }))
        }
        _ => None,
    };
    timings.illumination = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let multiple = match (&cache, cache_medium.density()) {
        (Some(single), Some(density)) if scene.lighting.bounces > 0 && scene.render.method == Method::Lgh => {
            // The secondary lights fill the smoke: a first level above the level its extent
            // spans has no vertices to put them at (the passes would drop out silently), and
            // at that level a few vertices each stand for a cell as wide as half the smoke,
            // lit as the fluence at the vertex: one by the fire carries its cell's smoke lit as
            // the fire's core is. The passes start at most one level finer.
            let smoke_level = density
                .world_bounds()
                .map_or(0, |(lo, hi)| LightHierarchy::level_spanning((hi - lo).max_element(), medium.voxel_size()));
            let coarsest_ms = smoke_level.saturating_sub(1);
            // The optical depth across the densest cell of the grid the passes live on; thick
            // smoke runs them from the defaults' first level (`with_fitted_passes`, warned below).
            let tau = densest_cell_depth(density, ms.density_scale);
            let w = thin_lattice_weight(tau);
            if scene.lighting.l_min_ms >= smoke_level && smoke_level > 0 && w > 0.0 {
                progress.warning(&format!(
                    "{what}: lighting.l_min_ms {} is at or above the level the smoke spans ({smoke_level}); the passes \
                     start at level {coarsest_ms}",
                    scene.lighting.l_min_ms
                ));
            }
            // Smoke the passes are known to get wrong is said so (issue 20's sweep), once a frame.
            if let Some(why) = thick_smoke_shortfall(tau, cache_medium.albedo().max_element()) {
                progress.warning(&format!("{what}: {why}"));
            }
            // The passes follow the fire as the single scattering does: `l_min_ms` rises with
            // the levels `lighting.levels` raises the first level by, so the secondary lights
            // keep the world spacing the fire's extent gives them whatever the cache's
            // resolution (res-64 and res-128 from level 1, res-256 2, its 2x and 4x upsamplings
            // 3 and 4), never finer than the single scattering's first level.
            let top = hierarchy.as_ref().map_or(first, |h| h.top_level());
            let passes_settings = |l: &LightingSettings| {
                let first_ms = l.first_level_ms(first, top).min(coarsest_ms);
                MultipleScatteringSettings::of_lighting(l, first_ms, cache_shift, hs.luminance, ms.density_scale)
            };
            let settings = passes_settings(&scene.lighting);
            // Thin smoke with the scene's passes (on lattices of each level's own spacing by
            // default), thick smoke with those its rules were fitted to, on twice the spacing
            // (`with_fitted_passes`), the two blended in between (`thin_lattice_weight`).
            let fitted = scene.lighting.with_fitted_passes();
            let thick = MultipleScatteringSettings {
                lattice: 2.0 * fitted.lattice_ms,
                order_bound: false,
                ..passes_settings(&fitted)
            };
            let run = |s: &MultipleScatteringSettings| {
                MultipleScattering::build(density, &cache_medium, single, s, &|b, d, n| {
                    progress.progress(&format!("multiple scattering {b}"), d, n)
                })
            };
            if let Some(why) =
                (w < 1.0).then(|| fitted_passes_in_thick_smoke(tau, &scene.lighting.unfitted_passes())).flatten()
            {
                progress.warning(&format!("{what}: {why}"));
            }
            let passes = if w >= 1.0 {
                run(&settings)
            } else if w <= 0.0 {
                run(&thick)
            } else {
                MultipleScattering::blended(density, run(&settings), run(&thick), w)
            };
            // A pass held to what the order before scattered (`energy_balance::order_bound`).
            let held = passes.passes().iter().map(|p| p.bound.min_element()).fold(1.0f32, f32::min);
            if held < 1.0 {
                let keys = scene.lighting.unfitted_passes();
                let with = if keys.is_empty() { String::new() } else { format!(" (with {})", keys.join(", ")) };
                progress.warning(&format!(
                    "{what}: a multiple-scattering pass stopped {:.3}× the light the order before scattered{with}, \
                     more than energy allows; it is scaled down to that",
                    1.0 / held
                ));
            }
            timings.bounces = passes.passes().iter().map(|p| p.seconds).collect();
            Some(passes)
        }
        _ => None,
    };
    // `reference` is single scattering by definition (its twin); passes asked for at
    // `placement = "sample"` are not run (`SceneFile::warnings` says so once per run).
    timings.multiple_scattering = t.elapsed().as_secs_f64();
    let lighting = match (&cache, medium_source) {
        (Some(c), _) => Lighting::Cache(c),
        (None, Some(src)) => Lighting::PerSample(src),
        _ => Lighting::None,
    };

    let cache_voxels = cache.as_ref().map_or(0, |c| c.voxels());
    then(LitFrame {
        frame,
        medium,
        model: &model,
        lighting,
        multiple: multiple.as_ref(),
        source,
        lights: light_count,
        cache_voxels,
        timings,
    })
}

/// The scene's surfaces lit by `source` at the pixel centres (`SurfaceLighting`), or `None`
/// without surfaces. Without a source (nothing emits) they are black.
fn surface_lighting<'b>(
    scene: &SceneFile,
    source: Option<LightSource<'b>>,
    medium: Medium<'b>,
    progress: Progress<'_>,
) -> Option<SurfaceLighting<'b>> {
    if scene.surface.is_empty() {
        return None;
    }
    let surfaces: Vec<Surface> = scene.surface.iter().map(Surface::new).collect();
    let camera = Camera::new(&scene.camera);
    Some(match source {
        Some(src) => {
            let l = &scene.lighting;
            let query = SurfaceQuery { alpha: l.surface_alpha, near_cells: l.surface_near_shadow };
            SurfaceLighting::build(&camera, surfaces, src, medium, query, l.surface_stride, &|d, n| {
                progress.progress("surfaces", d, n)
            })
        }
        None => SurfaceLighting::unlit(surfaces),
    })
}

/// The camera march of a frame: `render.step` voxels of the medium, the background, the
/// footprint rule (`render.footprint`) and motion blur (`[motion_blur]`, by the frame's
/// velocity). Every camera march of a frame is built here, so the march that finds the voxels
/// a `reference` reads and the one that renders sample the same points.
fn march<'a>(
    scene: &SceneFile,
    medium: Medium<'a>,
    model: &'a EmissionModel<'a>,
    lighting: Lighting<'a>,
    grids: &'a FrameGrids,
) -> Integrator<'a> {
    let step = scene.render.step * medium.voxel_size();
    let footprint = scene.render.footprint * Camera::new(&scene.camera).pixel_footprint();
    let mut integrator = Integrator::new(medium, model, lighting, step, Vec3::from(scene.render.background))
        .with_footprint(footprint, Vec3::from(scene.camera.position));
    if let Some(velocity) = grids.velocity().filter(|_| scene.output.motion_vectors) {
        integrator = integrator.with_motion_vectors(Advection::new(velocity, velocity_units(scene), 0.0));
    }
    match grids.velocity().filter(|_| scene.motion_blur.blurs()) {
        Some(velocity) => integrator.with_motion(advection(scene, velocity)),
        None => integrator,
    }
}

/// The voxels of `density` whose cached lighting the march of `integrator` reads: the trilinear
/// corners of every march sample with density, over the image's own camera samples (where the
/// samples fall does not depend on the lighting), so a cache evaluated there alone renders the
/// same image.
fn camera_reads(scene: &SceneFile, integrator: &Integrator<'_>, density: &SparseGrid) -> VoxelSet {
    let (lo, hi) = density.voxel_bounds().unwrap_or((IVec3::ZERO, IVec3::splat(-1)));
    let set = VoxelSet::new(lo - IVec3::ONE, hi + IVec3::ONE);
    let t = *density.transform();
    // Every sample the image may take: adaptive sampling stops on the image's own light.
    render_image_every_sample(
        scene,
        &|r, _| {
            integrator.trace_visiting(r.origin, r.dir, r.jitter, r.time, |s| {
                if s.sigma_t > 0.0 {
                    let i = floor_ivec3(t.index_from_world(s.x).0);
                    for n in 0..8 {
                        set.insert(i + IVec3::new((n >> 2) & 1, (n >> 1) & 1, n & 1));
                    }
                }
            })
        },
        &Silent,
    );
    set
}
