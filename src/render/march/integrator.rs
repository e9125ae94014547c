//! [`Integrator`]: marches a camera ray through the medium, accumulating emission, single
//! scattering σs·Ls and, with the hierarchy's passes, multiple scattering, with transmittance to
//! the camera (lgh.md §0), skipping empty blocks.
//! Within a step of length dt with constant coefficients the contribution is exact:
//! T · (ε + σs·Ls) · (1 − e^(−σt·dt)) / σt.

use glam::{Vec2, Vec3};

use crate::emission::EmissionModel;
use crate::grid::{
    box_corners, GridTransform, IndexPoint, Lanes, MajorantGrid, MajorantSource, Packed, PackedGrid, SparseGrid,
};
use crate::medium::Medium;
use crate::motion::Advection;
use crate::render::lighting::illumination_cache::IlluminationCache;
use crate::render::lighting::light_source::LightSource;
use crate::render::march::footprint_pyramid::{footprint_levels_needed, FootprintLevel, FootprintPyramid};
use crate::render::march::opaque_steps::OpaqueSteps;
use crate::render::scattering::multiple_scattering::MultipleScattering;

/// Where in-scattered light comes from during the march.
#[derive(Clone, Copy)]
pub enum Lighting<'a> {
    /// Emission only.
    None,
    /// Queried at every march sample (placement a).
    PerSample(LightSource<'a>),
    /// Interpolated from the per-voxel cache (placement b).
    Cache(&'a IlluminationCache),
}

/// What one camera ray returns.
#[derive(Debug, Clone, Copy, Default)]
pub struct RaySample {
    pub radiance: Vec3,
    pub alpha: f32,
    pub emission: Vec3,
    /// Single scattering (order 1).
    pub scattering: Vec3,
    /// Scattering orders ≥ 2.
    pub multiple: Vec3,
    pub depth: f32,
    /// With motion vectors ([`Integrator::with_motion_vectors`]): the sum of the march samples'
    /// weights (their contribution to the pixel, summed over RGB), and of weight × point and
    /// weight × velocity (world units per frame), for the `motion` AOV.
    pub motion_weight: f32,
    pub motion_point: Vec3,
    pub motion_velocity: Vec3,
    /// With surfaces (`[[surface]]`), where the ray meets one: the radiance it reflects
    /// (unattenuated by the smoke in front), and the fire's irradiance on it, shadowed and
    /// unshadowed; 0 elsewhere.
    pub surface: Vec3,
    pub fire_light: Vec3,
    pub unshadowed: Vec3,
}

/// Motion blur in the march: the advection, and where the medium can be read from a point at
/// some shutter time (its occupancy grown by the advection's reach), for the empty-space skip.
struct MarchMotion<'a> {
    advection: Advection<'a>,
    occupancy: MajorantGrid,
}

/// One sample of the camera march, as [`Integrator::trace_visiting`] hands it out: the point
/// the medium was read at (advected back at the sample's shutter time with motion blur),
/// the transmittance from the camera to it, σt there and the step's weight
/// w = (1 − e^(−σt·dt))/σt, so that the step's in-scattered contribution is
/// `transmittance · w · σs · Ls`.
#[derive(Debug, Clone, Copy)]
pub struct MarchStep {
    pub x: Vec3,
    pub transmittance: f32,
    pub sigma_t: f32,
    pub weight: f32,
    /// The sample's distance along the ray.
    pub t: f32,
    /// What the step adds to the pixel: transmittance · w · (ε + σs·(Ls + Lms)), per RGB
    /// channel (the emission and in-scattering seen through the smoke in front).
    pub radiance: Vec3,
    /// The transmittance from the camera past this step.
    pub transmittance_after: f32,
}

pub struct Integrator<'a> {
    pub medium: Medium<'a>,
    pub emission: &'a EmissionModel<'a>,
    pub lighting: Lighting<'a>,
    /// March step (world units).
    pub step: f32,
    /// World units per unit distance the step grows to (`render.footprint` pixels): a ray
    /// entering the volume at distance t marches at max(`step`, t · this). 0: `step` always
    /// ([`with_footprint`](Self::with_footprint)).
    footprint: f32,
    /// Thinner steps for rays through opaque smoke (`None`: no step of the frame is opaque).
    opaque: Option<OpaqueSteps>,
    pub background: Vec3,
    /// The hierarchy's multiple-scattering passes, read where the cache is (placement b).
    pub multiple: Option<&'a MultipleScattering>,
    /// Motion blur ([`with_motion`](Self::with_motion)); `None`: every sample at the frame.
    motion: Option<MarchMotion<'a>>,
    /// The velocity the `motion` AOV reads ([`with_motion_vectors`](Self::with_motion_vectors)).
    vectors: Option<Advection<'a>>,
    /// The fields read at a sample, packed ([`with_packed_fields`](Self::with_packed_fields)).
    packed: Option<PackedFields>,
    /// The caches' fluence packed on their own grid, where they do not sit on the density's
    /// (a coarse cache).
    packed_lighting: Option<PackedLighting>,
    /// What the march integrates pre-filtered, read by rays whose pixels span several voxels
    /// ([`with_footprint_pyramid`](Self::with_footprint_pyramid)).
    pyramid: Option<FootprintPyramid>,
    /// The motion blur's reach (world units), for the pyramid's skip.
    motion_reach: f32,
    /// The index space rays are clipped in (the density grid's, else the emission grid's) and
    /// the grids' bounds in it: the box turns and moves with the cache, so where the samples
    /// fall along a ray does not depend on how the cache is placed in the world.
    frame: Option<GridTransform>,
    bounds: (Vec3, Vec3),
}

