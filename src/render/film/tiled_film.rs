//! The film: every pixel rendered in parallel over 16×16 tiles from its own seeded samples
//! ([`render_image`], so the image does not depend on the number of threads), and the policy
//! for values the output cannot hold ([`check_finite`]: a NaN, an infinity or a value beyond
//! the half-float range stops the frame before anything is written).

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::error::Error;
use crate::render::film::camera::{Camera, NDC_NEAR};
use crate::render::film::deep_pixels::DeepPixel;
use crate::render::film::film_plan::FilmPlan;
use crate::render::film::frame_image::{FrameImage, SurfacePlanes};
use crate::render::film::pixel_samples::PixelSamples;
use crate::render::film::shutter_camera::ShutterCamera;
use crate::render::march::integrator::RaySample;
use crate::render::observer::Progress;
use crate::sampling::PixelRng;

const TILE: u32 = 16;

/// Largest finite half float: EXR half channels hold nothing brighter.
const HALF_MAX: f32 = 65504.0;

/// Refuses an image with a non-finite value, or one a half-float EXR cannot hold, in any
/// colour plane (Z is +∞ by design where the volume never becomes opaque).
pub fn check_finite(film: &FilmPlan, what: &str, image: &FrameImage) -> Result<(), Error> {
    let limit = if film.half { HALF_MAX } else { f32::MAX };
    let planes: [(&str, Box<dyn Iterator<Item = f32> + '_>); 4] = [
        ("beauty", Box::new(image.beauty.iter().flatten().copied())),
        ("emission", Box::new(image.emission.iter().flatten().copied())),
        ("scattering", Box::new(image.scattering.iter().flatten().copied())),
        ("multiple_scattering", Box::new(image.multiple_scattering.iter().flatten().copied())),
    ];
    for (name, values) in planes {
        let channels = if name == "beauty" { 4 } else { 3 };
        if let Some((i, v)) = values.enumerate().find(|(_, v)| !(v.abs() <= limit)) {
            let p = (i / channels) as u32;
            let (x, y) = (p % image.width, p / image.width);
            let fix = if v.is_finite() {
                "it exceeds the half-float range of the EXR: set output.half = false, or lower"
            } else {
                "the emission or density overflows 32-bit floats: lower"
            };
            return Err(Error::Overflow(format!(
                "{what}: {name} pixel ({x}, {y}) is {v}, not a finite value the output can hold; {fix} \
                 volume.emission.intensity or volume.density_scale (nothing was written)"
            )));
        }
    }
    Ok(())
}

/// One camera sample's ray.
#[derive(Debug, Clone, Copy)]
pub struct CameraRay {
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
    /// The march offset in [0, 1) (stratified over the pixel's samples).
    pub jitter: f32,
    /// Shutter time (frames from the frame; 0 without motion blur), stratified likewise.
    pub time: f32,
    /// Where the sample sits on the film (pixels; the top-left corner at 0).
    pub pixel: [f32; 2],
}

/// What renders one camera sample: its ray and the sample's own generator for everything else.
pub type CameraSample<'t> = &'t (dyn Fn(&CameraRay, &mut PixelRng) -> RaySample + Sync);

/// Renders every pixel, in parallel over 16×16 tiles; each pixel's samples come from its own
/// seeded generator, so the image does not depend on the number of threads. With adaptive
/// sampling (`render.adaptive_threshold`) a pixel may stop before `render.spp`.
pub fn render_image(film: &FilmPlan, trace: CameraSample<'_>, progress: Progress<'_>) -> FrameImage {
    render_samples(film, trace, progress, true)
}

/// [`render_image`] with every pixel taking all `render.spp` samples of the set adaptive
/// sampling draws from: a pass that must see every sample the image may take (the voxels a
/// `reference` cache must hold).
pub fn render_image_every_sample(film: &FilmPlan, trace: CameraSample<'_>, progress: Progress<'_>) -> FrameImage {
    render_samples(film, trace, progress, false)
}

/// The camera rays of a frame's samples: where sample `s` of pixel (x, y) looks from, at its
/// shutter time (the film and the deep pass take the same rays).
struct SampleRays<'s> {
    camera: Camera,
    shutter: &'s ShutterCamera,
    blur: Option<&'s crate::motion::MotionBlurSettings>,
}

