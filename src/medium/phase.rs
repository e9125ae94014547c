//! The Henyey–Greenstein phase function.

/// p(cos θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2}), normalised over the sphere; θ is the
/// angle between the incident light's travel direction and the scattered direction.
#[inline]
pub fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let denom = 1.0 + g * g - 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * std::f32::consts::PI * denom * denom.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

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