/// What the march reads at a sample, packed into one grid on the density's index space
/// ([`Integrator::with_packed_fields`]), so one block look-up and one set of trilinear weights
/// serve them all.
enum PackedFields {
    /// Channel 0 the density, 1 the emission source, 2–4 the single scattering's cached F0
    /// (RGB), 5–7 the passes' summed fluence; which of the optional ones it holds.
    All { grid: PackedGrid<Packed>, source: bool, single: bool, multiple: bool },
    /// The density and the emission source alone (8 bytes a voxel), where the caches live on
    /// a grid of their own (a coarse cache).
    Medium { grid: PackedGrid<Vec2>, source: bool },
}

/// The isotropic single-scattering cache's F0 (channels 0–2) and the passes' fluence (3–5),
/// RGB each, packed on the grid they share when it is not the density's
/// ([`Integrator::with_packed_fields`]): one transform, one look-up and one set of weights for
/// both instead of one of each per cache.
struct PackedLighting {
    grid: PackedGrid<Packed>,
    single: bool,
    multiple: bool,
}

/// One sample of the packed fields: the density, the emission source's value (`None`: the
/// frame has no source grid) and, where packed, the in-scattered radiance per unit σs of the
/// single-scattering cache and of the passes.
#[derive(Clone, Copy)]
struct FieldSample {
    density: f32,
    source: Option<f32>,
    single: Option<Vec3>,
    multiple: Option<Vec3>,
}

impl PackedFields {
    #[inline(always)]
    fn sample(&self, p: IndexPoint) -> FieldSample {
        match self {
            PackedFields::All { grid, source, single, multiple } => {
                let f = grid.sample_index(p);
                FieldSample {
                    density: f.get(0),
                    source: source.then_some(f.get(1)),
                    single: single.then(|| packed_in_scattered(&f, 2)),
                    multiple: multiple.then(|| packed_in_scattered(&f, 5)),
                }
            }
            PackedFields::Medium { grid, source } => {
                let f = grid.sample_index(p);
                FieldSample { density: f.x, source: source.then_some(f.y), single: None, multiple: None }
            }
        }
    }

    fn memory_bytes(&self) -> usize {
        match self {
            PackedFields::All { grid, .. } => grid.memory_bytes(),
            PackedFields::Medium { grid, .. } => grid.memory_bytes(),
        }
    }
}

impl PackedLighting {
    /// F/(4π) of each packed cache at world point `x` (`None` for a cache not packed). Not
    /// inlined, so the march of a frame without a coarse cache keeps its loop as it was.
    #[inline(never)]
    fn sample(&self, x: Vec3) -> (Option<Vec3>, Option<Vec3>) {
        let f = self.grid.sample_index(self.grid.transform().index_from_world(x));
        (self.single.then(|| packed_in_scattered(&f, 0)), self.multiple.then(|| packed_in_scattered(&f, 3)))
    }
}

/// F/(4π) of the RGB fluence in channels `c`…`c + 2` of a packed sample, as
/// [`IlluminationCache::in_scattered`] computes it for an isotropic cache.
#[inline(always)]
fn packed_in_scattered(f: &Packed, c: usize) -> Vec3 {
    Vec3::new(f.get(c), f.get(c + 1), f.get(c + 2)).max(Vec3::ZERO) / (4.0 * std::f32::consts::PI)
}

/// Rays stop once the transmittance falls below this (the rest is invisible in half floats).
const T_CUTOFF: f32 = 1e-4;

/// With motion blur, the advection's displacement is computed exactly at march samples this
/// many voxels apart (at least every sample) and interpolated linearly between them — or half
/// as far apart where it changes by more than [`MOTION_SPLIT_VOXELS`] over the stretch: the
/// velocity varies little over a few voxels, and two velocity look-ups per sample were most of
/// the blur's cost; the error stays below a 16-spp image's own noise.
const MOTION_STRIDE_VOXELS: f32 = 4.0;

