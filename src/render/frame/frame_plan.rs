//! [`RenderPlan`]: a frame lowered once, from its scene and its loaded grids, into every decision
//! the stages after it act on — the film, the camera march with its motion, the surfaces, the
//! limits, the medium and emission, and the method carrying its own plan ([`MethodPlan`]).
//! The planner (this file and `frame_inputs.rs`, which loads the grids the scene binds) is the
//! one place under `render/` that reads the scene file: the pipeline, the cost estimate, the
//! film and everything below them read the plan. The frame's checks that need only the scene
//! and the grids (missing grids, velocity, motion vectors) are made here, once.

use glam::Vec3;

use crate::emission::EmissionModel;
use crate::error::Error;
use crate::lgh::HierarchySettings;
use crate::medium::Medium;
use crate::motion::Advection;
use crate::render::film::camera::Camera;
use crate::render::film::film_plan::FilmPlan;
use crate::render::film::shutter_camera::ShutterCamera;
use crate::render::frame::frame_cost::{default_memory_limit, Limits};
use crate::render::frame::frame_inputs::{advection, velocity_units, FrameInputs};
use crate::render::frame::level_policy::LevelPolicy;
use crate::render::lighting::light_source::SurfaceQuery;
use crate::render::observer::Progress;
use crate::render::scattering::multiple_scattering::MultipleScatteringSettings;
use crate::scene::{LightingSettings, Method, Placement, RenderSettings, SceneFile, SecondaryLights};
use crate::shadow::ShadowSettings;
use crate::surface::Surface;
use crate::vdb::{CacheFile, VdbError};
use crate::volume::{FrameGrids, GridRole, VelocitySource};

/// What a frame is lowered for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// `render`: the camera image (and its deep image).
    Image,
    /// `bake`: the light scattered at every voxel; no camera image, so none is priced.
    Bake,
    /// `lights`: the hierarchy of the frame's emission (whatever `render.method` says), and its
    /// shadows; the grids it reads are the emission's (and the density for shadows), so none
    /// is missing.
    Lights,
}

/// The footprint pyramid's query (`render.footprint_filter`, `lgh` only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PyramidPlan {
    /// A pixel's footprint at unit distance, world units.
    pub pixel_footprint: f32,
    /// `render.footprint_bias`, levels.
    pub bias: f32,
}

/// What the camera march integrates and how.
#[derive(Debug, Clone, Copy)]
pub struct MarchPlan<'g> {
    /// `render.step`: the step in voxels of the medium.
    pub step_voxels: f32,
    /// The step in world units.
    pub step: f32,
    /// `render.footprint` × a pixel's footprint at unit distance (world units).
    pub footprint: f32,
    /// The camera's position, world units.
    pub eye: Vec3,
    /// Radiance behind the volume (`render.background`).
    pub background: Vec3,
    /// The medium advected over the shutter: motion blur with a velocity grid.
    pub motion: Option<Advection<'g>>,
    /// The frame's velocity at its own time, for motion vectors.
    pub motion_vectors: Option<Advection<'g>>,
    /// The footprint pyramid; `None`: the voxels at every distance.
    pub pyramid: Option<PyramidPlan>,
}

/// The planes beside the smoke and how their lighting is queried.
#[derive(Debug, Clone)]
pub struct SurfacePlan {
    pub surfaces: Vec<Surface>,
    /// `lighting.surface_alpha` and `lighting.surface_near_shadow`.
    pub query: SurfaceQuery,
    /// `lighting.surface_stride`, pixels.
    pub stride: u32,
}

/// Where the illumination cache evaluates each level (lgh.md §9; `LatticePlan`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeKeys {
    /// `lighting.lattice`: spacing in level spacings; 0 every voxel.
    pub fraction: f32,
    /// `lighting.top_lattice`: the fire's top level's and above, relative to `fraction`.
    pub top: f32,
    /// `lighting.near_shadow`.
    pub near_shadow: bool,
    /// `lighting.refine_depth`, optical depth; 0 interpolates everywhere.
    pub refine_depth: f32,
}

