//! The Henyey–Greenstein phase function: its value and its exact inverse-CDF sampling.

use glam::Vec3;

/// p(cos θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2}), normalised over the sphere; θ is the
/// angle between the incident light's travel direction and the scattered direction.
#[inline]
pub fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * std::f32::consts::PI * denom * denom.sqrt())
}

/// [`henyey_greenstein`] for light from a point light at `light` scattered at `x` toward unit
/// `wo` (pointing back to the viewer): θ between the light's travel direction x − light and
/// `wo` (cos θ = 0 when `x` is the light's own position).
#[inline]
pub fn henyey_greenstein_from(light: Vec3, x: Vec3, wo: Vec3, g: f32) -> f32 {
    let d = x - light;
    let len = d.length();
    let cos = if len > 0.0 { d.dot(wo) / len } else { 0.0 };
    henyey_greenstein(cos, g)
}

/// cos θ distributed as [`henyey_greenstein`] for a uniform `u` in [0, 1): the inverse of its
/// CDF, cos θ = (1 + g² − ((1 − g²) / (1 − g + 2g·u))²) / (2g), and 2u − 1 for g ≈ 0 (θ from
/// the incident travel direction, as in [`henyey_greenstein`]).
#[inline]
pub fn sample_henyey_greenstein(g: f32, u: f32) -> f32 {
    if g.abs() < 1e-3 {
        return 2.0 * u - 1.0;
    }
    let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
    ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
}

/// The unit direction at angle acos(`cos_theta`) from unit `axis`, turned by `phi` about it.
#[inline]
pub fn direction_about(axis: Vec3, cos_theta: f32, phi: f32) -> Vec3 {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (b1, b2) = axis.any_orthonormal_pair();
    (b1 * (sin_theta * phi.cos()) + b2 * (sin_theta * phi.sin()) + axis * cos_theta).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampled cos θ has the density 2π·p(cos θ): a histogram of 20 bins against the
    /// integral of p over each bin (midpoint rule), for forward, backward and no asymmetry.
    #[test]
    fn sampling_follows_the_phase_function() {
        let n = 200_000;
        for g in [-0.6f32, 0.0, 0.4, 0.85] {
            let mut bins = [0usize; 20];
            for i in 0..n {
                let c = sample_henyey_greenstein(g, (i as f32 + 0.5) / n as f32);
                bins[(((c + 1.0) * 10.0) as usize).min(19)] += 1;
            }
            for (b, &count) in bins.iter().enumerate() {
                let lo = -1.0 + b as f32 * 0.1;
                let expect: f32 = (0..100)
                    .map(|k| henyey_greenstein(lo + (k as f32 + 0.5) * 0.001, g) * 0.001 * 2.0 * std::f32::consts::PI)
                    .sum();
                let got = count as f32 / n as f32;
                assert!((got - expect).abs() < 0.01 * expect + 2e-4, "g={g} bin {b}: {got} vs {expect}");
            }
        }
        let d = direction_about(Vec3::new(0.0, 0.6, 0.8), 0.3, 1.0);
        assert!((d.length() - 1.0).abs() < 1e-6 && (d.dot(Vec3::new(0.0, 0.6, 0.8)) - 0.3).abs() < 1e-6);
    }

    #[test]
    fn normalised_and_isotropic_at_zero() {
        for g in [-0.7f32, 0.0, 0.3, 0.9] {
            let n = 20_000;
            // ∫ p dω = 2π ∫_{-1}^{1} p(μ) dμ = 1.
            let s: f32 = (0..n).map(|i| henyey_greenstein(-1.0 + 2.0 * (i as f32 + 0.5) / n as f32, g)).sum::<f32>()
                * 2.0
                / n as f32
                * 2.0
                * std::f32::consts::PI;
            assert!((s - 1.0).abs() < 2e-3, "g={g}: {s}");
        }
        assert!((henyey_greenstein(0.3, 0.0) - 1.0 / (4.0 * std::f32::consts::PI)).abs() < 1e-7);
    }
}
