//! The frame pipeline: scene file → loaded grids ([`FrameInputs`]) → the frame's plan
//! ([`RenderPlan`], the last stage that reads the scene) → the level-0 lights (common to every
//! method) → by the plan's method, one function each: `lgh` and `reference`, the lit medium
//! (`lit_frame.rs`: hierarchy → filtered density and shadows, or the exact twin → illumination →
//! passes) → camera march; `pathtrace`, pilot paths → path tracer; `manylight`, lights sampled
//! by power → march. Each stage is timed. The film (tiles, overflow policy) is
//! `film/tiled_film.rs`; the observer, `observer.rs`.

use std::time::Instant;

use glam::IVec3;
use serde::Serialize;

use crate::error::Error;
use crate::grid::{floor_ivec3, SparseGrid, VoxelSet};
use crate::lights::{emissive_lights, PointLight};
use crate::medium::Medium;
use crate::render::film::film_plan::FilmPlan;
use crate::render::film::frame_image::FrameImage;
use crate::render::film::tiled_film::{check_finite, render_deep, render_image, render_image_every_sample};
use crate::render::frame::frame_cost::{
    emissive_voxel_bound, estimate_frame_cost, format_seconds, path_tracer_cost, FrameCost, Limits,
};
use crate::render::frame::frame_inputs::FrameInputs;
use crate::render::frame::frame_plan::{MethodPlan, Purpose, RenderPlan};
use crate::render::frame::lit_frame::{light_marched, LitFrame};
use crate::render::frame::shutter_energy::ShutterEnergy;
use crate::render::lighting::light_source::LightSource;
use crate::render::lighting::scatter_field::ScatterField;
use crate::render::lighting::surface_lighting::SurfaceLighting;
use crate::render::march::integrator::{Integrator, Lighting, RaySample};
use crate::render::march::many_light::ManyLight;
use crate::render::march::path_tracer::PathTracer;
use crate::render::observer::{Progress, Silent};
use crate::scene::{Method, SceneFile};
use crate::shadow::ExactShadowedTwin;
use crate::surface::nearest_hit;
use crate::vdb::CacheFile;
use crate::volume::FrameGrids;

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
#[derive(Debug, Clone)]
pub struct RenderedFrame {
    pub image: FrameImage,
    pub timings: StageTimings,
    pub file: CacheFile,
    pub lights: usize,
    pub cache_voxels: usize,
}

/// Estimates above this many seconds are announced before the work starts.
const ANNOUNCE_SECONDS: f64 = 600.0;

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

/// What every method starts from: the frame's plan and grids, its level-0 lights, the cost
/// estimate and the stage times so far.
pub struct MethodSetup<'a> {
    pub plan: &'a RenderPlan<'a>,
    pub grids: &'a FrameGrids,
    pub progress: Progress<'a>,
    pub lights: Vec<PointLight>,
    /// The emission grid's voxel size (the density's without one).
    pub h0: f32,
    pub cost: FrameCost,
    pub threads: usize,
    pub timings: StageTimings,
}

impl MethodSetup<'_> {
    /// The frame's image, checked (no NaN or infinite pixel), with its stage times: the render
    /// stage is the time since `render_start`.
    fn finish(
        plan: &RenderPlan<'_>,
        image: FrameImage,
        mut timings: StageTimings,
        render_start: Instant,
        (lights, cache_voxels): (usize, usize),
    ) -> Result<RenderedFrame, Error> {
        timings.render = render_start.elapsed().as_secs_f64();
        check_finite(&plan.film, &plan.what, &image)?;
        Ok(RenderedFrame { image, timings, file: plan.film.file.clone(), lights, cache_voxels })
    }
}

/// Loads the frame `scene` describes (`check` on its inputs counted in the load's time), lowers
/// it for `purpose`, prices and sets up its method, and hands `then` the inputs and the setup:
/// what every job on a frame (`render_frame`, `bake_frame`, `render_views`) starts with.
fn with_frame_setup<R>(
    scene: &SceneFile,
    purpose: Purpose,
    progress: Progress<'_>,
    check: impl FnOnce(&FrameInputs<'_>) -> Result<(), Error>,
    then: impl for<'a> FnOnce(&'a FrameInputs<'a>, MethodSetup<'a>) -> Result<R, Error>,
) -> Result<R, Error> {
    let mut timings = StageTimings::default();
    let t = Instant::now();
    let inputs = FrameInputs::load(scene)?;
    check(&inputs)?;
    timings.load = t.elapsed().as_secs_f64();
    let plan = RenderPlan::lower(&inputs, purpose, progress)?;
    let setup = frame_setup(&plan, &inputs.grids, progress, timings)?;
    then(&inputs, setup)
}