/// The multiple-scattering passes (lgh.md §5): the scene's in thin smoke, those the thick-smoke
/// rules were fitted to in thick smoke (`thick_smoke::thin_lattice_weight` blends them).
#[derive(Debug, Clone)]
pub struct PassesPlan {
    /// The scene's passes. Their `l_min_ms` is the key (`lighting.l_min_ms`) until each frame
    /// places them (`at_levels`), as is their `top_level`.
    pub thin: MultipleScatteringSettings,
    /// The fitted passes: the passes' keys at their defaults, on twice the lattice spacing.
    pub thick: MultipleScatteringSettings,
    /// The scene's pass keys the fitted passes replace, as `lighting.key = value`.
    pub unfitted: Vec<String>,
}

/// `lgh`: the hierarchy, its shadows, the illumination cache and the passes.
#[derive(Debug, Clone)]
pub struct LghPlan {
    pub hierarchy: HierarchySettings,
    pub levels: LevelPolicy,
    /// `lighting.alpha`: the query's accuracy knob (r_ℓ = α·h_ℓ, lgh.md Eq. 3).
    pub alpha: f32,
    /// `[lighting.shadows]`.
    pub shadows: ShadowSettings,
    pub lattices: LatticeKeys,
    /// `lighting.placement = "cache"` (else per march sample).
    pub cache: bool,
    /// `lighting.bounces` > 0.
    pub passes: Option<PassesPlan>,
}

/// The method, with what it alone needs.
#[derive(Debug, Clone)]
pub enum MethodPlan {
    Lgh(Box<LghPlan>),
    /// The exact twin (single scattering): `cache` as `LghPlan::cache`.
    Reference {
        cache: bool,
    },
    /// The path tracer with this many scattering orders (`render.max_bounces` + 1; 0 without
    /// scattering).
    Pathtrace {
        orders: u32,
    },
    /// One light sampled by power and one exact shadow ray per march sample.
    Manylight,
}

/// A frame, lowered.
pub struct RenderPlan<'g> {
    /// "frame 16 (explosion.0016.vdb)", for messages.
    pub what: String,
    /// What the frame is lowered for.
    pub purpose: Purpose,
    pub film: FilmPlan,
    pub march: MarchPlan<'g>,
    pub medium: Medium<'g>,
    pub model: EmissionModel<'g>,
    /// The role of the grid the fire's temperature is read from (the cost's stray voxels).
    pub fire_grid: GridRole,
    /// The roles of the grids the emission reads (the lights' bound).
    pub emission_roles: Vec<GridRole>,
    /// `None`: no surfaces.
    pub surfaces: Option<SurfacePlan>,
    pub limits: Limits,
    pub method: MethodPlan,
    /// The smoke scatters: scattering on, some albedo and the frame has density.
    pub scatters: bool,
    /// `motion_blur.shutter`: how long the shutter is open, frames (for messages).
    pub shutter_frames: f32,
}

impl<'g> RenderPlan<'g> {
    /// Checks the loaded frame (missing grids, velocity, motion vectors; warned or refused)
    /// and lowers it.
    pub fn lower(inputs: &'g FrameInputs<'_>, purpose: Purpose, progress: Progress<'_>) -> Result<Self, Error> {
        Self::lower_view(inputs, inputs.scene, purpose, progress)
    }

