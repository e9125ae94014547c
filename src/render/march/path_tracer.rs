//! [`PathTracer`]: the unbiased volumetric path tracer of lgh.md §0 — the same medium, emission
//! model, camera and pixel seeding as the [`Integrator`](crate::render::Integrator), with light that
//! scatters any number of times. It is the reference of multiple scattering and the method a
//! user would otherwise reach for.
//!
//! Free paths are sampled by delta tracking against the per-block majorants σ̄ of
//! [`MajorantGrid`] (σ̄ ≥ σt everywhere, and ≥ [`EMISSION_SAMPLES_PER_VOXEL`]/h where the
//! emission grid is non-zero). Along every segment, each tentative collision x adds β·ε(x)/σ̄:
//! tentative collisions occur at rate σ̄·T(t) along the ray, so their sum estimates ∫ T ε dt
//! without bias. A tentative collision is real with probability σt/σ̄; there the path scatters
//! (β ×= albedo = σs/σt, a new direction sampled exactly from Henyey–Greenstein, so the phase
//! function cancels its density) until the order limit. Russian roulette from the third
//! scattering on keeps the path with probability max(β) and divides β by it.
//!
//! **Orders**: a path collects the emission of its camera segment (order 0, the `emission`
//! AOV), of the segment after its first scattering (order 1, `scattering`), and so on (orders
//! ≥ 2, `multiple_scattering`); it ends at the next real collision once it has scattered
//! `orders` times. The background is seen by camera rays only (as in lgh.md §0: in-scattered
//! light comes from emission). Alpha is the fraction of camera rays that collide (an unbiased
//! estimate of 1 − T); Z is the nearest first collision among a pixel's samples, not the
//! T = ½ distance of the march.

use glam::Vec3;

use crate::emission::EmissionModel;
use crate::grid::{GridTransform, MajorantGrid, MajorantSource};
use crate::medium::{direction_about, sample_henyey_greenstein, Medium};
use crate::motion::Advection;
use crate::render::film::camera::Camera;
use crate::render::march::integrator::RaySample;
use crate::sampling::PixelRng;

/// Tentative collisions per voxel of the emission grid where it is non-zero (the floor of σ̄
/// there): emission in smoke-free fire is sampled at least this densely. 1: more samples lower
/// the noise less than they cost (`benches/RESULTS.md`, "Path tracer").
pub const EMISSION_SAMPLES_PER_VOXEL: f32 = 1.0;

/// Russian roulette starts before this scattering (1 = the first).
const ROULETTE_FROM_SCATTERING: u32 = 3;

pub struct PathTracer<'a> {
    medium: Medium<'a>,
    emission: &'a EmissionModel<'a>,
    majorants: MajorantGrid,
    /// Motion blur ([`with_motion`](Self::with_motion)): the advection and the majorants grown
    /// by its reach, which bound σt wherever a point of a cell reads the medium.
    motion: Option<(Advection<'a>, MajorantGrid)>,
    /// Most scattering events on a path (0: emission only).
    orders: u32,
    background: Vec3,
}

impl<'a> PathTracer<'a> {
    /// A tracer rendering scattering orders 0…`orders`.
    pub fn new(medium: Medium<'a>, emission: &'a EmissionModel<'a>, orders: u32, background: Vec3) -> Self {
        let sources = Self::sources(&medium, emission);
        let transform = medium.density().or(emission.source()).map_or(GridTransform::uniform(1.0), |g| *g.transform());
        let majorants = MajorantGrid::build(transform, &sources);
        PathTracer { medium, emission, majorants, motion: None, orders, background }
    }

