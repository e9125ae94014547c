//! [`SceneFile`]: every setting of a render, with units and defaults (documented in the README).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{CameraTrack, HostPreset, KeyOrigin, SceneFlags};
use crate::emission::EmissionSettings;
use crate::error::Error;
use crate::medium::MediumSettings;
use crate::motion::MotionBlurSettings;
use crate::shadow::ShadowSettings;
use crate::surface::SurfaceSettings;
use crate::vdb::CacheFile;
use crate::volume::{GridBinding, GridPlacement, GridRole, VelocityUnit, VolumeTransform, VoxelCenters};

/// `[camera]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraSettings {
    /// Eye position (world units). Default (2, −3.5, 1.5).
    pub position: [f32; 3],
    /// Point looked at (world units). Default (2, 2, 1.5).
    pub look_at: [f32; 3],
    /// Up direction. Default +Z.
    pub up: [f32; 3],
    /// Horizontal field of view (degrees). Default 40 unless `focal_length` is given.
    pub fov: Option<f32>,
    /// Focal length (mm); with `aperture` it sets the field of view.
    pub focal_length: Option<f32>,
    /// Horizontal film aperture (mm). Default 36.
    pub aperture: f32,
    /// Image size in pixels (width, height). Default 960 × 540.
    pub resolution: [u32; 2],
    /// Pixel width / pixel height. Default 1.
    pub pixel_aspect: f32,
    /// A per-frame camera file (JSON, relative to the scene file; see [`CameraTrack`]): its
    /// values for the frame rendered replace these. Default none.
    pub file: Option<String>,
}

impl Default for CameraSettings {
    fn default() -> Self {
        CameraSettings {
            position: [2.0, -3.5, 1.5],
            look_at: [2.0, 2.0, 1.5],
            up: [0.0, 0.0, 1.0],
            fov: None,
            focal_length: None,
            aperture: 36.0,
            resolution: [960, 540],
            pixel_aspect: 1.0,
            file: None,
        }
    }
}

impl CameraSettings {
    /// Horizontal field of view in degrees.
    pub fn horizontal_fov(&self) -> f32 {
        match (self.fov, self.focal_length) {
            (Some(f), _) => f,
            (None, Some(fl)) => (2.0 * (self.aperture / (2.0 * fl)).atan()).to_degrees(),
            (None, None) => 40.0,
        }
    }
}

/// `[volume]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VolumeSettings {
    /// The VDB cache (relative to the scene file). Required.
    pub path: String,
    /// The simulation tool's conventions (grid names, Kelvin mapping): `blender_mantaflow`
    /// (default) or `houdini_pyro`.
    pub preset: HostPreset,
    /// Which grid plays which role (`[volume.grids]`: density, temperature, flame).
    pub grids: GridBinding,
    /// Where a voxel's value sits: `auto` (default: `cell` for Blender Mantaflow caches, else
    /// `index`), `index` (OpenVDB, Houdini) or `cell` (index + ½, Blender).
    pub voxel_centers: VoxelCenters,
    /// `[volume.transform]`: the cache's placement in the shot (default none).
    pub transform: VolumeTransform,
    /// σt = density × `density_scale` (per world unit). Default 1.
    pub density_scale: f32,
    /// Single-scattering albedo per RGB channel. Default 0.5 grey.
    pub albedo: [f32; 3],
    /// Henyey–Greenstein g. Default 0.
    pub g: f32,
    /// `[volume.emission]`.
    pub emission: EmissionSettings,
    /// What the velocity grid's values are (motion blur): `second` or `frame` (world units per
    /// second or per frame) or `voxels_per_frame` (the grid's voxels). Default: the preset's
    /// (Blender Mantaflow `voxels_per_frame`, Houdini Pyro `second`).
    pub velocity_unit: Option<VelocityUnit>,
    /// Multiplies the velocity. Default: the preset's (Blender Mantaflow 0.08, measured;
    /// Houdini Pyro 1).
    pub velocity_scale: Option<f32>,
    /// Velocities longer than this (the grid's own units, before the scale) are shortened to
    /// it, as a simulation's rare spikes would smear the whole frame. 0 = none (default).
    pub velocity_outlier_threshold: f32,
}

impl Default for VolumeSettings {
    fn default() -> Self {
        let m = MediumSettings::default();
        VolumeSettings {
            path: String::new(),
            preset: HostPreset::default(),
            grids: GridBinding::default(),
            voxel_centers: VoxelCenters::default(),
            transform: VolumeTransform::default(),
            density_scale: m.density_scale,
            albedo: m.albedo,
            g: m.g,
            emission: EmissionSettings::default(),
            velocity_unit: None,
            velocity_scale: None,
            velocity_outlier_threshold: 0.0,
        }
    }
}