    /// [`lower`](Self::lower) with the settings of `view`, a scene that differs from the
    /// frame's only in what the camera sees (`[camera]`, `render.spp`, the film's keys): the plan
    /// of another view of the same grids, whose march reads a lighting built once
    /// (`render_views`).
    pub fn lower_view(
        inputs: &'g FrameInputs<'_>,
        view: &SceneFile,
        purpose: Purpose,
        progress: Progress<'_>,
    ) -> Result<Self, Error> {
        let scene = view;
        let grids = &inputs.grids;
        if purpose != Purpose::Lights {
            warn_missing_grids(scene, grids, progress)?;
            warn_velocity(scene, grids, progress);
        }
        let medium = inputs.medium();
        let model = inputs.emission();
        let film = film_plan(scene);
        let scatters = scene.smoke_scatters() && grids.density().is_some();
        let (hierarchy, density_scale) = (inputs.hierarchy_settings(&model), medium.settings.density_scale);
        let method = match purpose {
            Purpose::Lights => MethodPlan::Lgh(Box::new(lgh_plan(&scene.lighting, hierarchy, density_scale))),
            _ => method_plan(scene, hierarchy, density_scale, scatters),
        };
        let image = purpose == Purpose::Image;
        let pyramid = (image && scene.render.footprint_filter && scene.render.method == Method::Lgh)
            .then(|| PyramidPlan { pixel_footprint: film.camera.pixel_footprint(), bias: scene.render.footprint_bias });
        let march = MarchPlan {
            step_voxels: scene.render.step,
            step: scene.render.step * medium.voxel_size(),
            footprint: scene.render.footprint * film.camera.pixel_footprint(),
            eye: Vec3::from(scene.camera.position),
            background: Vec3::from(scene.render.background),
            motion: grids.velocity().filter(|_| scene.motion_blur.blurs()).map(|v| advection(scene, v)),
            motion_vectors: grids
                .velocity()
                .filter(|_| scene.output.motion_vectors)
                .map(|v| Advection::new(v, velocity_units(scene), 0.0)),
            pyramid,
        };
        let surfaces = (!scene.surface.is_empty()).then(|| SurfacePlan {
            surfaces: scene.surface.iter().map(Surface::new).collect(),
            query: SurfaceQuery { alpha: scene.lighting.surface_alpha, near_cells: scene.lighting.surface_near_shadow },
            stride: scene.lighting.surface_stride,
        });
        Ok(RenderPlan {
            what: frame_name(&inputs.file),
            purpose,
            film,
            march,
            medium,
            model,
            fire_grid: scene.volume.emission.kelvin.source(),
            emission_roles: scene.volume.emission.roles(),
            surfaces,
            limits: limits(&scene.render),
            method,
            scatters,
            shutter_frames: scene.motion_blur.shutter,
        })
    }

    /// The `lgh` plan, if that is the method.
    pub fn lgh(&self) -> Option<&LghPlan> {
        match &self.method {
            MethodPlan::Lgh(p) => Some(p),
            _ => None,
        }
    }

    /// Whether the lighting is cached per voxel (`lighting.placement = "cache"`) rather than
    /// evaluated at every march sample.
    pub fn caches_lighting(&self) -> bool {
        matches!(self.method, MethodPlan::Reference { cache: true }) || self.lgh().is_some_and(|lgh| lgh.cache)
    }

    /// Whether the frame makes a camera image (a bake makes none).
    pub fn makes_image(&self) -> bool {
        self.purpose == Purpose::Image
    }
}

/// The film of a scene's frame.
pub fn film_plan(scene: &SceneFile) -> FilmPlan {
    let camera = Camera::new(&scene.camera);
    FilmPlan {
        camera,
        shutter: shutter_camera(scene),
        next_camera: next_camera(scene).unwrap_or(camera),
        blur: scene.motion_blur.blurs().then_some(scene.motion_blur),
        spp: scene.render.spp,
        seed: scene.render.seed,
        adaptive_threshold: scene.render.adaptive_threshold,
        luminance: scene.volume.emission.color_space.luminance_weights(),
        half: scene.output.half,
        motion_vectors: scene.output.motion_vectors,
        surface_planes: !scene.surface.is_empty() && matches!(scene.render.method, Method::Lgh | Method::Reference),
        deep_samples: scene.output.deep_samples,
        file: scene.cache_file(),
        frame: scene.frame,
    }
}

/// The limits of `render.memory_limit` (GiB; absent: 90% of the memory available) and
/// `render.time_limit` (hours); 0 is no limit.
fn limits(render: &RenderSettings) -> Limits {
    let gib = 1024f64.powi(3);
    let memory_bytes = match render.memory_limit {
        Some(l) if l > 0.0 => Some(l as f64 * gib),
        Some(_) => None,
        None => default_memory_limit(),
    };
    let seconds = (render.time_limit > 0.0).then_some(render.time_limit as f64 * 3600.0);
    Limits { memory_bytes, seconds }
}

/// The method's plan from the scene's `[render]` and `[lighting]` keys; `hierarchy` is the
/// frame's hierarchy layout, σt per unit density is `density_scale` and `scatters` says the
/// smoke scatters.
fn method_plan(scene: &SceneFile, hierarchy: HierarchySettings, density_scale: f32, scatters: bool) -> MethodPlan {
    let l = &scene.lighting;
    let cache = l.placement == Placement::Cache;
    match scene.render.method {
        Method::Lgh => MethodPlan::Lgh(Box::new(lgh_plan(l, hierarchy, density_scale))),
        Method::Reference => MethodPlan::Reference { cache },
        // render.max_bounces N renders N + 1 scattering orders, as Cycles' "volume bounces N".
        Method::Pathtrace => {
            MethodPlan::Pathtrace { orders: if scatters { scene.render.max_bounces.saturating_add(1) } else { 0 } }
        }
        Method::Manylight => MethodPlan::Manylight,
    }
}