impl<'s> SampleRays<'s> {
    fn new(film: &'s FilmPlan) -> Self {
        SampleRays { camera: film.camera, shutter: &film.shutter, blur: film.blur.as_ref() }
    }

    #[inline]
    fn ray(&self, samples: &PixelSamples, x: u32, y: u32, s: u32) -> CameraRay {
        let [jx, jy, jitter] = samples.get(s);
        let time = self.blur.map_or(0.0, |b| b.time(samples.time(s)));
        let camera = if self.shutter.moves() { self.shutter.at(time) } else { self.camera };
        let pixel = [x as f32 + jx, y as f32 + jy];
        let dir = camera.direction(pixel[0], pixel[1]);
        CameraRay { origin: camera.origin, dir, jitter, time, pixel }
    }
}

/// The deep samples of every pixel (row-major), from every one of its `render.spp` camera
/// rays — the film's own, all of them (with adaptive sampling the film may stop a pixel
/// earlier) — marched by `march` into its [`DeepPixel`] of `bins` bins over where its rays
/// cross the volume (`clip`), in parallel over rows.
pub fn render_deep(
    film: &FilmPlan,
    clip: &(dyn Fn(Vec3, Vec3) -> Option<(f32, f32)> + Sync),
    march: &(dyn Fn(&CameraRay, &mut DeepPixel) + Sync),
    bins: usize,
    progress: Progress<'_>,
) -> Vec<Vec<[f32; 6]>> {
    let rays = SampleRays::new(film);
    let (w, h) = (rays.camera.width, rays.camera.height);
    let spp = film.spp;
    let done = AtomicUsize::new(0);
    let rows: Vec<Vec<Vec<[f32; 6]>>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut pixel = DeepPixel::new(0.0, 1.0, bins);
            let mut pixel_rays = Vec::with_capacity(spp as usize);
            let row = (0..w)
                .map(|x| {
                    let samples = PixelSamples::new(film.seed, x, y, spp);
                    pixel_rays.clear();
                    pixel_rays.extend((0..spp).map(|s| rays.ray(&samples, x, y, s)));
                    let span = pixel_rays
                        .iter()
                        .filter_map(|r| clip(r.origin, r.dir))
                        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)));
                    let Some((t0, t1)) = span else { return Vec::new() };
                    pixel.reset(t0, t1);
                    for r in &pixel_rays {
                        march(r, &mut pixel);
                        pixel.end_ray();
                    }
                    pixel.samples()
                })
                .collect();
            progress.progress("deep", done.fetch_add(1, Ordering::Relaxed) + 1, h as usize);
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

fn render_samples(film: &FilmPlan, trace: CameraSample<'_>, progress: Progress<'_>, may_stop: bool) -> FrameImage {
    let rays = SampleRays::new(film);
    let camera = rays.camera;
    let (w, h) = (camera.width, camera.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE)).flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty))).collect();
    let done = AtomicUsize::new(0);
    let results: Vec<Vec<(u32, u32, RaySample)>> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            for y in ty * TILE..((ty + 1) * TILE).min(h) {
                for x in tx * TILE..((tx + 1) * TILE).min(w) {
                    out.push((x, y, pixel_mean(film, &rays, trace, (x, y), may_stop)));
                }
            }
            progress.progress("render", done.fetch_add(1, Ordering::Relaxed) + 1, tiles.len());
            out
        })
        .collect();
    let (image, clamped) = gathered_image(film, results.into_iter().flatten());
    if clamped > 0 {
        let file = &film.file;
        let next_frame = film.frame.or(file.frame).map_or_else(String::new, |f| format!(" (frame {})", f + 1));
        progress.warning(&format!(
            "{file}: the next frame's camera{next_frame} is at or past the camera plane of what {clamped} pixels \
             see, or they move more than the image's diagonal in a frame: their motion vectors are clamped (depth at \
             the camera's near plane, {NDC_NEAR} world units; length at the diagonal)"
        ));
    }
    image
}