impl VolumeSettings {
    /// The grid roles a render of this volume reads: the density and what the emission needs.
    pub fn roles(&self) -> Vec<GridRole> {
        let mut r = self.emission.roles();
        r.push(GridRole::Density);
        r.sort();
        r.dedup();
        r
    }

    /// Where the cache's voxels go in the world.
    pub fn placement(&self) -> GridPlacement {
        GridPlacement::new(self.voxel_centers, &self.transform)
    }

    pub fn medium(&self) -> MediumSettings {
        MediumSettings { density_scale: self.density_scale, albedo: self.albedo, g: self.g }
    }

    /// The velocity's unit and scale: as given, else the preset's.
    pub fn velocity(&self) -> (VelocityUnit, f32) {
        let (unit, scale) = self.preset.velocity();
        (self.velocity_unit.unwrap_or(unit), self.velocity_scale.unwrap_or(scale))
    }
}

/// Where in-scattered light is evaluated (lgh.md §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// (b) Once per voxel of the medium, interpolated by the march (default).
    #[default]
    Cache,
    /// (a) At every camera march sample.
    Sample,
}

/// Where the multiple-scattering passes put their secondary lights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SecondaryLights {
    /// One per scattering voxel; the hierarchy sums them up to level ℓmin_ms.
    Voxels,
    /// One per vertex of level ℓmin_ms, from the density filtered to that level there (the
    /// companion notes' rule; default).
    #[default]
    Vertices,
}