/// The `lgh` plan of the `[lighting]` keys `l` on a frame whose hierarchy layout is
/// `hierarchy` (`frame_inputs::hierarchy_settings`), σt per unit density `density_scale`.
pub fn lgh_plan(l: &LightingSettings, hierarchy: HierarchySettings, density_scale: f32) -> LghPlan {
    let luminance = hierarchy.luminance;
    LghPlan {
        hierarchy,
        levels: level_policy(l),
        alpha: l.alpha,
        shadows: l.shadows,
        lattices: LatticeKeys {
            fraction: l.lattice,
            top: l.top_lattice,
            near_shadow: l.near_shadow,
            refine_depth: l.refine_depth,
        },
        cache: l.placement == Placement::Cache,
        passes: (l.bounces > 0).then(|| passes_plan(l, luminance, density_scale)),
    }
}

/// The level keys of `l`.
pub fn level_policy(l: &LightingSettings) -> LevelPolicy {
    let d = LightingSettings::default();
    LevelPolicy {
        l_min: l.l_min,
        levels: l.levels,
        top_level: l.top_level,
        shot_fire_level: l.shot_fire_level,
        shot_fire_depth: l.shot_fire_depth,
        first_on_lattice: l.first_on_lattice,
        coarse_cache: l.coarse_cache && l.lattice > 0.0,
        defaults: (d.l_min, d.levels),
        changed: [changed_key("l_min", l.l_min, d.l_min), changed_key("levels", l.levels, d.levels)],
    }
}

/// The passes of `l` (its `*_ms` keys and those the passes share with single scattering) and
/// the fitted passes beside them; `luminance` weighs the channels, σt per unit density is
/// `density_scale`.
fn passes_plan(l: &LightingSettings, luminance: Vec3, density_scale: f32) -> PassesPlan {
    let fitted = with_fitted_passes(l);
    PassesPlan {
        thin: pass_settings(l, luminance, density_scale),
        thick: MultipleScatteringSettings {
            lattice: 2.0 * fitted.lattice_ms,
            order_bound: false,
            ..pass_settings(&fitted, luminance, density_scale)
        },
        unfitted: unfitted_passes(l),
    }
}

/// The passes' settings from `[lighting]` keys, before their first level is known
/// ([`MultipleScatteringSettings::at_levels`]).
fn pass_settings(l: &LightingSettings, luminance: Vec3, density_scale: f32) -> MultipleScatteringSettings {
    MultipleScatteringSettings {
        bounces: l.bounces,
        l_min_ms: l.l_min_ms,
        alpha: l.alpha,
        top_level: l.top_level,
        luminance,
        lattice: l.lattice_ms,
        near_shadow: l.near_shadow_ms.then_some(density_scale),
        tail: l.tail_ms,
        vertex_lights: l.lights_ms == SecondaryLights::Vertices,
        balance: l.balance_ms,
        diffusion: l.diffusion_ms,
        order_bound: true,
        shadows: l.shadows,
    }
}

/// `l` with the passes' keys at the values the thick-smoke rules (`scattering::thick_smoke`:
/// the energy balance, the geometric and the diffusion tails) were fitted at, their defaults:
/// `l_min_ms`, `lattice_ms` (thick smoke runs on twice it), `lights_ms` and `near_shadow_ms`.
fn with_fitted_passes(l: &LightingSettings) -> LightingSettings {
    let d = LightingSettings::default();
    LightingSettings {
        l_min_ms: d.l_min_ms,
        lattice_ms: d.lattice_ms,
        lights_ms: d.lights_ms,
        near_shadow_ms: d.near_shadow_ms,
        ..l.clone()
    }
}