/// Renders the frame a scene describes: loads and checks its grids, plans it, estimates its
/// cost, and renders it by its method.
pub fn render_frame(scene: &SceneFile, progress: Progress<'_>) -> Result<RenderedFrame, Error> {
    with_frame_setup(
        scene,
        Purpose::Image,
        progress,
        |_| Ok(()),
        |_, setup| match setup.plan.method {
            MethodPlan::Pathtrace { .. } => render_path_traced(setup),
            MethodPlan::Manylight => render_many_light(setup),
            MethodPlan::Lgh(_) | MethodPlan::Reference { .. } => render_marched(setup),
        },
    )
}

/// `render.method` must be `lgh` for a job that lights the medium with the hierarchy alone
/// (`why` says which): a usage error otherwise, before any frame is read.
fn require_lgh(scene: &SceneFile, why: &str) -> Result<(), Error> {
    if scene.render.method == Method::Lgh {
        return Ok(());
    }
    Err(Error::Usage(format!("{why}: render.method must be \"lgh\", not \"{}\"", scene.render.method.name())))
}

/// A frame's light baked into its medium (`pyrolight bake`): the field and what it took.
pub struct BakedFrame {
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
    require_lgh(scene, "bake lights the medium with the hierarchy")
}

/// Lights the frame a scene describes as `render` does with `render.method = "lgh"` (the
/// hierarchy, shadows, illumination and passes; no camera) and evaluates the light it scatters
/// at every voxel of the density ([`ScatterField`]). A frame without density or scattering
/// bakes an empty field. A cache with a grid the bake cannot copy whole and finite is refused
/// before the light is computed (`crate::vdb::check_bake_input`).
pub fn bake_frame(scene: &SceneFile, progress: Progress<'_>) -> Result<BakedFrame, Error> {
    check_bake_method(scene)?;
    // The bake copies every grid of the file: each must read whole and finite before any
    // light is computed.
    let check = |inputs: &FrameInputs<'_>| Ok(crate::vdb::check_bake_input(&inputs.file)?);
    with_frame_setup(scene, Purpose::Bake, progress, check, |inputs, setup| {
        let plan = setup.plan;
        let sigma_s_per_density = plan.medium.settings.density_scale * plan.medium.albedo();
        let grid = inputs.grids.density().or(plan.model.source()).map(|g| g.name().to_string());
        light_marched(setup, None, |lit| {
            let t = Instant::now();
            let scatter = match lit.plan.medium.density() {
                Some(density) if lit.scatters() => {
                    ScatterField::evaluate(density, sigma_s_per_density, &|x| lit.in_scattered_isotropic(x))
                }
                _ => ScatterField::default(),
            };
            let mut timings = lit.timings;
            timings.render = t.elapsed().as_secs_f64();
            Ok(BakedFrame { scatter, timings, file: lit.plan.film.file.clone(), lights: lit.lights, grid })
        })
    })
}

/// Prices the planned frame and checks it against the limits (the path tracer's once its pilot
/// paths ran), then makes the level-0 lights: none where nothing reads them (the smoke
/// scatters nothing and no surface is lit).
fn frame_setup<'a>(
    plan: &'a RenderPlan<'a>,
    grids: &'a FrameGrids,
    progress: Progress<'a>,
    mut timings: StageTimings,
) -> Result<MethodSetup<'a>, Error> {
    let threads = rayon::current_num_threads();
    let cost = estimate_frame_cost(plan, grids, emissive_voxel_bound(grids, &plan.emission_roles), threads);
    if !matches!(plan.method, MethodPlan::Pathtrace { .. }) {
        check_and_announce(&plan.limits, &plan.what, &cost, threads, progress)?;
    }
    let t = Instant::now();
    let lights = if plan.scatters || plan.surfaces.is_some() { emissive_lights(&plan.model) } else { Vec::new() };
    let h0 = plan.model.voxel_size().unwrap_or(plan.medium.voxel_size());
    timings.lights = t.elapsed().as_secs_f64();
    warn_shutter_energy(plan, grids, progress);
    Ok(MethodSetup { plan, grids, progress, lights, h0, cost, threads, timings })
}

/// Where the blur's advection would change the smoke's mass or light by more than this at a
/// shutter time (a ratio's distance from 1), a warning says so.
const SHUTTER_ENERGY_WARNING: f32 = 0.1;