/// A stretch whose displacement changes by more than this (voxels) over a stride is split in
/// two at its middle.
const MOTION_SPLIT_VOXELS: f32 = 0.1;

impl<'a> Integrator<'a> {
    pub fn new(
        medium: Medium<'a>,
        emission: &'a EmissionModel<'a>,
        lighting: Lighting<'a>,
        step: f32,
        background: Vec3,
    ) -> Self {
        let mut lo = Vec3::INFINITY;
        let mut hi = Vec3::NEG_INFINITY;
        let grids: Vec<_> = [medium.density(), emission.source()].into_iter().flatten().collect();
        let frame = grids.first().map(|g| *g.transform());
        for (g, f) in grids.iter().zip(std::iter::repeat(frame.as_ref()).flatten()) {
            let Some((a, b)) = g.voxel_bounds() else { continue };
            // Trilinear samples are non-zero up to a voxel beyond the outermost voxel centres
            // (not half a voxel, the voxels' own extent: that clipped the data's outer shell).
            let (a, b) = (a.as_vec3() - 1.0, b.as_vec3() + 1.0);
            for corner in box_corners(a, b) {
                let p = if g.transform() == f {
                    corner
                } else {
                    f.index_from_world(g.transform().world_from_index(IndexPoint(corner))).0
                };
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let mut integrator = Integrator {
            medium,
            emission,
            lighting,
            step,
            footprint: 0.0,
            opaque: None,
            background,
            multiple: None,
            motion: None,
            vectors: None,
            packed: None,
            packed_lighting: None,
            pyramid: None,
            motion_reach: 0.0,
            frame,
            bounds: (lo, hi),
        };
        integrator.opaque = integrator.opaque_steps(step);
        integrator
    }

    /// The rule for this march's opaque steps where a step may be `widest` world units, the
    /// bounds spread by the motion blur's reach (`None`: no such step is opaque).
    fn opaque_steps(&self, widest: f32) -> Option<OpaqueSteps> {
        let density = self.medium.density()?;
        OpaqueSteps::build(density, self.medium.settings.density_scale, widest, self.motion_reach)
    }

    /// This march with its step grown to `footprint` world units per unit distance from the
    /// camera at `eye` (`render.footprint` pixels, the field `footprint`); the steps through
    /// opaque smoke then stay thin however far they would grow.
    pub fn with_footprint(mut self, footprint: f32, eye: Vec3) -> Self {
        self.footprint = footprint;
        let (lo, hi) = self.bounds;
        if let (None, Some(frame), true) = (&self.opaque, self.frame, lo.x <= hi.x) {
            let farthest = box_corners(lo, hi).map(|c| (frame.world_from_index(IndexPoint(c)) - eye).length());
            self.opaque = self.opaque_steps(self.step.max(footprint * farthest.into_iter().fold(0.0, f32::max)));
        }
        self
    }

    /// This march with motion blur: samples at a shutter time read the medium advected back by
    /// `advection`; the clip box, the empty-space skip and the opaque steps' bounds grow by its
    /// reach. A reach of 0 (no velocity) leaves the march as it was.
    pub fn with_motion(mut self, advection: Advection<'a>) -> Self {
        let reach = advection.reach();
        let Some(frame) = self.frame.filter(|_| reach > 0.0) else { return self };
        let sources: Vec<MajorantSource<'_>> = [self.medium.density(), self.emission.source()]
            .into_iter()
            .flatten()
            .map(|grid| MajorantSource { grid, scale: 0.0, floor: 1.0 })
            .collect();
        let occupancy = MajorantGrid::build_dilated(frame, &sources, reach);
        let grow = frame.index_reach(reach);
        self.bounds = (self.bounds.0 - grow, self.bounds.1 + grow);
        self.motion = Some(MarchMotion { advection, occupancy });
        self.motion_reach = reach;
        // The opaque steps' bounds hold for the advected smoke too.
        if self.opaque.is_some() {
            self.opaque = self.opaque_steps(f32::INFINITY);
        }
        self
    }

    /// This march reading, on rays whose pixel spans 8 voxels or more where they enter the
    /// volume (`bias` 0), the [`FootprintPyramid`] of its density, emission and (isotropic, cached)
    /// lighting at that footprint's level, `bias` levels coarser (negative: sharper). The
    /// camera at `eye` sees a pixel of `pixel_footprint` world units per unit distance; the
    /// pyramid holds the levels the volume's farthest corner needs. Set after the caches
    /// ([`with_packed_fields`](Self::with_packed_fields)); per-sample lighting, an anisotropic
    /// cache or emission on a grid of its own leave the march at the voxels.
    pub fn with_footprint_pyramid(mut self, eye: Vec3, pixel_footprint: f32, bias: f32) -> Self {
        let (Some(density), Some(frame)) = (self.medium.density(), self.frame) else { return self };
        let single = match self.lighting {
            Lighting::None => None,
            Lighting::PerSample(_) => return self,
            Lighting::Cache(c) => match c.isotropic_planes() {
                Some(p) => Some(p),
                None => return self,
            },
        };
        let multiple = match self.multiple {
            Some(m) => match m.fluence_planes() {
                Some(p) => Some(p),
                None => return self,
            },
            None => None,
        };
        let (lo, hi) = self.bounds;
        if lo.x > hi.x {
            return self;
        }
        let corners = box_corners(lo, hi).map(|c| frame.world_from_index(IndexPoint(c)));
        let voxel = density.transform().voxel_size().max_element();
        let levels = footprint_levels_needed(eye, &corners, pixel_footprint, voxel, bias);
        self.pyramid = FootprintPyramid::build(density, self.emission, single, multiple, levels, pixel_footprint, bias);
        if let (Some(p), Some(m)) = (&self.pyramid, &mut self.motion) {
            // Blurred samples may read a level's fields as far beyond the voxels as they reach.
            let sources: Vec<MajorantSource<'_>> = [self.medium.density(), self.emission.source()]
                .into_iter()
                .flatten()
                .map(|grid| MajorantSource { grid, scale: 0.0, floor: 1.0 })
                .collect();
            let reach = self.motion_reach + p.reach_voxels() * density.transform().voxel_size().max_element();
            m.occupancy = MajorantGrid::build_dilated(frame, &sources, reach);
        }
        self
    }

    /// This march, also returning the velocity its samples see, weighted by what they add to
    /// the pixel (`RaySample::motion_*`), for the `motion` AOV.
    pub fn with_motion_vectors(mut self, velocity: Advection<'a>) -> Self {
        self.vectors = Some(velocity);
        self
    }

    /// This march reading its density, emission source and cached lighting (single scattering
    /// and the passes, set before) from one [`PackedGrid`] — the same image bit for bit, at
    /// one block look-up and one set of trilinear weights a sample. Where the caches live on a
    /// grid of their own (a coarse cache) or the cache is anisotropic, the density and the
    /// source alone are packed; with a source of its own resolution, nothing is.
    pub fn with_packed_fields(mut self) -> Self {
        let Some(density) = self.medium.density() else { return self };
        let same = |g: &SparseGrid| g.transform() == density.transform();
        let source = self.emission.source();
        if source.is_some_and(|g| !same(g)) {
            return self;
        }
        // The caches' planes where the packed grid can hold them; `Err`: a cache it cannot
        // (anisotropic, or on a grid of its own).
        let on_density = |p: Option<&'a [SparseGrid; 3]>| p.filter(|p| same(&p[0])).map(Some).ok_or(());
        let single = match self.lighting {
            Lighting::Cache(c) => on_density(c.isotropic_planes()),
            _ => Ok(None),
        };
        let multiple = match self.multiple.and_then(MultipleScattering::fluence_planes) {
            Some(p) => on_density(Some(p)),
            None => Ok(None),
        };
        self.packed = match (single, multiple) {
            // No cache to read (emission only): the medium's two fields alone, not eight
            // channels of which six stay empty.
            (Ok(None), Ok(None)) => PackedGrid::pack(&[Some(density), source])
                .map(|grid| PackedFields::Medium { grid, source: source.is_some() }),
            (Ok(single), Ok(multiple)) => {
                let plane = |p: Option<&'a [SparseGrid; 3]>, c: usize| p.map(|p| &p[c]);
                let channels = [
                    Some(density),
                    source,
                    plane(single, 0),
                    plane(single, 1),
                    plane(single, 2),
                    plane(multiple, 0),
                    plane(multiple, 1),
                    plane(multiple, 2),
                ];
                PackedGrid::pack(&channels).map(|grid| PackedFields::All {
                    grid,
                    source: source.is_some(),
                    single: single.is_some(),
                    multiple: multiple.is_some(),
                })
            }
            _ => {
                // The caches on a grid of their own (a coarse cache): packed there, where every
                // cache the march reads is isotropic and on that one grid.
                let single = match self.lighting {
                    Lighting::Cache(c) => c.isotropic_planes().ok_or(()).map(Some),
                    _ => Ok(None),
                };
                let multiple = self.multiple.and_then(MultipleScattering::fluence_planes);
                self.packed_lighting = single.ok().and_then(|single| {
                    let grid = single.or(multiple).map(|p| *p[0].transform())?;
                    if [single, multiple].iter().flatten().any(|p| *p[0].transform() != grid) {
                        return None;
                    }
                    let plane = |p: Option<&'a [SparseGrid; 3]>, c: usize| p.map(|p| &p[c]);
                    let (s, m) = (single, multiple);
                    let channels =
                        [plane(s, 0), plane(s, 1), plane(s, 2), plane(m, 0), plane(m, 1), plane(m, 2), None, None];
                    PackedGrid::pack(&channels).map(|grid| PackedLighting {
                        grid,
                        single: s.is_some(),
                        multiple: m.is_some(),
                    })
                });
                PackedGrid::pack(&[Some(density), source])
                    .map(|grid| PackedFields::Medium { grid, source: source.is_some() })
            }
        };
        self
    }

    /// Whether the march reads every cache it reads from packed grids (with the medium's, or on
    /// their own grid).
    pub fn reads_packed_caches(&self) -> bool {
        let cached = matches!(self.lighting, Lighting::Cache(_));
        match (&self.packed, &self.packed_lighting) {
            (Some(PackedFields::All { single, multiple, .. }), _) => {
                *single == cached && *multiple == self.multiple.is_some()
            }
            (_, Some(p)) => p.single == cached && p.multiple == self.multiple.is_some(),
            _ => false,
        }
    }

    /// Bytes held by the packed fields (0 without them).
    pub fn packed_bytes(&self) -> usize {
        self.packed.as_ref().map_or(0, PackedFields::memory_bytes)
            + self.packed_lighting.as_ref().map_or(0, |p| p.grid.memory_bytes())
    }

    /// Where the ray `o + t·d` is inside the volume's bounds (grown by the trilinear support),
    /// as distances along it; `None` if it misses them.
    pub fn clip(&self, o: Vec3, d: Vec3) -> Option<(f32, f32)> {
        self.clip_grown(o, d, 0.0)
    }

    /// [`clip`](Self::clip) to the bounds grown by `grow` index units (a footprint level's
    /// reach).
    fn clip_grown(&self, o: Vec3, d: Vec3, grow: f32) -> Option<(f32, f32)> {
        let (lo, hi) = (self.bounds.0 - grow, self.bounds.1 + grow);
        let frame = self.frame.as_ref()?;
        if lo.x > hi.x {
            return None;
        }
        // The ray in the frame's index space has the same parameter t (the map is affine).
        let (o, d) = (frame.index_from_world(o).0, frame.index_direction(d));
        let inv = d.recip();
        let a = (lo - o) * inv;
        let b = (hi - o) * inv;
        let t0 = a.min(b).max_element().max(0.0);
        let t1 = a.max(b).min_element();
        (t0 < t1).then_some((t0, t1))
    }

    /// Where the ray stands from `x` along `d` for the empty-space skip: `Ok(run)`, the
    /// distance over which both the density and the emission are zero (0 without either
    /// grid), or `Err(run)`, how far the density or the emission is known to be in a block
    /// that is not empty — one transform and one look-up per grid.
    #[inline]
    fn skip_run(&self, x: Vec3, d: Vec3) -> Result<f32, f32> {
        SparseGrid::skip_run_of([self.medium.density(), self.emission.source()].into_iter().flatten(), x, d)
    }

    /// Marches the ray `o + t·d` (unit `d`) at shutter time `time` (frames from the frame; 0
    /// without motion blur); samples sit at t0 + (k + jitter)·step.
    pub fn trace(&self, o: Vec3, d: Vec3, jitter: f32, time: f32) -> RaySample {
        self.trace_visiting(o, d, jitter, time, |_| {})
    }

    /// [`trace`](Self::trace) up to distance `end` along the ray, where something opaque of
    /// radiance `behind` (a surface) replaces the background.
    pub fn trace_to(&self, o: Vec3, d: Vec3, jitter: f32, time: f32, end: f32, behind: Vec3) -> RaySample {
        self.march(o, d, jitter, time, end, behind, |_| {})
    }

    /// [`trace`](Self::trace), handing every non-empty march sample to `visit` as well (the
    /// many-light method picks its scattering point among them).
    #[inline]
    pub fn trace_visiting(&self, o: Vec3, d: Vec3, jitter: f32, time: f32, visit: impl FnMut(&MarchStep)) -> RaySample {
        self.march(o, d, jitter, time, f32::INFINITY, self.background, visit)
    }

    /// [`trace_visiting`](Self::trace_visiting) up to distance `end` (a surface).
    #[inline]
    pub fn trace_visiting_to(
        &self,
        o: Vec3,
        d: Vec3,
        jitter: f32,
        time: f32,
        end: f32,
        visit: impl FnMut(&MarchStep),
    ) -> RaySample {
        self.march(o, d, jitter, time, end, self.background, visit)
    }

    /// What the march reads at world point `x` (advected, with motion blur) from the voxels:
    /// σt, ε, σs·Ls and σs·Lms, the caches read in their own index spaces where given.
    #[inline(always)]
    fn sample_voxels(
        &self,
        x: Vec3,
        wo: Vec3,
        g: f32,
        cache_space: Option<GridTransform>,
        multiple_space: Option<GridTransform>,
    ) -> (f32, Vec3, Vec3, Vec3) {
        let density = self.medium.density();
        let packed = self.packed.as_ref();
        let albedo = self.medium.albedo();
        let idx = density.map(|g| g.transform().index_from_world(x));
        let fields = match (packed, idx) {
            (Some(pk), Some(p)) => Some(pk.sample(p)),
            _ => None,
        };
        let sigma_t = match (fields, density, idx) {
            (Some(f), _, _) => f.density * self.medium.settings.density_scale,
            (None, Some(g), Some(p)) => g.sample_index(p) * self.medium.settings.density_scale,
            _ => 0.0,
        };
        let e = match fields {
            Some(f) => self.emission.emission_with_source(f.source, x),
            None => self.emission.emission(x),
        };
        let sigma_s = albedo * sigma_t;
        let (ls, ms) = if sigma_s.max_element() > 0.0 {
            let (packed_ls, packed_ms) = self.packed_lighting.as_ref().map_or((None, None), |pl| pl.sample(x));
            let ls = match (self.lighting, fields, packed_ls) {
                (Lighting::None, ..) => Vec3::ZERO,
                (Lighting::PerSample(src), ..) => src.in_scattered(x, wo, g),
                (Lighting::Cache(_), Some(FieldSample { single: Some(ls), .. }), _) => ls,
                (Lighting::Cache(_), _, Some(ls)) => ls,
                (Lighting::Cache(cache), ..) => {
                    cache.in_scattered(cache_space.map_or_else(|| idx.unwrap(), |t| t.index_from_world(x)), wo, g)
                }
            };
            let ms = match (self.multiple, idx, fields, packed_ms) {
                (Some(_), _, Some(FieldSample { multiple: Some(ms), .. }), _) => ms,
                (Some(_), _, _, Some(ms)) => ms,
                (Some(m), Some(p), ..) => m.in_scattered(multiple_space.map_or(p, |t| t.index_from_world(x))),
                _ => Vec3::ZERO,
            };
            (ls, ms)
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        (sigma_t, e, sigma_s * ls, sigma_s * ms)
    }

    /// The march of every trace: to `end` (∞: through the volume), `behind` seen through it.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn march(
        &self,
        o: Vec3,
        d: Vec3,
        jitter: f32,
        time: f32,
        end: f32,
        behind: Vec3,
        visit: impl FnMut(&MarchStep),
    ) -> RaySample {
        let Some((t0, t1)) = self.clip(o, d) else {
            let mut out = RaySample { depth: f32::INFINITY, ..Default::default() };
            out.radiance = behind;
            return out;
        };
        // The step grows to the pixel's footprint where the ray enters the volume (the
        // nearest, smallest footprint along it).
        let dt = self.step.max(self.footprint * t0);
        // Through opaque smoke, thinner (`OpaqueSteps`).
        let dt = self.opaque.as_ref().map_or(dt, |op| op.step_for_ray(o, d, dt, self.step));
        // A pixel spanning several voxels there reads the pyramid's level of its size, over
        // the bounds grown by that level's reach.
        // Two copies of the march, one per reading, so the voxels' keeps its loop as it was.
        match self.pyramid.as_ref().and_then(|p| p.level_at(t0)) {
            Some(lv) => {
                let (t0, t1) = self.clip_grown(o, d, lv.reach_voxels).unwrap_or((t0, t1));
                self.march_span(o, d, jitter, time, (t0, t1.min(end)), dt, Some(lv), behind, visit)
            }
            None => self.march_span(o, d, jitter, time, (t0, t1.min(end)), dt, None, behind, visit),
        }
    }

    /// The march of the ray `o + t·d` over `span` at step `dt`, reading `level` of the
    /// footprint pyramid (`None`: the voxels).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn march_span(
        &self,
        o: Vec3,
        d: Vec3,
        jitter: f32,
        time: f32,
        (t0, t1): (f32, f32),
        dt: f32,
        level: Option<&FootprintLevel>,
        behind: Vec3,
        mut visit: impl FnMut(&MarchStep),
    ) -> RaySample {
        let mut out = RaySample { depth: f32::INFINITY, ..Default::default() };
        let reading = self.ray_reading(d, level);
        let mut transmittance = 1.0f32;
        let mut k = 0.0f32;
        // Up to here the ray is in a block that is not empty: no empty run to look for.
        let mut occupied_to = f32::NEG_INFINITY;
        // With motion blur the medium is read at the advected point (`motion`'s occupancy
        // bounds where that can hold anything).
        let motion = self.motion.as_ref().filter(|_| time != 0.0);
        let lattice = RayLattice { o, d, t0, jitter, dt };
        let mut stretches = motion.map(|m| MotionStretches::new(m, lattice, time, self.medium.voxel_size()));
        loop {
            let t = t0 + (k + jitter) * dt;
            if t >= t1 || transmittance < T_CUTOFF {
                break;
            }
            let mut x = o + d * t;
            if !(t < occupied_to) {
                match self.empty_run(x, d, motion, level) {
                    Ok(run) if run > 0.0 => {
                        // Skip to the first sample past the empty block(s).
                        k = (k + 1.0).max(((t + run - t0) / dt - jitter).ceil());
                        continue;
                    }
                    Ok(_) => {}
                    Err(occupied) => occupied_to = t + occupied,
                }
            }
            let ks = k;
            k += 1.0;
            let seen = x;
            if let Some(s) = &mut stretches {
                x += s.offset(ks);
            }
            let (sigma_t, e, scatter, multiple) = self.read_step(x, &reading);
            let (step_t, w) = step_weights(sigma_t, dt);
            let step = MarchStep {
                x,
                transmittance,
                sigma_t,
                weight: w,
                t,
                radiance: transmittance * w * (e + scatter + multiple),
                transmittance_after: transmittance * step_t,
            };
            visit(&step);
            self.accumulate(&mut out, &step, seen, (e, scatter, multiple));
            transmittance *= step_t;
            if transmittance < 0.5 && out.depth.is_infinite() {
                out.depth = t;
            }
        }
        out.radiance = out.emission + out.scattering + out.multiple + transmittance * behind;
        out.alpha = 1.0 - transmittance;
        out
    }

    /// What every step of the ray along `d` reads with: `level` or the voxels, the phase
    /// function's direction and g, the albedo, and the caches' own index spaces.
    #[inline(always)]
    fn ray_reading<'l>(&self, d: Vec3, level: Option<&'l FootprintLevel>) -> RayReading<'l> {
        let density = self.medium.density();
        // The caches are read in their own index space where it is not the density's (a
        // coarse cache, `lighting.coarse_cache`); `None`: the density's index point serves.
        let own_space = |t: Option<&GridTransform>| t.filter(|t| density.map(|d| d.transform()) != Some(*t)).copied();
        let cache_space = match self.lighting {
            Lighting::Cache(c) => own_space(Some(c.transform())),
            _ => None,
        };
        let multiple_space = self.multiple.and_then(|m| own_space(m.transform()));
        RayReading {
            level,
            wo: -d,
            g: self.medium.settings.g,
            albedo: self.medium.albedo(),
            cache_space,
            multiple_space,
        }
    }

    /// The empty-space skip at `x` along `d`: the advected occupancy's run with motion blur,
    /// else the footprint level's or the voxels' ([`skip_run`](Self::skip_run)).
    #[inline(always)]
    fn empty_run(
        &self,
        x: Vec3,
        d: Vec3,
        motion: Option<&MarchMotion<'_>>,
        level: Option<&FootprintLevel>,
    ) -> Result<f32, f32> {
        match (motion, level) {
            (None, None) => self.skip_run(x, d),
            (None, Some(lv)) => lv.skip_run(x, d),
            (Some(m), _) => m.occupancy.empty_run(x, d),
        }
    }

    /// σt, ε, σs·Ls and σs·Lms at the (advected) point `x`, from the ray's footprint level or
    /// the voxels.
    #[inline(always)]
    fn read_step(&self, x: Vec3, r: &RayReading<'_>) -> (f32, Vec3, Vec3, Vec3) {
        match r.level {
            Some(lv) => {
                // The level's filtered fields: σs·Ls = albedo · scale · (ρ·Ls).
                let f = lv.sample(x);
                let scale = self.medium.settings.density_scale;
                (f.density * scale, f.emission, r.albedo * scale * f.single, r.albedo * scale * f.multiple)
            }
            None => self.sample_voxels(x, r.wo, r.g, r.cache_space, r.multiple_space),
        }
    }

    /// Adds one march step's emission, single and multiple scattering (`parts`, before the
    /// step's transmittance and weight) to `out`, and with motion vectors its velocity at the
    /// point read, weighted by what it adds, with `seen`, the point on the ray.
    #[inline(always)]
    fn accumulate(&self, out: &mut RaySample, step: &MarchStep, seen: Vec3, parts: (Vec3, Vec3, Vec3)) {
        let (transmittance, w, x) = (step.transmittance, step.weight, step.x);
        let (e, scatter, multiple) = parts;
        if let Some(v) = &self.vectors {
            let weight = (transmittance * w * (e + scatter + multiple)).element_sum();
            if weight > 0.0 {
                out.motion_weight += weight;
                out.motion_point += weight * seen;
                out.motion_velocity += weight * v.velocity(x);
            }
        }
        out.emission += transmittance * w * e;
        out.scattering += transmittance * w * scatter;
        out.multiple += transmittance * w * multiple;
    }
}

