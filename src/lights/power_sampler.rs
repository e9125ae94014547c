//! [`PowerSampler`]: picks one light of a set with probability proportional to its power, in
//! constant time (Walker's alias table, built once by Vose's method, immutable and `Sync`).
//! Knows nothing of where the picked light's contribution goes.

use super::point_light::PointLight;

/// An alias table over lights; a light's power is Σ |I_c| over its RGB channels (a colour
/// channel can be negative: Cycles' blackbody below ~1 900 K).
#[derive(Debug, Clone, Default)]
pub struct PowerSampler {
    /// Per column: the probability of keeping the column's own light (else its alias).
    keep: Vec<f64>,
    alias: Vec<u32>,
    total_power: f64,
}

impl PowerSampler {
    /// The power a light is picked in proportion to.
    #[inline]
    pub fn power(light: &PointLight) -> f64 {
        light.intensity.to_array().iter().map(|c| c.abs() as f64).sum()
    }

    pub fn new(lights: &[PointLight]) -> Self {
        let n = lights.len();
        let total_power: f64 = lights.iter().map(Self::power).sum();
        if n == 0 || !(total_power > 0.0) {
            return PowerSampler::default();
        }
        // Vose: scaled probabilities n·p_j; small ones (< 1) are topped up by large ones.
        let mut scaled: Vec<f64> = lights.iter().map(|l| Self::power(l) * n as f64 / total_power).collect();
        let mut keep = vec![1.0; n];
        let mut alias: Vec<u32> = (0..n as u32).collect();
        let (mut small, mut large): (Vec<u32>, Vec<u32>) = (0..n as u32).partition(|&j| scaled[j as usize] < 1.0);
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            keep[s as usize] = scaled[s as usize];
            alias[s as usize] = l;
            scaled[l as usize] -= 1.0 - scaled[s as usize];
            if scaled[l as usize] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What is left keeps itself (probability 1, up to rounding).
        PowerSampler { keep, alias, total_power }
    }

    pub fn is_empty(&self) -> bool {
        self.keep.is_empty()
    }

    /// The light index for 64 uniform random bits `u`: the high 32 bits choose the column, the
    /// low 32 whether to take its alias.
    #[inline]
    pub fn sample(&self, u: u64) -> usize {
        let n = self.keep.len() as u64;
        let column = (((u >> 32) * n) >> 32) as usize;
        let coin = (u & 0xFFFF_FFFF) as f64 / 4_294_967_296.0;
        if coin < self.keep[column] {
            column
        } else {
            self.alias[column] as usize
        }
    }

    /// The probability that [`sample`](Self::sample) picks `light` (one of the set).
    #[inline]
    pub fn pdf(&self, light: &PointLight) -> f64 {
        Self::power(light) / self.total_power
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The alias table reproduces the power distribution: every light's share of 2²⁰ evenly
    /// spread draws is its power share within 3 standard errors, and a light of zero power is
    /// never drawn.
    #[test]
    fn picks_in_proportion_to_power() {
        let powers = [1.0f32, 0.0, 7.5, 0.25, 3.0, 0.001, 12.0];
        let lights: Vec<PointLight> = powers
            .iter()
            .map(|&p| PointLight { position: Vec3::ZERO, intensity: Vec3::new(p, -0.5 * p, 0.5 * p) })
            .collect();
        let s = PowerSampler::new(&lights);
        let n = 1u64 << 20;
        let mut counts = vec![0u64; lights.len()];
        let mut rng = crate::sampling::PixelRng::new(5, 0, 0, 0);
        for _ in 0..n {
            counts[s.sample(rng.next_u64())] += 1;
        }
        let total: f32 = powers.iter().sum();
        for (j, &c) in counts.iter().enumerate() {
            let p = (powers[j] / total) as f64;
            assert!((s.pdf(&lights[j]) - p).abs() < 1e-6 * p + 1e-12);
            let se = (p * (1.0 - p) / n as f64).sqrt();
            let got = c as f64 / n as f64;
            assert!((got - p).abs() <= 3.0 * se + 1e-12, "light {j}: {got} vs {p}");
        }
        assert_eq!(counts[1], 0);
        assert!(PowerSampler::new(&[]).is_empty());
    }
}