/// With motion blur, warns (naming the frame) where the advection changes the smoke's mass or
/// emitted light ([`ShutterEnergy`]) by more than [`SHUTTER_ENERGY_WARNING`] at some shutter
/// time: the blurred image then gains light no smoke emitted.
fn warn_shutter_energy(plan: &RenderPlan<'_>, grids: &FrameGrids, progress: Progress<'_>) {
    let (Some(advection), Some(blur)) = (plan.march.motion, plan.film.blur) else { return };
    let (medium, model) = (&plan.medium, &plan.model);
    let Some(energy) = ShutterEnergy::of_frame(medium, model, plan.film.luminance, &advection, blur.interval()) else {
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
            plan.shutter_frames,
            percent(mass),
            percent(light),
            percent(worst),
            at
        ));
    }
}

/// `pathtrace`: pilot paths for the time estimate, then every pixel path traced.
fn render_path_traced(f: MethodSetup<'_>) -> Result<RenderedFrame, Error> {
    let MethodSetup { plan, progress, lights, cost, threads, timings, .. } = f;
    let MethodPlan::Pathtrace { orders } = plan.method else { unreachable!("a path-traced plan") };
    let mut tracer = PathTracer::new(plan.medium, &plan.model, orders, plan.march.background);
    if let Some(advection) = plan.march.motion {
        tracer = tracer.with_motion(advection);
    }
    let collisions = tracer.pilot_collisions(&plan.film.camera, plan.film.seed);
    check_and_announce(
        &plan.limits,
        &plan.what,
        &path_tracer_cost(cost, plan, collisions, threads),
        threads,
        progress,
    )?;
    let t = Instant::now();
    let image = render_image(&plan.film, &|r, rng| tracer.trace(r.origin, r.dir, r.time, rng), progress);
    MethodSetup::finish(plan, image, timings, t, (lights.len(), 0))
}

/// `manylight`: the march with one light sampled by power and one exact shadow ray per sample.
fn render_many_light(f: MethodSetup<'_>) -> Result<RenderedFrame, Error> {
    let MethodSetup { plan, progress, lights, h0, mut timings, .. } = f;
    // `lighting.bounces` is ignored here: `SceneFile::warnings` says so once per run.
    let scattering = plan.scatters && !lights.is_empty();
    let no_lights = [];
    let twin = ExactShadowedTwin::new(if scattering { &lights } else { &no_lights }, &plan.medium, h0);
    let t = Instant::now();
    let many = ManyLight::new(march(plan, Lighting::None), twin);
    timings.lights += t.elapsed().as_secs_f64();
    let t = Instant::now();
    let image = render_image(&plan.film, &|r, rng| many.trace(r.origin, r.dir, r.jitter, r.time, rng), progress);
    MethodSetup::finish(plan, image, timings, t, (lights.len(), 0))
}

/// `lgh` and `reference`: the lit medium, then the camera march (and the surfaces behind it,
/// lit by the same light source).
fn render_marched(f: MethodSetup<'_>) -> Result<RenderedFrame, Error> {
    let plan = f.plan;
    let reads = |density: &SparseGrid| camera_reads(&plan.film, &march(plan, Lighting::None), density);
    light_marched(f, Some(&reads), |lit| marched_frame(lit.plan, &lit, lit.progress))
}

/// The camera march of `plan` (the lit frame's own plan, or another view's: `render_views`)
/// through the lit frame, with the surfaces behind it lit by the same light source, and the
/// deep image where the plan asks for one.
fn marched_frame(plan: &RenderPlan<'_>, lit: &LitFrame<'_>, progress: Progress<'_>) -> Result<RenderedFrame, Error> {
    let t = Instant::now();
    let mut integrator = march(plan, lit.lighting);
    integrator.multiple = lit.multiple;
    let mut integrator = integrator.with_packed_fields();
    if let Some(pyramid) = plan.march.pyramid {
        integrator = integrator.with_footprint_pyramid(plan.march.eye, pyramid.pixel_footprint, pyramid.bias);
    }
    let surfaces = surface_lighting(plan, lit.source, plan.medium, progress);
    let mut image = marched_image(plan, &integrator, surfaces.as_ref(), progress);
    if plan.film.deep_samples > 0 {
        // A second pass over the same camera rays: the volume in front of the surfaces (which
        // are not deep themselves).
        image.deep = Some(render_deep(
            &plan.film,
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
            plan.film.deep_samples as usize,
            progress,
        ));
    }
    MethodSetup::finish(plan, image, lit.timings.clone(), t, (lit.lights, lit.cache_voxels))
}