/// A step's transmittance e^(−σt·dt) (exactly 1 where it holds no density) and its weight
/// w = (1 − e^(−σt·dt))/σt (dt where σt is about 0).
#[inline(always)]
fn step_weights(sigma_t: f32, dt: f32) -> (f32, f32) {
    let step_t = if sigma_t == 0.0 { 1.0 } else { (-sigma_t * dt).exp() };
    let w = if sigma_t > 1e-8 { (1.0 - step_t) / sigma_t } else { dt };
    (step_t, w)
}

/// What every step of one ray's march reads with ([`Integrator::ray_reading`]).
#[derive(Clone, Copy)]
struct RayReading<'l> {
    /// The footprint pyramid's level (`None`: the voxels).
    level: Option<&'l FootprintLevel>,
    /// Towards the camera, and the phase function's g.
    wo: Vec3,
    g: f32,
    albedo: Vec3,
    /// The single-scattering cache's and the passes' index spaces where they are not the
    /// density's (a coarse cache).
    cache_space: Option<GridTransform>,
    multiple_space: Option<GridTransform>,
}

/// Where a ray's march samples sit: sample k at t0 + (k + jitter)·dt along `o + t·d`.
#[derive(Clone, Copy)]
struct RayLattice {
    o: Vec3,
    d: Vec3,
    t0: f32,
    jitter: f32,
    dt: f32,
}