/// The passes' keys [`with_fitted_passes`] replaces, as `lighting.key = value` (none at the
/// defaults; `lights_ms = "voxels"` only where it changes something: at `l_min_ms` 0 the
/// vertices are the voxels).
fn unfitted_passes(l: &LightingSettings) -> Vec<String> {
    let d = LightingSettings::default();
    let voxels = l.lights_ms != d.lights_ms && l.l_min_ms > 0;
    [
        changed_key("l_min_ms", l.l_min_ms, d.l_min_ms),
        changed_key("lattice_ms", l.lattice_ms, d.lattice_ms),
        voxels.then(|| "lighting.lights_ms = \"voxels\"".to_string()),
        changed_key("near_shadow_ms", l.near_shadow_ms, d.near_shadow_ms),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// `lighting.key = value` where the scene's `value` is not the `default`.
fn changed_key<T: PartialEq + std::fmt::Display>(key: &str, value: T, default: T) -> Option<String> {
    (value != default).then(|| format!("lighting.{key} = {value}"))
}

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

/// Warns where motion blur's velocity is clamped, where motion vectors cannot be written, and
/// where blur or motion vectors are asked for without a velocity grid.
fn warn_velocity(scene: &SceneFile, grids: &FrameGrids, progress: Progress<'_>) {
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
}

/// The camera over the shutter of the scene's frame: still, or with motion blur and a
/// `camera.file`, moving between the file's cameras at the frames the shutter spans.
pub fn shutter_camera(scene: &SceneFile) -> ShutterCamera {
    let still = Camera::new(&scene.camera);
    // A single render's frame is the one its cache's name carries (as its camera is).
    let frame = scene.frame.or(scene.cache_file().frame);
    let moving = (scene.motion_blur.blurs()).then_some(()).and(scene.camera_track.as_ref()).zip(frame);
    let Some((track, frame)) = moving else {
        return ShutterCamera::still(still);
    };
    let (open, close) = scene.motion_blur.interval();
    let (start, end) = (open.floor() as i64, close.ceil() as i64);
    // The frame's own camera is the scene's; a frame the file lacks keeps the camera of
    // the covered frame nearer the frame.
    let found: Vec<Option<Camera>> = (start..=end)
        .map(|k| match k {
            0 => Some(still),
            _ => track.camera(frame + k, &scene.camera).ok().map(|mut c| {
                c.resolution = scene.camera.resolution;
                c.pixel_aspect = scene.camera.pixel_aspect;
                Camera::new(&c)
            }),
        })
        .collect();
    let own = (-start) as usize;
    let mut keys = vec![still; found.len()];
    for i in (0..own).rev() {
        keys[i] = found[i].unwrap_or(keys[i + 1]);
    }
    for i in own + 1..found.len() {
        keys[i] = found[i].unwrap_or(keys[i - 1]);
    }
    ShutterCamera::moving(still, keys, start)
}

/// The camera one frame after the scene's (a `camera.file` camera that has that frame), for
/// motion vectors; `None` when the camera is still or the file lacks the frame.
pub fn next_camera(scene: &SceneFile) -> Option<Camera> {
    let frame = scene.frame.or(scene.cache_file().frame)?;
    let mut c = scene.camera_track.as_ref()?.camera(frame + 1, &scene.camera).ok()?;
    c.resolution = scene.camera.resolution;
    c.pixel_aspect = scene.camera.pixel_aspect;
    Some(Camera::new(&c))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Thick smoke's passes take the keys its rules were fitted at, the defaults, and keep the
    /// scene's others; only the keys that change something are named.
    #[test]
    fn the_fitted_passes_are_the_defaults_and_the_others_are_named() {
        let d = LightingSettings::default();
        assert!(unfitted_passes(&d).is_empty());
        assert_eq!(with_fitted_passes(&d), d);
        let knobs = LightingSettings {
            l_min_ms: 2,
            lattice_ms: 0.0,
            lights_ms: SecondaryLights::Voxels,
            near_shadow_ms: true,
            bounces: 5,
            alpha: 3.0,
            ..d.clone()
        };
        assert_eq!(
            unfitted_passes(&knobs),
            [
                "lighting.l_min_ms = 2",
                "lighting.lattice_ms = 0",
                "lighting.lights_ms = \"voxels\"",
                "lighting.near_shadow_ms = true"
            ]
        );
        assert_eq!(with_fitted_passes(&knobs), LightingSettings { bounces: 5, alpha: 3.0, ..d.clone() });
        let level0 = LightingSettings { l_min_ms: 0, lights_ms: SecondaryLights::Voxels, ..d.clone() };
        assert_eq!(unfitted_passes(&level0), ["lighting.l_min_ms = 0"]);
    }
}