/// `[lighting]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingSettings {
    /// Accuracy knob α ≥ 1 (r_ℓ = α·h_ℓ). Default 2.
    pub alpha: f32,
    /// First hierarchy level used. Default 0; raised by `levels`.
    pub l_min: usize,
    /// At most this many levels, the fire's top level's and those below it, light the medium:
    /// the first level used is max(`l_min`, fire top − `levels` + 1), raised only while its
    /// cells stay optically thin where the fire is (`level_policy::thin_level`), and with
    /// `first_on_lattice` it is evaluated on its lattice. The fire's top level is the level
    /// its largest fire spans (`LightHierarchy::fire_top_level`: a stray emissive voxel, a
    /// second fire far from the first, or a `top_level` raised above it for a shot, does not
    /// move it; a shot uses its frames' largest). It follows the fire's extent, so a finer
    /// simulation of the same fire gets lights and lighting as fine as the default's and no
    /// finer: the lighting's cost follows the fire, not the simulation's resolution. Default 6:
    /// the shared res-64 and res-128 caches keep level 0, res-256 starts at level 1 (measured:
    /// `benches/RESULTS.md`, "Scene keys' defaults").
    pub levels: usize,
    /// Top level ℓmax; default from the emissive extent. Fix it for a whole shot.
    pub top_level: Option<usize>,
    /// `cache` (default) or `sample`.
    pub placement: Placement,
    /// Illumination cache only: level ℓ is evaluated on a lattice of spacing `lattice`·h_ℓ
    /// (rounded down to a power of two of voxels, never below one voxel) and interpolated to
    /// the voxels; the first used level is always evaluated at every voxel; 0 evaluates every
    /// level at every voxel. Unitless, default 1 (measured: see `benches/RESULTS.md`).
    pub lattice: f32,
    /// The lattice spacing of the fire's top level and the levels above it, relative to the
    /// other levels' (`lattice`): the fire's top level lights the far field beyond the fire, and
    /// on the lattice of its own spacing its blend weight's rise (over one spacing) lies within
    /// one cell, so these levels are evaluated on a finer lattice (they have the fewest
    /// points). Unitless, > 0 and ≤ 1, default 0.5 (the lattice of the level below); 1 = as
    /// `lattice`.
    pub top_lattice: f32,
    /// With `lattice`: each coarse-lattice light's shadow stops short of the lattice point by
    /// the lattice spacing (at most 4 voxels), and every voxel applies that last stretch itself
    /// through the unfiltered density, per direction the light comes from (six axis bins), so
    /// self-shadowing finer than the lattice is kept. Default true.
    pub near_shadow: bool,
    /// With `lattice`: near a sheet of smoke up to three voxels thin that stands this optical
    /// depth (σt·h) or more above the density on both sides, the thin voxels within one lattice
    /// cell of it evaluate the coarse levels themselves instead of interpolating them (in full
    /// from twice it), so the sheet's shadow is not lit through. Unitless, ≥ 0, default 2;
    /// 0 interpolates everywhere.
    pub refine_depth: f32,
    /// With `lattice`: a first level that `levels` raised above `l_min` is evaluated on its
    /// lattice too, instead of at every voxel (lighting at the resolution of the levels the cap
    /// keeps, density at its own); a first level the scene asks for with `l_min` stays at the
    /// voxels. Default true.
    pub first_on_lattice: bool,
    /// With `first_on_lattice`: a first level ℓ ≥ 2 that `levels` raised lights the medium no
    /// finer than h_ℓ, so the illumination cache and the multiple-scattering passes are
    /// evaluated on the density filtered to that level (ρ_ℓ, stored at spacing h_ℓ/2 =
    /// 2^(ℓ−1) voxels) instead of at every voxel, and the march interpolates them there;
    /// density and emission are still read at the voxels. Their cost then follows the fire,
    /// not the simulation's resolution. Default true.
    pub coarse_cache: bool,
    /// Lights of the `merge_levels` finest levels dimmer than `merge_dim` times their level's
    /// brightest merge, per cell of the next level, into one light of their summed intensity
    /// (level totals unchanged; lgh.md §7). Fraction, default 0 (off): it saves little time
    /// and raises the frame-to-frame error (`tests/it/stability.rs`).
    pub merge_dim: f32,
    /// How many of the finest levels `merge_dim` applies to. Default 2.
    pub merge_levels: usize,
    /// Single scattering on (default) or off (emission only).
    pub scattering: bool,
    /// The surfaces' (`[[surface]]`) irradiance is evaluated where rays through film positions
    /// every `surface_stride` pixels meet them, and interpolated between (1: every pixel
    /// centre). Pixels, default 4 (see the README's "A ground that catches the fire").
    pub surface_stride: u32,
    /// A surface point's shadow from each light of the hierarchy ends in an exact march through
    /// the unfiltered density over this many of the light's level spacings (the filtered
    /// density smears the smoke's edge where a surface touches it). Cells, default 2; 0: the
    /// filtered shadow all the way.
    pub surface_near_shadow: f32,
    /// The accuracy knob α of the hierarchy's query at surface points (the medium's is
    /// `alpha`): a ground just under the smoke sits in the fine levels' near field. Default 4.
    pub surface_alpha: f32,
    /// `lgh` with placement `cache`: passes of multiple scattering after single scattering
    /// (lgh.md §5), so N renders N + 1 scattering orders, as `render.max_bounces` — and, with
    /// `tail_ms` (default), the orders after those as a geometric tail. No pass runs when the
    /// albedo is 0. Default 2 (the dense look's error against the path tracer falls from ~60%
    /// to ~3% for 1.2× the single-scattered frame). 0 renders single scattering, what
    /// `reference` and the Cycles comparisons compute.
    pub bounces: usize,
    /// First hierarchy level of the multiple-scattering passes' secondary lights (Eq. 3 blend
    /// there, r_0 replaced by r_ℓmin_ms; every level evaluated on its lattice), raised by as
    /// many levels as `levels` raises the single scattering's first level
    /// (`LevelPolicy::first_level_ms`). Default 1 (0 costs twice as much for no gain, 2 errs
    /// twice as much). Thin smoke only, as `lattice_ms`. At or above the level the smoke's
    /// extent spans, the passes start a level below it (warned).
    pub l_min_ms: usize,
    /// `lighting.lattice` of the multiple-scattering passes (their light is smooth: every
    /// level, the first included, on a lattice of spacing `lattice_ms`·h_ℓ) in thin smoke;
    /// smoke a mean free path thick across its densest cell runs its passes on twice each
    /// level's spacing whatever this says, with `l_min_ms`, `lights_ms` and `near_shadow_ms`
    /// at their defaults too (blended from σt·h 0.5 to 1, `thick_smoke::thin_lattice_weight`;
    /// the rules its energy balance and tails were fitted to, warned where the scene asks for
    /// others: `frame_plan::with_fitted_passes`). Unitless, ≥ 0; 0 = every voxel. Default 1: a
    /// level's blend weight rises over one of its spacings, which a lattice of two spacings
    /// cannot follow.
    pub lattice_ms: f32,
    /// `lighting.near_shadow` of the multiple-scattering passes. Default false: it errs more
    /// than without and costs 1.6× a pass. Thin smoke only, as `lattice_ms`.
    pub near_shadow_ms: bool,
    /// After the last pass, the remaining scattering orders as a geometric series: the last
    /// pass's fluence × r/(1 − r), r the ratio of the light its fluence scatters to the light
    /// the one before scattered (at most 0.9). Default true.
    pub tail_ms: bool,
    /// `voxels` or `vertices` (see [`SecondaryLights`]); default `vertices` (as accurate as
    /// `voxels`, the same time). Thin smoke only, as `lattice_ms`.
    pub lights_ms: SecondaryLights,
    /// Each pass delivers to the smoke the light its secondary lights do not lose out of it
    /// (their power × (1 − the escape of their footprint)), where the densest cell of the
    /// passes' grid is optically thick (σt·h from 0.5, in full from 1): the centre-to-centre
    /// transport between such cells loses light. Default true; false keeps each pass as the
    /// hierarchy computes it.
    pub balance_ms: bool,
    /// With `tail_ms`, where the orders after the passes outweigh them (the ratio of the last
    /// two from 0.75, in full from 0.85) and the albedo is near 1 (from 0.9, in full from
    /// 0.97), below cells opaque within a voxel (σt·h fading from 8 to 30), the orders after
    /// the last pass are solved as flux-limited diffusion over the voxels instead of the
    /// geometric series (blended between): there light passes through hundreds of orders
    /// that the series of the first orders' ratio cannot follow.
    /// Default true; false keeps the geometric tail everywhere.
    pub diffusion_ms: bool,
    /// `[lighting.shadows]`.
    pub shadows: ShadowSettings,
    /// Not a key: the fire top level of a whole shot (the largest of its frames'), set by a
    /// `--frames` batch so that every frame and chunk of the shot lights from the same first
    /// level; `None` takes each frame's own.
    #[serde(skip)]
    pub shot_fire_level: Option<usize>,
    /// Not a key: the fire's optical depth per voxel over a whole shot (the largest of its
    /// frames'), set by a `--frames` batch so that the levels cap stops at the same level in
    /// every frame (no popping where a frame's smoke crosses the thin-cell depth); `None` takes
    /// each frame's own.
    #[serde(skip)]
    pub shot_fire_depth: Option<f32>,
}