/// The motion blur's displacement along one ray at shutter time `time`: computed exactly at
/// lattice indices a stride apart ([`MOTION_STRIDE_VOXELS`]), or half a stride where it bends
/// by more than [`MOTION_SPLIT_VOXELS`], and interpolated linearly between them.
struct MotionStretches<'m, 'a> {
    motion: &'m MarchMotion<'a>,
    lattice: RayLattice,
    time: f32,
    /// Lattice indices between exact displacements, and the bend (world units) that splits a
    /// stretch.
    stride: f32,
    split: f32,
    /// The displacement at two lattice indices (ka, da) and (kb, db) (kb − ka = stride, or
    /// half of it where the displacement changes by more than `split` over a stride: then
    /// `pending` holds the stretch's far end).
    anchors: Option<(f32, Vec3, f32, Vec3)>,
    pending: Option<(f32, Vec3)>,
}

impl<'m, 'a> MotionStretches<'m, 'a> {
    /// No stretch yet, for the ray's `lattice` in a medium of `voxel` world units.
    #[inline(always)]
    fn new(motion: &'m MarchMotion<'a>, lattice: RayLattice, time: f32, voxel: f32) -> Self {
        let stride = (MOTION_STRIDE_VOXELS * voxel / lattice.dt).floor().max(1.0);
        let split = MOTION_SPLIT_VOXELS * voxel;
        MotionStretches { motion, lattice, time, stride, split, anchors: None, pending: None }
    }