/// Renders one view of a lit frame: the scene of the view (the frame's scene with another
/// camera, resolution, samples or film keys) and the observer of its march.
pub type ViewRenderer<'r> = dyn Fn(&SceneFile, Progress<'_>) -> Result<RenderedFrame, Error> + Sync + 'r;

/// Lights the frame `scene` describes once (`render.method = "lgh"`: the hierarchy, shadows,
/// illumination cache and passes, none of which depends on the camera) and hands `views` a
/// [`ViewRenderer`] that renders it seen as any scene that differs from `scene` only in what
/// the camera sees, in march time — each view's image is the one `render_frame` makes of that
/// scene, bit for bit, with the stage times of the one lighting — and those stage times. Look
/// development and turntables (the Python module's `Frame`).
pub fn render_views<R>(
    scene: &SceneFile,
    progress: Progress<'_>,
    views: impl FnOnce(&ViewRenderer<'_>, &StageTimings) -> R,
) -> Result<R, Error> {
    require_lgh(scene, "a frame lit once for many views is lit by the hierarchy (the other methods light per camera)")?;
    with_frame_setup(
        scene,
        Purpose::Image,
        progress,
        |_| Ok(()),
        |inputs, setup| {
            light_marched(setup, None, |lit| {
                let view = |view: &SceneFile, progress: Progress<'_>| -> Result<RenderedFrame, Error> {
                    // Its warnings are the frame's, given when it was lit.
                    let view_plan = RenderPlan::lower_view(inputs, view, Purpose::Image, &Silent)?;
                    marched_frame(&view_plan, &lit, progress)
                };
                Ok(views(&view, &lit.timings))
            })
        },
    )
}

/// The camera image of the march `integrator`, with the surfaces (lit by `surfaces`) where a
/// camera ray meets one.
fn marched_image(
    plan: &RenderPlan<'_>,
    integrator: &Integrator<'_>,
    surfaces: Option<&SurfaceLighting<'_>>,
    progress: Progress<'_>,
) -> FrameImage {
    match surfaces {
        None => render_image(&plan.film, &|r, _| integrator.trace(r.origin, r.dir, r.jitter, r.time), progress),
        Some(sl) => render_image(
            &plan.film,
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
    }
}

/// The frame's surfaces lit by `source` at the pixel centres (`SurfaceLighting`), or `None`
/// without surfaces. Without a source (nothing emits) they are black.
fn surface_lighting<'b>(
    plan: &RenderPlan<'_>,
    source: Option<LightSource<'b>>,
    medium: Medium<'b>,
    progress: Progress<'_>,
) -> Option<SurfaceLighting<'b>> {
    let sp = plan.surfaces.as_ref()?;
    let surfaces = sp.surfaces.clone();
    Some(match source {
        Some(src) => SurfaceLighting::build(&plan.film.camera, surfaces, src, medium, sp.query, sp.stride, &|d, n| {
            progress.progress("surfaces", d, n)
        }),
        None => SurfaceLighting::unlit(surfaces),
    })
}

/// The camera march of a frame: `render.step` voxels of the medium, the background, the
/// footprint rule and motion blur and vectors, as the plan says. Every camera march of a frame
/// is built here, so the march that finds the voxels a `reference` reads and the one that
/// renders sample the same points.
fn march<'a>(plan: &'a RenderPlan<'a>, lighting: Lighting<'a>) -> Integrator<'a> {
    let m = &plan.march;
    let mut integrator =
        Integrator::new(plan.medium, &plan.model, lighting, m.step, m.background).with_footprint(m.footprint, m.eye);
    if let Some(velocity) = m.motion_vectors {
        integrator = integrator.with_motion_vectors(velocity);
    }
    match m.motion {
        Some(advection) => integrator.with_motion(advection),
        None => integrator,
    }
}

/// The voxels of `density` whose cached lighting the march of `integrator` reads: the trilinear
/// corners of every march sample with density, over the image's own camera samples (where the
/// samples fall does not depend on the lighting), so a cache evaluated there alone renders the
/// same image.
fn camera_reads(film: &FilmPlan, integrator: &Integrator<'_>, density: &SparseGrid) -> VoxelSet {
    let (lo, hi) = density.voxel_bounds().unwrap_or((IVec3::ZERO, IVec3::splat(-1)));
    let set = VoxelSet::new(lo - IVec3::ONE, hi + IVec3::ONE);
    let t = *density.transform();
    // Every sample the image may take: adaptive sampling stops on the image's own light.
    render_image_every_sample(
        film,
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