impl Default for LightingSettings {
    fn default() -> Self {
        LightingSettings {
            alpha: 2.0,
            l_min: 0,
            levels: 6,
            top_level: None,
            placement: Placement::Cache,
            lattice: 1.0,
            top_lattice: 0.5,
            near_shadow: true,
            refine_depth: 2.0,
            first_on_lattice: true,
            coarse_cache: true,
            merge_dim: 0.0,
            merge_levels: 2,
            scattering: true,
            surface_stride: 4,
            surface_near_shadow: 2.0,
            surface_alpha: 4.0,
            bounces: 2,
            l_min_ms: 1,
            lattice_ms: 1.0,
            near_shadow_ms: false,
            tail_ms: true,
            lights_ms: SecondaryLights::Vertices,
            balance_ms: true,
            diffusion_ms: true,
            shadows: ShadowSettings::default(),
            shot_fire_level: None,
            shot_fire_depth: None,
        }
    }
}

/// How lighting is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The Lighting Grid Hierarchy with shadows (default).
    #[default]
    Lgh,
    /// Every level-0 light with exact transmittance (slow; the reference).
    Reference,
    /// Unbiased volumetric path tracing, any number of scattering orders (`render.max_bounces`).
    Pathtrace,
    /// Many-light Monte Carlo: the `reference`'s single scattering with one light (chosen by
    /// power) and one exact shadow ray per camera sample.
    Manylight,
}

impl Method {
    /// The name the scene file spells it with (`render.method`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Lgh => "lgh",
            Method::Reference => "reference",
            Method::Pathtrace => "pathtrace",
            Method::Manylight => "manylight",
        }
    }
}