    /// The advection's exact displacement at lattice index `k`.
    #[inline(always)]
    fn displacement(&self, k: f32) -> Vec3 {
        let RayLattice { o, d, t0, jitter, dt } = self.lattice;
        let x = o + d * (t0 + (k + jitter) * dt);
        self.motion.advection.advected(x, self.time) - x
    }

    /// The stretch from (ka, da): to ka + stride, or to its middle where it bends.
    #[inline(always)]
    fn stretch(&mut self, ka: f32, da: Vec3) -> (f32, Vec3, f32, Vec3) {
        let stride = self.stride;
        let (kc, dc) = (ka + stride, self.displacement(ka + stride));
        let half = (stride * 0.5).floor();
        if half >= 1.0 && (dc - da).length() > self.split {
            self.pending = Some((kc, dc));
            (ka, da, ka + half, self.displacement(ka + half))
        } else {
            self.pending = None;
            (ka, da, kc, dc)
        }
    }

    /// The displacement at lattice index `ks`, interpolated in the stretch that holds it
    /// (samples come in increasing `ks`).
    #[inline(always)]
    fn offset(&mut self, ks: f32) -> Vec3 {
        let (mut ka, mut da, mut kb, mut db) = match (self.anchors, self.pending) {
            (Some(a), _) if ks >= a.0 && ks <= a.2 => a,
            // The second half of a split stretch.
            (Some((_, _, kb, db)), Some((kc, dc))) if ks <= kc => {
                self.pending = None;
                (kb, db, kc, dc)
            }
            // The next stretch starts where the last ended.
            (Some((_, _, kb, db)), None) if ks <= kb + self.stride => self.stretch(kb, db),
            _ => self.stretch(ks, self.displacement(ks)),
        };
        // A skip may land past a split stretch's first half: its second half holds it.
        if ks > kb {
            if let Some((kc, dc)) = self.pending.take() {
                (ka, da, kb, db) = (kb, db, kc, dc);
            }
        }
        self.anchors = Some((ka, da, kb, db));
        da.lerp(db, (ks - ka) / (kb - ka))
    }
}
