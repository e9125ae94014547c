//! [`PixelSamples`]: where a pixel's samples fall in (x within the pixel, y within the pixel,
//! march offset, and the shutter time with motion blur) — the Hammersley set of the sample count (i/n, base-2 and base-3 radical
//! inverses) shifted toroidally by a random vector per pixel (Cranley–Patterson rotation). Each
//! sample is uniform over the cube, so estimates stay unbiased; together the n samples are
//! stratified (for n = 4^k, one per cell of a √n×√n grid of the pixel), so the noise of edges
//! and fine structure falls much faster than with independent samples. Seeded per pixel, so
//! results do not depend on thread count or tile order.

use crate::sampling::PixelRng;

#[derive(Debug, Clone, Copy)]
pub struct PixelSamples {
    n: u32,
    shift: [f32; 3],
    /// The shutter coordinate's shift (drawn after the other three, so they are unchanged).
    time_shift: f32,
    /// Every prefix stratified ([`progressive`](Self::progressive)).
    progressive: bool,
}

/// The generator stream of a pixel's shift (the per-sample streams use 0..spp).
const SHIFT_STREAM: u32 = u32::MAX;

impl PixelSamples {
    pub fn new(seed: u64, x: u32, y: u32, n: u32) -> Self {
        let mut rng = PixelRng::new(seed, x, y, SHIFT_STREAM);
        let shift = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
        PixelSamples { n: n.max(1), shift, time_shift: rng.next_f32(), progressive: false }
    }

    /// The set shifted by `shift` (each component in [0, 1)); the shutter coordinate unshifted.
    pub fn with_shift(n: u32, shift: [f32; 3]) -> Self {
        PixelSamples { n: n.max(1), shift, time_shift: 0.0, progressive: false }
    }

    /// The same shifts over a progressive set (adaptive sampling): the Halton points — base-2,
    /// 3 and 5 radical inverses, base 7 for the shutter — so that every prefix 0…k of the
    /// samples is stratified, not only the whole set.
    pub fn progressive(mut self) -> Self {
        self.progressive = true;
        self
    }

    /// Sample `s` (< n): a point of [0, 1)³.
    #[inline]
    pub fn get(&self, s: u32) -> [f32; 3] {
        let u = if self.progressive {
            [radical_inverse(2, s), radical_inverse(3, s), radical_inverse(5, s)]
        } else {
            [s as f32 / self.n as f32, radical_inverse(2, s), radical_inverse(3, s)]
        };
        std::array::from_fn(|d| wrap(u[d] + self.shift[d]))
    }
}

impl PixelSamples {
    /// Sample `s`'s shutter coordinate in [0, 1): the base-5 radical inverse, shifted like the
    /// others, so a pixel's samples spread over the shutter as they do over the pixel.
    #[inline]
    pub fn time(&self, s: u32) -> f32 {
        wrap(radical_inverse(if self.progressive { 7 } else { 5 }, s) + self.time_shift)
    }
}

/// v mod 1 for v in [0, 2), strictly below 1.
#[inline]
fn wrap(v: f32) -> f32 {
    let f = if v >= 1.0 { v - 1.0 } else { v };
    if f >= 1.0 {
        0.0
    } else {
        f
    }
}

/// The digits of `i` in `base` mirrored about the radix point: 0.d0 d1 d2 … (van der Corput).
#[inline]
fn radical_inverse(base: u32, mut i: u32) -> f32 {
    let inv = 1.0 / base as f64;
    let (mut value, mut scale) = (0.0f64, inv);
    while i > 0 {
        value += (i % base) as f64 * scale;
        i /= base;
        scale *= inv;
    }
    (value as f32).min(1.0 - f32::EPSILON / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_samples_fill_every_cell_of_a_four_by_four_grid_once() {
        let set = PixelSamples::with_shift(16, [0.0; 3]);
        let mut cells = [0u32; 16];
        for s in 0..16 {
            let [x, y, _] = set.get(s);
            cells[(x * 4.0) as usize * 4 + (y * 4.0) as usize] += 1;
        }
        assert_eq!(cells, [1; 16]);
        // The march offsets fall in 16 distinct sixteenths... or close: at most two per eighth.
        let mut eighths = [0u32; 8];
        (0..16).for_each(|s| eighths[(set.get(s)[2] * 8.0) as usize] += 1);
        assert!(eighths.iter().all(|&c| c <= 3), "{eighths:?}");
        // The shutter times of 25 samples fall one in each 25th of the shutter.
        let set = PixelSamples::with_shift(25, [0.0; 3]);
        let mut slots = [0u32; 25];
        (0..25).for_each(|s| slots[(set.time(s) * 25.0 + 1e-3) as usize] += 1);
        assert!(slots.iter().all(|&c| c == 1), "{slots:?}");
    }

    #[test]
    fn shifted_samples_stay_in_the_unit_cube_and_are_uniform_over_pixels() {
        let n = 7;
        let mut mean = [0.0f64; 3];
        let pixels = 4000;
        for p in 0..pixels {
            let set = PixelSamples::new(5, p % 64, p / 64, n);
            for s in 0..n {
                let u = set.get(s);
                assert!(u.iter().all(|&v| (0.0..1.0).contains(&v)), "{u:?}");
                (0..3).for_each(|d| mean[d] += u[d] as f64);
            }
        }
        for m in mean {
            let m = m / (pixels * n) as f64;
            // Uniform: mean ½ within a few standard errors (σ = 1/√12 per sample, √(28000) samples).
            assert!((m - 0.5).abs() < 0.01, "{m}");
        }
        assert_eq!(radical_inverse(2, 1), 0.5);
        assert_eq!(radical_inverse(3, 5), 2.0 / 3.0 + 1.0 / 9.0);
    }
}