/// `[render]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    /// `lgh` (default), `reference`, `pathtrace` or `manylight`.
    pub method: Method,
    /// `pathtrace` only: N renders N + 1 scattering orders of the emission (a path ends at its
    /// next real collision after N + 1 scatterings), as Blender Cycles' "volume bounces N"
    /// (measured, ../shared/design/cycles-notes.md §1): 0 is single scattering; emission
    /// alone is `lighting.scattering = false`. Default 16, at most 65536 (thick white smoke
    /// needs thousands; `validation::MAX_PATH_BOUNCES`).
    pub max_bounces: u32,
    /// Camera ray-march step (voxels of the density grid). Default 1: about half the march time
    /// of 0.5 for a fraction of a point of error (`docs/eval/march_step.md`).
    pub step: f32,
    /// The march step grows to this many pixel footprints (the pixel's size at the distance the
    /// ray enters the volume) where that is longer than `step` voxels: a cache finer than the
    /// image is marched at the image's resolution, not the cache's. Pixels; 0 = off. Default 1:
    /// where pixels are smaller than `step` voxels (the shared caches at 320×240 and up, any
    /// 1080p frame of them) the march is unchanged bit for bit. The march still reads the
    /// density and emission at the voxels, so steps of several voxels alias detail at the voxel
    /// scale into noise; `footprint_filter` reads pre-filtered fields there (measured:
    /// `benches/RESULTS.md`, "Scene keys' defaults").
    pub footprint: f32,
    /// `lgh`: a ray whose pixel spans P ≥ 8 voxels where it enters the volume reads density,
    /// emission and cached lighting from the pyramid level ⌊log2 P − 2 + `footprint_bias`⌋
    /// (spacing 2^k voxels), each field (and the products the march integrates, ρ·L) reduced
    /// by ¼, ½, ¼ per level, instead of the voxels: a fine cache seen small is marched with
    /// less of its voxel detail aliased into noise. Default false: it lowers the noise of few
    /// samples but shifts the energy by up to a few per cent (filtered extinction is not
    /// filtered transmittance), see the README. `reference`, `manylight` and `pathtrace` always
    /// read the voxels; frames whose pixels are all smaller than 8 voxels render bit for bit as
    /// without it.
    pub footprint_filter: bool,
    /// Levels added to the footprint pyramid's choice: negative is sharper (−1: pixels of 16
    /// voxels read level 1 instead of 2), positive softer (+1: from pixels of 4 voxels). Default
    /// 0, in [−8, 8].
    pub footprint_bias: f32,
    /// Samples per pixel (jittered). Default 16, where error per second bends. With
    /// `adaptive_threshold`, the most a pixel takes.
    pub spp: u32,
    /// Adaptive sampling: a pixel stops (checked at 8, 16, 32 … samples of a progressive set)
    /// once its mean luminance over the first half of its samples differs from the mean over
    /// all by at most this fraction of it. 0 = off (default): every pixel takes `spp`.
    pub adaptive_threshold: f32,
    /// Seed of the per-pixel generators. Default 0.
    pub seed: u64,
    /// Background radiance (linear RGB) seen through the volume. Default black.
    pub background: [f32; 3],
    /// Worker threads; 0 = all cores. Default 0.
    pub threads: usize,
    /// Refuse a frame whose estimated peak memory exceeds this (GiB); default (absent) 90% of
    /// the memory the system reports available; 0 = no limit.
    pub memory_limit: Option<f32>,
    /// Refuse a frame whose estimated time exceeds this (hours); default 24; 0 = no limit.
    pub time_limit: f32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            method: Method::Lgh,
            max_bounces: 16,
            step: 1.0,
            footprint: 1.0,
            footprint_filter: false,
            footprint_bias: 0.0,
            spp: 16,
            adaptive_threshold: 0.0,
            seed: 0,
            background: [0.0; 3],
            threads: 0,
            memory_limit: None,
            time_limit: 24.0,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSettings {
    /// The EXR (relative to the scene file). Default `render.exr`.
    pub path: String,
    /// Write the AOV layers (emission, scattering, depth). Default true.
    pub aovs: bool,
    /// Half-float colour channels (default true); false writes 32-bit float. Depth is float.
    pub half: bool,
    /// `none`, `rle`, `zips`, `zip` (default), `piz` or `pxr24` ([`ExrCompression`](super::ExrCompression)).
    pub compression: super::ExrCompression,
    /// PNG preview path; default the EXR's path with `.png`; "" writes none.
    pub png: Option<String>,
    /// Preview exposure in stops. Default 0.
    pub exposure: f32,
    /// Write the `motion` AOV (`motion.u`, `motion.v`: screen motion in pixels per frame, x
    /// right, y up, Nuke VectorBlur's forward vectors) from the cache's velocity. Default false.
    pub motion_vectors: bool,
    /// Also write a deep EXR beside the EXR (`NAME.deep.exr`): per pixel at most this many
    /// volumetric samples (R, G, B, A premultiplied, Z, ZBack) of the volume along its rays,
    /// which composite front to back to the beauty before the background. 0 (default): none.
    pub deep_samples: u32,
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings {
            path: "render.exr".into(),
            aovs: true,
            half: true,
            compression: super::ExrCompression::Zip,
            png: None,
            exposure: 0.0,
            motion_vectors: false,
            deep_samples: 0,
        }
    }
}

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneFile {
    pub camera: CameraSettings,
    pub volume: VolumeSettings,
    pub lighting: LightingSettings,
    pub render: RenderSettings,
    pub motion_blur: MotionBlurSettings,
    pub output: OutputSettings,
    /// `[[surface]]`: planes the camera sees behind and under the volume, lit by the fire.
    pub surface: Vec<SurfaceSettings>,
    /// Directory relative paths resolve against (the scene file's).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// The scene file itself (for messages).
    #[serde(skip)]
    pub source: PathBuf,
    /// The frame of a sequence this scene renders (set by [`SceneFile::for_frame`]); messages
    /// and metadata use it instead of digits guessed from the cache's name.
    #[serde(skip)]
    pub frame: Option<i64>,
    /// The cache's frame when it differs from the shot frame (`--frame-offset`): the cache
    /// path and the messages about the cache use it; the output and metadata use `frame`.
    #[serde(skip)]
    pub cache_frame: Option<i64>,
    /// The camera file's frames (`camera.file`), read and checked with the scene.
    #[serde(skip)]
    pub camera_track: Option<std::sync::Arc<CameraTrack>>,
    /// Grids held in memory that the frame reads instead of `volume.path`'s file (the Python
    /// module's `grids=`; the path then names them in messages).
    #[serde(skip)]
    pub memory_grids: Option<crate::vdb::MemorySource>,
}