    /// Majorant sources: σ̄ ≥ σt, and the emission's floor where it is non-zero.
    fn sources(medium: &Medium<'a>, emission: &'a EmissionModel<'a>) -> Vec<MajorantSource<'a>> {
        let mut sources = Vec::new();
        if let Some(d) = medium.density() {
            sources.push(MajorantSource { grid: d, scale: medium.settings.density_scale, floor: 0.0 });
        }
        if let Some(s) = emission.source() {
            let floor = EMISSION_SAMPLES_PER_VOXEL / s.transform().voxel_size().min_element();
            sources.push(MajorantSource { grid: s, scale: 0.0, floor });
        }
        sources
    }

    /// This tracer with motion blur: a path at shutter time τ reads the medium and the emission
    /// at every point advected back by `advection` (exactly, at every tentative collision: the
    /// whole path, its scattering included, sees the medium of its time — the twin of the
    /// march's blur, whose lighting is the frame's). A reach of 0 leaves the tracer as it was.
    pub fn with_motion(mut self, advection: Advection<'a>) -> Self {
        if advection.reach() > 0.0 {
            let sources = Self::sources(&self.medium, self.emission);
            let grown = MajorantGrid::build_dilated(*self.majorants.transform(), &sources, advection.reach());
            self.motion = Some((advection, grown));
        }
        self
    }

    /// One path from `o` along unit `d` at shutter time `time` (frames from the frame; 0
    /// without motion blur); `depth` is the distance of the camera ray's first real collision
    /// (+∞ if none) and `alpha` 1 if it had one, so that their means over samples estimate
    /// 1 − T.
    pub fn trace(&self, o: Vec3, d: Vec3, time: f32, rng: &mut PixelRng) -> RaySample {
        self.trace_counted(o, d, time, rng, u64::MAX).0
    }

    /// [`trace`](Self::trace) that also counts the path's tentative collisions, the path
    /// tracer's unit of work, and stops the path after `cap` of them: then the count adds the
    /// collisions the segment it stopped in would still take at its σ̄ (a lower bound of the
    /// rest of the path, +∞ when σ̄ overflows the segment).
    pub fn trace_counted(&self, o: Vec3, d: Vec3, time: f32, rng: &mut PixelRng, cap: u64) -> (RaySample, f64) {
        let mut out = RaySample { depth: f32::INFINITY, ..Default::default() };
        let (advection, majorants) = match &self.motion {
            Some((a, m)) if time != 0.0 => (Some(a), m),
            _ => (None, &self.majorants),
        };
        let albedo = self.medium.albedo();
        let g = self.medium.settings.g;
        let (mut x, mut dir) = (o, d);
        let mut beta = Vec3::ONE;
        let mut order = 0u32;
        let mut collisions = 0u64;
        let mut rest = 0.0f64;
        loop {
            let mut hit = None;
            let mut collected = Vec3::ZERO;
            majorants.walk(x, dir, f32::INFINITY, |t0, t1, sigma_bar| {
                let mut t = t0;
                loop {
                    let next = t - (1.0 - rng.next_f32()).ln() / sigma_bar;
                    // A σ̄ so large that the free path is below t's precision still advances.
                    t = if next > t { next } else { t.next_up() };
                    if t >= t1 {
                        return true;
                    }
                    collisions += 1;
                    if collisions >= cap {
                        rest = sigma_bar as f64 * (t1 - t) as f64;
                        return false;
                    }
                    let p = x + dir * t;
                    let p = advection.map_or(p, |a| a.advected(p, time));
                    collected += self.emission.emission(p) / sigma_bar;
                    if rng.next_f32() * sigma_bar < self.medium.sigma_t(p) {
                        hit = Some(t);
                        return false;
                    }
                }
            });
            if collisions >= cap {
                break;
            }
            let c = beta * collected;
            match order {
                0 => out.emission += c,
                1 => out.scattering += c,
                _ => out.multiple += c,
            }
            let Some(t) = hit else {
                if order == 0 {
                    out.radiance = self.background;
                }
                break;
            };
            if order == 0 {
                out.alpha = 1.0;
                out.depth = t;
            }
            if order >= self.orders {
                break;
            }
            beta *= albedo;
            if beta.max_element() <= 0.0 {
                break;
            }
            if order + 1 >= ROULETTE_FROM_SCATTERING {
                let q = beta.max_element().min(1.0);
                if rng.next_f32() >= q {
                    break;
                }
                beta /= q;
            }
            x += dir * t;
            let cos = sample_henyey_greenstein(g, rng.next_f32());
            dir = direction_about(dir, cos, 2.0 * std::f32::consts::PI * rng.next_f32());
            order += 1;
        }
        out.radiance += out.emission + out.scattering + out.multiple;
        (out, collisions as f64 + rest)
    }

    /// The mean tentative collisions of one camera sample, measured before the frame on
    /// [`PILOT_PATHS`] paths through a grid of pixels (deterministic: seeded like the frame's
    /// own samples), each stopped after [`PILOT_CAP`] collisions (its count then a lower
    /// bound). It follows the density: ×10 the density, about ×10 the collisions of a dense
    /// medium. [`frame_cost`](crate::render::frame::frame_cost) turns it into seconds.
    pub fn pilot_collisions(&self, camera: &Camera, seed: u64) -> f64 {
        let n = (PILOT_PATHS as f64).sqrt().ceil() as u32;
        let mut total = 0.0;
        for j in 0..n {
            for i in 0..n {
                let (px, py) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let (x, y) = ((px * camera.width as f32) as u32, (py * camera.height as f32) as u32);
                let mut rng = PixelRng::new(seed, x, y, 0);
                let d = camera.direction(px * camera.width as f32, py * camera.height as f32);
                total += self.trace_counted(camera.origin, d, 0.0, &mut rng, PILOT_CAP).1;
            }
        }
        total / (n * n) as f64
    }
}

/// Pilot paths of [`PathTracer::pilot_collisions`] (a square grid of about this many pixels).
pub const PILOT_PATHS: usize = 256;
/// Collisions after which a pilot path stops: 256 × 20 000 collisions cost at most ~0.2 s.
pub const PILOT_CAP: u64 = 20_000;
