//! [`DeepPixel`]: one pixel's deep samples — the light its camera rays gather and the
//! transmittance they keep, binned by distance along the pixel's central ray into at most
//! `output.deep_samples` volumetric samples (Z to ZBack), so that compositing them front to
//! back over gives the pixel's flat colour and alpha (before the background). The bins take the
//! mean over the rays of the light each bin adds (seen from the camera), A_b, and of the
//! transmittance past it, T_b; the sample's alpha is 1 − T_b/T_(b−1) and its premultiplied
//! colour A_b/T_(b−1), so that Σ_b C_b·Π_(a<b)(1 − α_a) = Σ_b A_b: flattening telescopes to the
//! pixel's mean, bit for bit in exact arithmetic. Knows nothing of files.

use glam::Vec3;

/// The transmittance below which a pixel is opaque: later bins add nothing to the flat image.
const OPAQUE: f32 = 1e-6;

/// One pixel's bins.
#[derive(Debug, Clone)]
pub struct DeepPixel {
    t0: f32,
    t1: f32,
    light: Vec<Vec3>,
    /// Σ over rays of each bin's end transmittance.
    transmittance: Vec<f32>,
    rays: u32,
    /// The current ray's bins (`begin_ray` … `end_ray`).
    ray_light: Vec<Vec3>,
    ray_end: Vec<Option<f32>>,
}

impl DeepPixel {
    /// `bins` bins over [t0, t1] (distances along the rays).
    pub fn new(t0: f32, t1: f32, bins: usize) -> Self {
        let bins = bins.max(1);
        DeepPixel {
            t0,
            t1: t1.max(t0 + 1e-6),
            light: vec![Vec3::ZERO; bins],
            transmittance: vec![0.0; bins],
            rays: 0,
            ray_light: vec![Vec3::ZERO; bins],
            ray_end: vec![None; bins],
        }
    }

    /// The same bins emptied, over [t0, t1] (one allocation serves a row of pixels).
    pub fn reset(&mut self, t0: f32, t1: f32) {
        self.t0 = t0;
        self.t1 = t1.max(t0 + 1e-6);
        self.light.fill(Vec3::ZERO);
        self.transmittance.fill(0.0);
        self.rays = 0;
        self.ray_light.fill(Vec3::ZERO);
        self.ray_end.fill(None);
    }

    fn bin(&self, t: f32) -> usize {
        let n = self.light.len();
        (((t - self.t0) / (self.t1 - self.t0) * n as f32).floor().max(0.0) as usize).min(n - 1)
    }

    /// A march step of the current ray at distance `t`: the light it adds (seen from the
    /// camera) and the transmittance past it.
    pub fn add(&mut self, t: f32, radiance: Vec3, transmittance_after: f32) {
        let b = self.bin(t);
        self.ray_light[b] += radiance;
        self.ray_end[b] = Some(transmittance_after);
    }

    /// Ends the current ray: its bins join the pixel's.
    pub fn end_ray(&mut self) {
        let mut t = 1.0;
        for b in 0..self.light.len() {
            if let Some(end) = self.ray_end[b].take() {
                t = end;
            }
            self.light[b] += std::mem::take(&mut self.ray_light[b]);
            self.transmittance[b] += t;
        }
        self.rays += 1;
    }

    /// The pixel's deep samples `[R, G, B, A, Z, ZBack]` (colour premultiplied), front to
    /// back; bins that add nothing are left out, and nothing after the pixel turns opaque.
    pub fn samples(&self) -> Vec<[f32; 6]> {
        let n = self.light.len();
        let inv = 1.0 / self.rays.max(1) as f32;
        let dz = (self.t1 - self.t0) / n as f32;
        let mut out = Vec::new();
        let mut before = 1.0f32;
        for b in 0..n {
            if before < OPAQUE {
                break;
            }
            let a = self.light[b] * inv;
            let after = (self.transmittance[b] * inv).min(before);
            let alpha = 1.0 - after / before;
            if a != Vec3::ZERO || alpha > 0.0 {
                let c = a / before;
                // Both ends by the same formula: a sample's back is the next one's front, bit for bit.
                let (z, z_back) = (self.t0 + dz * b as f32, self.t0 + dz * (b + 1) as f32);
                out.push([c.x, c.y, c.z, alpha, z, z_back]);
            }
            before = after;
        }
        // Held for the whole frame: no room left over.
        out.shrink_to_fit();
        out
    }
}

/// Composites deep samples front to back ("over"): the flat premultiplied colour and alpha.
pub fn flatten(samples: &[[f32; 6]]) -> ([f32; 3], f32) {
    let (mut c, mut t) = (Vec3::ZERO, 1.0f32);
    for s in samples {
        c += Vec3::new(s[0], s[1], s[2]) * t;
        t *= 1.0 - s[3];
    }
    (c.to_array(), 1.0 - t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattening_the_bins_gives_the_mean_of_the_rays() {
        // Two rays through the same bins, different light and absorption.
        let mut p = DeepPixel::new(1.0, 5.0, 4);
        let rays: [&[(f32, Vec3, f32)]; 2] = [
            &[(1.5, Vec3::new(0.2, 0.1, 0.0), 0.8), (2.5, Vec3::splat(0.1), 0.5), (4.5, Vec3::splat(0.05), 0.4)],
            &[(1.2, Vec3::new(0.0, 0.3, 0.1), 0.9), (3.9, Vec3::splat(0.2), 0.3)],
        ];
        let (mut light, mut t_end) = (Vec3::ZERO, 0.0);
        for ray in rays {
            for &(t, l, after) in ray {
                p.add(t, l, after);
                light += l;
            }
            t_end += ray.last().unwrap().2;
            p.end_ray();
        }
        let s = p.samples();
        assert!(s.len() <= 4 && !s.is_empty());
        assert!(s.windows(2).all(|w| w[0][5] <= w[1][4]), "front to back, not overlapping");
        let (c, alpha) = flatten(&s);
        let want = light / 2.0;
        assert!((Vec3::from(c) - want).abs().max_element() < 1e-6, "{c:?} vs {want}");
        assert!((alpha - (1.0 - t_end / 2.0)).abs() < 1e-6, "{alpha}");
    }

    #[test]
    fn an_empty_pixel_has_no_samples() {
        let mut p = DeepPixel::new(0.0, 1.0, 8);
        p.end_ray();
        assert!(p.samples().is_empty());
        assert_eq!(flatten(&[]), ([0.0; 3], 0.0));
    }
}