fn scene_error(path: &Path, detail: impl std::fmt::Display) -> Error {
    Error::Scene { path: path.display().to_string(), detail: detail.to_string().trim_end().to_string() }
}

impl SceneFile {
    /// Whether the smoke scatters light: `lighting.scattering` on and an albedo above 0 in some
    /// channel. Light reaches it only where the frame has density; without, nothing is lit.
    pub fn smoke_scatters(&self) -> bool {
        self.lighting.scattering && self.volume.albedo.iter().any(|&a| a > 0.0)
    }

    /// Reads a scene file and applies `key=value` overrides (TOML values; bare words are
    /// strings), then validates. Errors name the key, and the line for errors in the file
    /// (`(from --set)` for a value an override gave).
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, Error> {
        Self::load_with_flags(path, overrides, &SceneFlags::default())
    }

    /// [`SceneFile::load`] with the command line's typed `flags` (see [`Self::parse_with_flags`]).
    pub fn load_with_flags(path: &Path, overrides: &[String], flags: &SceneFlags) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| scene_error(path, format!("cannot read: {e}")))?;
        Self::parse_with_flags(&text, path, overrides, flags)
    }

    /// Parses scene text (`path` is used for messages and relative paths).
    pub fn parse(text: &str, path: &Path, overrides: &[String]) -> Result<Self, Error> {
        Self::parse_with_flags(text, path, overrides, &SceneFlags::default())
    }

    /// [`SceneFile::parse`] with the command line's typed `flags`, applied after the `--set`
    /// overrides and validated with them (a bad value is named `(from --spp)`).
    pub fn parse_with_flags(text: &str, path: &Path, overrides: &[String], flags: &SceneFlags) -> Result<Self, Error> {
        // Deserialize the text itself first: its errors carry line and column.
        toml::from_str::<SceneFile>(text).map_err(|e| scene_error(path, e))?;
        let mut table: toml::Table = toml::from_str(text).map_err(|e| scene_error(path, e))?;
        for o in overrides {
            apply_override(&mut table, o).map_err(|e| scene_error(path, format!("--set {o}: {e}")))?;
        }
        let kelvin_given = table.get("volume").and_then(|v| v.get("emission")).and_then(|e| e.get("kelvin")).is_some();
        let mut scene: SceneFile =
            SceneFile::deserialize(table).map_err(|e| scene_error(path, format!("after --set overrides: {e}")))?;
        // The preset's defaults, under what the scene and the overrides say.
        let preset = scene.volume.preset;
        scene.volume.grids.aliases = Some(preset.aliases());
        if !kelvin_given {
            scene.volume.emission.kelvin = preset.kelvin();
        }
        // `""` unbinds, as it does for `volume.grids.*`.
        if scene.volume.emission.scatter_grid.as_deref() == Some("") {
            scene.volume.emission.scatter_grid = None;
        }
        scene.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        scene.source = path.to_path_buf();
        let flag_keys = flags.apply(&mut scene);
        scene
            .validate()
            .map_err(|e| scene_error(path, KeyOrigin::find(text, overrides, &flag_keys, &e.key).locate(e)))?;
        if let Some(file) = scene.camera.file.clone() {
            let at = |detail: String| {
                scene_error(
                    path,
                    KeyOrigin::find(text, overrides, &[], "camera.file")
                        .locate(format!("camera.file {file}: {detail}")),
                )
            };
            let track = CameraTrack::load(&scene.resolve(&file)).map_err(at)?;
            for f in track.frames() {
                let camera = track.camera(f, &scene.camera).map_err(at)?;
                super::validation::validate_camera(&camera).map_err(|e| at(format!("frame {f}: {e}")))?;
            }
            scene.camera_track = Some(std::sync::Arc::new(track));
        }
        Ok(scene)
    }

    /// This scene with the camera file's camera for `frame` (unchanged without a camera file).
    fn with_camera_of(mut self, frame: i64) -> Result<SceneFile, Error> {
        if let Some(track) = &self.camera_track {
            self.camera = track.camera(frame, &self.camera).map_err(|e| {
                scene_error(
                    &self.source,
                    format!("camera.file {}: {e}", self.camera.file.as_deref().unwrap_or_default()),
                )
            })?;
        }
        Ok(self)
    }

    /// The scene of a single render (no frame range): with a camera file, its camera for the
    /// frame the cache's name carries.
    pub fn for_single_frame(&self) -> Result<SceneFile, Error> {
        if self.camera_track.is_none() {
            return Ok(self.clone());
        }
        let Some(frame) = self.cache_file().frame else {
            return Err(scene_error(
                &self.source,
                format!(
                    "camera.file: the cache name '{}' carries no frame number to pick the camera with: render with --frames",
                    self.volume.path
                ),
            ));
        };
        self.clone().with_camera_of(frame)
    }

    /// The scene of one frame of a sequence: frame patterns (`{frame:04}`, `####`) in the cache,
    /// EXR and PNG paths replaced. The cache path must have one; output paths without one would
    /// be overwritten by every frame, which is an error too.
    pub fn for_frame(&self, frame: i64) -> Result<SceneFile, Error> {
        self.for_shot_frame(frame, 0)
    }

    /// The scene of shot frame `frame` whose cache is frame `frame + cache_offset` of the
    /// simulation (a simulation started before or after the shot): outputs are named after the
    /// shot frame, the cache after its own.
    pub fn for_shot_frame(&self, frame: i64, cache_offset: i64) -> Result<SceneFile, Error> {
        self.shot_frame_paths(frame, cache_offset)?.with_camera_of(frame)
    }

    /// [`for_shot_frame`](Self::for_shot_frame) without the camera file's camera: the paths
    /// of a shot frame, for work that reads its cache but renders nothing.
    pub fn shot_frame_paths(&self, frame: i64, cache_offset: i64) -> Result<SceneFile, Error> {
        let fail = |key: &str| Error::Scene {
            path: self.source.display().to_string(),
            detail: format!("{key}: no frame pattern ({{frame:04}} or ####) to render a frame range with"),
        };
        let mut s = self.clone();
        s.frame = Some(frame);
        let cache_frame = frame.checked_add(cache_offset).ok_or_else(|| {
            Error::Usage(format!("--frame-offset {cache_offset}: frame {frame} + {cache_offset} overflows"))
        })?;
        s.cache_frame = (cache_offset != 0).then_some(cache_frame);
        s.volume.path =
            super::expand_frame_pattern(&self.volume.path, cache_frame).ok_or_else(|| fail("volume.path"))?;
        s.output.path = super::expand_frame_pattern(&self.output.path, frame).ok_or_else(|| fail("output.path"))?;
        if let Some(png) = self.output.png.as_deref().filter(|p| !p.is_empty()) {
            s.output.png = Some(super::expand_frame_pattern(png, frame).ok_or_else(|| fail("output.png"))?);
        }
        Ok(s)
    }

    /// Resolves a path of the scene file against its directory.
    pub fn resolve(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    pub fn volume_path(&self) -> PathBuf {
        self.resolve(&self.volume.path)
    }

    /// The scene as a scene file would write it, as a render's or bake's metadata records it:
    /// every setting of the image, without the run's resources (`render.threads`,
    /// `memory_limit`, `time_limit`), which change no value, so that files made with other
    /// thread counts or limits are byte for byte the same.
    pub fn recorded_toml(&self) -> String {
        let mut s = self.clone();
        let defaults = RenderSettings::default();
        s.render.threads = defaults.threads;
        s.render.memory_limit = defaults.memory_limit;
        s.render.time_limit = defaults.time_limit;
        toml::to_string(&s).unwrap_or_default()
    }

    /// Every file this scene's frame reads: the scene file itself, its camera file
    /// (`camera.file`) and its cache. The one list of inputs that every job (render, bake, light
    /// rig) checks its outputs against, so that none writes over what it reads.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.source.clone()];
        files.extend(self.camera.file.as_deref().map(|f| self.resolve(f)));
        files.push(self.volume_path());
        files
    }
    /// The cache as messages name it: its path and the frame (of the sequence, else from its name).
    pub fn cache_file(&self) -> CacheFile {
        let file = match self.cache_frame.or(self.frame) {
            Some(f) => CacheFile::with_frame(self.volume_path(), f),
            None => CacheFile::new(self.volume_path()),
        };
        file.in_memory(self.memory_grids.clone())
    }
    pub fn output_path(&self) -> PathBuf {
        self.resolve(&self.output.path)
    }
    /// The deep EXR (`output.deep_samples` > 0): the EXR's name with `.deep.exr`.
    pub fn deep_path(&self) -> Option<PathBuf> {
        (self.output.deep_samples > 0).then(|| self.output_path().with_extension("deep.exr"))
    }

    /// The PNG preview path, if one is wanted.
    pub fn png_path(&self) -> Option<PathBuf> {
        match self.output.png.as_deref() {
            Some("") => None,
            Some(p) => Some(self.resolve(p)),
            None => Some(self.output_path().with_extension("png")),
        }
    }
}