/// The mean of pixel (x, y)'s camera samples: all `spp` of them, or with adaptive sampling
/// (`render.adaptive_threshold`, [`converged`]) and `may_stop`, as many as its own light needs.
/// Depth is the nearest sample's; the motion sums stay sums (weighted by the screen motion).
#[inline]
fn pixel_mean(
    film: &FilmPlan,
    rays: &SampleRays<'_>,
    trace: CameraSample<'_>,
    (x, y): (u32, u32),
    may_stop: bool,
) -> RaySample {
    let spp = film.spp;
    let threshold = film.adaptive_threshold as f64;
    let weights = film.luminance;
    let mut acc = RaySample { depth: f32::INFINITY, ..Default::default() };
    let samples = PixelSamples::new(film.seed, x, y, spp);
    let samples = if threshold > 0.0 { samples.progressive() } else { samples };
    // Samples, their luminance and alpha sums, and the sums at the last power of two.
    let (mut n, mut sum, mut alpha) = (0u32, 0.0f64, 0.0f64);
    let mut half = (0u32, 0.0f64);
    for s in 0..spp {
        let mut rng = PixelRng::new(film.seed, x, y, s);
        let r = trace(&rays.ray(&samples, x, y, s), &mut rng);
        acc.radiance += r.radiance;
        acc.alpha += r.alpha;
        acc.emission += r.emission;
        acc.scattering += r.scattering;
        acc.multiple += r.multiple;
        acc.depth = acc.depth.min(r.depth);
        acc.motion_weight += r.motion_weight;
        acc.motion_point += r.motion_point;
        acc.motion_velocity += r.motion_velocity;
        acc.surface += r.surface;
        acc.fire_light += r.fire_light;
        acc.unshadowed += r.unshadowed;
        n += 1;
        if threshold > 0.0 {
            sum += r.radiance.dot(weights) as f64;
            alpha += r.alpha as f64;
            if n.is_power_of_two() {
                if may_stop && n >= ADAPTIVE_MIN && n < spp && converged(half, (n, sum), alpha, threshold) {
                    break;
                }
                half = (n, sum);
            }
        }
    }
    let inv = 1.0 / n as f32;
    acc.radiance *= inv;
    acc.alpha *= inv;
    acc.emission *= inv;
    acc.scattering *= inv;
    acc.multiple *= inv;
    acc.surface *= inv;
    acc.fire_light *= inv;
    acc.unshadowed *= inv;
    acc
}

/// The image of the pixels' means (`results`: x, y and the mean), with the motion AOV and the
/// surface planes the film writes, and how many motion vectors were clamped.
fn gathered_image(film: &FilmPlan, results: impl Iterator<Item = (u32, u32, RaySample)>) -> (FrameImage, usize) {
    let (camera, weights) = (film.camera, film.luminance);
    let (w, h) = (camera.width, camera.height);
    let mut image = FrameImage::new(w, h);
    // Motion vectors see the camera's own motion too: where a point is one frame later, seen
    // by the next frame's camera.
    let next = film.next_camera;
    if film.motion_vectors {
        image.motion = Some(vec![[0.0; 2]; (w * h) as usize]);
    }
    // `pathtrace` and `manylight` leave the surfaces out (a warning says so).
    if film.surface_planes {
        image.surfaces = Some(SurfacePlanes::new((w * h) as usize));
    }
    let mut clamped = 0usize;
    for (x, y, s) in results {
        let i = (y * w + x) as usize;
        image.beauty[i] = [s.radiance.x, s.radiance.y, s.radiance.z, s.alpha];
        image.emission[i] = s.emission.to_array();
        image.scattering[i] = s.scattering.to_array();
        image.multiple_scattering[i] = s.multiple.to_array();
        image.depth[i] = s.depth;
        if let Some(motion) = &mut image.motion {
            let (m, clamp) = screen_motion(&camera, &next, &s);
            motion[i] = m;
            clamped += clamp as usize;
        }
        if let Some(p) = &mut image.surfaces {
            p.surface[i] = s.surface.to_array();
            p.fire_light[i] = s.fire_light.to_array();
            p.shadow_catcher[i] = shadow_catcher(s.fire_light, s.unshadowed, weights).to_array();
        }
    }
    (image, clamped)
}

/// The shadow catcher of a pixel: the luminance of the fire's light on the surface with the
/// smoke's shadows over that without them (grey: what comp multiplies a plate by; per channel,
/// Cycles' blackbody's slightly negative blue would make ratios of noise), in [0, 1]; 1 where
/// nothing lights a surface.
pub fn shadow_catcher(shadowed: Vec3, unshadowed: Vec3, luminance: Vec3) -> Vec3 {
    let (s, u) = (shadowed.dot(luminance), unshadowed.dot(luminance));
    Vec3::splat(if u > 0.0 { (s / u).clamp(0.0, 1.0) } else { 1.0 })
}

/// The fewest samples an adaptive pixel takes; it is checked at every power of two from here.
const ADAPTIVE_MIN: u32 = 8;

/// Whether a pixel's mean luminance over `n` samples (sum `sum`) is known to within
/// `threshold` of itself: its mean over the first n/2 samples (`half`: count and sum) differs
/// from it by at most `threshold` × the mean. Every prefix of the progressive set is
/// stratified over the pixel, so the two differ by their noise, not by the pixel's detail (the
/// samples' own variance, or two interleaved halves, would count detail as noise). A pixel
/// whose samples saw nothing at all (luminance and alpha 0) stops too.
fn converged(half: (u32, f64), (n, sum): (u32, f64), alpha: f64, threshold: f64) -> bool {
    let mean = sum / n as f64;
    let early = half.1 / half.0.max(1) as f64;
    (early - mean).abs() <= threshold * mean.abs() || (sum == 0.0 && alpha == 0.0)
}

/// The `motion` AOV of a pixel: where the weighted mean point its samples saw moves in one
/// frame at their weighted mean velocity, seen by the next frame's camera (`next`), in pixels
/// (x right, y up); 0 where nothing was seen. A moved point nearer the next camera's plane
/// than [`NDC_NEAR`] (a camera flying into the smoke) is projected from that depth, and a
/// vector longer than the image's diagonal is shortened to it: every vector is finite and
/// bounded. The flag says either clamp was applied.
fn screen_motion(camera: &Camera, next: &Camera, s: &RaySample) -> ([f32; 2], bool) {
    if !(s.motion_weight > 0.0) {
        return ([0.0; 2], false);
    }
    let p = s.motion_point / s.motion_weight;
    let v = s.motion_velocity / s.motion_weight;
    let Some(a) = camera.project(p) else { return ([0.0; 2], false) };
    let (b, near) = next.project_clamped(p + v, NDC_NEAR);
    let m = Vec2::new(b.0 - a.0, a.1 - b.1);
    let diagonal = Vec2::new(camera.width as f32, camera.height as f32).length();
    let length = m.length();
    if length <= diagonal {
        return (m.to_array(), near);
    }
    // Longer than the diagonal, or not finite (a velocity of 10³⁸ still makes one).
    let m = if length.is_finite() { m * (diagonal / length) } else { Vec2::ZERO };
    (m.to_array(), true)
}