/// Sets `a.b.c = value` in a TOML table; `value` is parsed as TOML, or taken as a string.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), String> {
    let (key, value) = assignment.split_once('=').ok_or("expected key=value")?;
    let key = key.trim();
    let value = value.trim();
    let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap(),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("bad key '{key}'"));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| format!("'{p}' is not a table"))?;
    }
    t.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[volume]\npath = \"x.vdb\"\n";

    #[test]
    fn defaults_overrides_and_paths() {
        let s = SceneFile::parse(MINIMAL, Path::new("/shots/a/scene.toml"), &[]).unwrap();
        assert_eq!(s.camera.resolution, [960, 540]);
        assert_eq!(s.camera.horizontal_fov(), 40.0);
        assert_eq!(s.volume_path(), PathBuf::from("/shots/a/x.vdb"));
        assert_eq!(s.png_path(), Some(PathBuf::from("/shots/a/render.png")));
        let o = vec![
            "render.spp=16".to_string(),
            "camera.resolution=[64, 48]".to_string(),
            "output.path=/tmp/o.exr".to_string(),
            "volume.emission.blackbody=planck".to_string(),
            "lighting.shadows.map_from_level = 2".to_string(),
        ];
        let s = SceneFile::parse(MINIMAL, Path::new("scene.toml"), &o).unwrap();
        assert_eq!(s.render.spp, 16);
        assert_eq!(s.camera.resolution, [64, 48]);
        assert_eq!(s.output_path(), PathBuf::from("/tmp/o.exr"));
        assert_eq!(s.volume.emission.blackbody, crate::emission::BlackbodyMode::Planck);
        assert_eq!(s.lighting.shadows.map_from_level, 2);
        let fl = SceneFile::parse(
            &format!("{MINIMAL}[camera]\nfocal_length = 50\naperture = 36\n"),
            Path::new("s.toml"),
            &[],
        )
        .unwrap();
        assert!((fl.camera.horizontal_fov() - 39.6).abs() < 0.1);
    }

    #[test]
    fn errors_name_the_key_and_line() {
        let e = SceneFile::parse(&format!("{MINIMAL}[render]\nspp = 4\nsamples = 3\n"), Path::new("s.toml"), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("samples") && e.contains("line 5"), "{e}");
        let e = SceneFile::parse(&format!("{MINIMAL}[render]\nspp = \"many\"\n"), Path::new("s.toml"), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("spp") || e.contains("line 4"), "{e}");
        let e = SceneFile::parse(MINIMAL, Path::new("s.toml"), &["render.spp=0".into()]).unwrap_err().to_string();
        assert!(e.contains("render.spp"), "{e}");
        let e = SceneFile::parse(MINIMAL, Path::new("s.toml"), &["render.sp=2".into()]).unwrap_err().to_string();
        assert!(e.contains("sp"), "{e}");
        let e = SceneFile::parse("[volume]\n", Path::new("s.toml"), &[]).unwrap_err().to_string();
        assert!(e.contains("volume.path"), "{e}");
        let e = SceneFile::parse(MINIMAL, Path::new("s.toml"), &["lighting.alpha=0.5".into()]).unwrap_err().to_string();
        assert!(e.contains("lighting.alpha"), "{e}");
    }

    #[test]
    fn range_errors_carry_the_line_or_the_override() {
        let text = format!("{MINIMAL}\n[render]\nspp = 0\n");
        let e = SceneFile::parse(&text, Path::new("s.toml"), &[]).unwrap_err();
        assert_eq!(e.exit_code(), crate::error::exit_code::SCENE);
        assert_eq!(e.to_string(), "scene s.toml: line 5: render.spp: 0 must be ≥ 1");
        let e = SceneFile::parse(MINIMAL, Path::new("s.toml"), &["render.spp=0".into()]).unwrap_err().to_string();
        assert_eq!(e, "scene s.toml: render.spp: 0 must be ≥ 1 (from --set)");
        // The override wins over the file, so the error is the override's even if the file is bad too.
        let e = SceneFile::parse(&text, Path::new("s.toml"), &["render.spp=0".into()]).unwrap_err().to_string();
        assert!(e.ends_with("(from --set)") && !e.contains("line"), "{e}");
        // A file value beside an unrelated override still has its line.
        let e = SceneFile::parse(&text, Path::new("s.toml"), &["render.seed=3".into()]).unwrap_err().to_string();
        assert!(e.contains("line 5: render.spp"), "{e}");
        let text = format!("{MINIMAL}emission = {{ kelvin = {{ mode = \"linear\", scale = -2 }} }}\n");
        let e = SceneFile::parse(&text, Path::new("s.toml"), &[]).unwrap_err().to_string();
        assert!(e.contains("line 3: volume.emission.kelvin.scale: -2"), "{e}");
        let text = format!("[lighting]\ntop_level = 2\nl_min = 4\n{MINIMAL}");
        let e = SceneFile::parse(&text, Path::new("s.toml"), &[]).unwrap_err().to_string();
        assert!(e.contains("line 3: lighting.l_min: 4 is above lighting.top_level (2)"), "{e}");
    }
}
