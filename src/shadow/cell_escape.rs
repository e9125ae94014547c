//! How much of a uniformly emitting, absorbing ball's own light reaches its centre: the near
//! field of a secondary light at σt·h ≫ 1. A multiple-scattering pass turns every scattering
//! cell into a light of the power it scatters (lgh.md §5); that light is born throughout the
//! cell and is attenuated by the cell itself before it reaches the cell's centre. The level-0
//! ball rule (lgh.md §1, `lights::ball_falloff`) ignores that attenuation: its fluence at the
//! centre, σs·F·R per unit fluence F that made the light, exceeds the albedo's bound a·F as
//! soon as σt·R > 1, so every pass gained energy in thick smoke (×40 density: 3.3× the path
//! tracer's mean). Attenuated, the centre receives a·F·(1 − e^(−σt·R)) ≤ a·F; outside the ball
//! the shadow march from the centre already applies the cell's own e^(−σt·R).
//!
//! A pure function of the ball's optical radius τ = σt·R; knows nothing of grids or lights.

/// The share of the unattenuated ball rule's fluence at the centre of a homogeneous emitting
/// ball of optical radius τ = σt·R that the ball's own extinction lets through:
/// ∫₀^R e^(−σt·r) dr / R = (1 − e^(−τ))/τ. 1 − τ/2 for thin balls (the ball rule is exact in
/// the limit), 1/τ for thick ones (only the last mean free path around the centre reaches
/// it). Evaluated by its series below τ = 1e-3 (the closed form cancels there).
pub fn self_absorption(tau: f32) -> f32 {
    let t = tau.max(0.0);
    if t < 1e-3 {
        // 1 − t/2 + t²/6 (next term t³/24 < 5e-11 here).
        return 1.0 - t * (0.5 - t / 6.0);
    }
    -(-t).exp_m1() / t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (1 − e^(−τ))/τ: 1 at τ = 0, 1/τ when thick, continuous at the series' end, decreasing;
    /// as the centre's share of what made the light (τ × it, albedo 1) never above 1.
    #[test]
    fn self_absorption_limits_and_bound() {
        assert_eq!(self_absorption(0.0), 1.0);
        assert!((self_absorption(1e-4) - (1.0 - 0.5e-4)).abs() < 1e-7);
        for t in [0.01f64, 0.1, 0.5, 1.0, 3.0, 10.0] {
            let closed = (1.0 - (-t).exp()) / t;
            assert!((self_absorption(t as f32) as f64 - closed).abs() < 1e-6, "{t}");
        }
        for t in [100.0f32, 1e4] {
            assert!((self_absorption(t) * t - 1.0).abs() < 1e-4, "{t}");
        }
        let (below, above) = (self_absorption(1e-3 - 1e-7), self_absorption(1e-3 + 1e-7));
        assert!((below - above).abs() < 1e-6, "{below} vs {above}");
        let mut prev = 1.0;
        for i in 1..4000 {
            let t = i as f32 * 0.05;
            let s = self_absorption(t);
            // At the centre the ball rule gives σs·F·R = a·τ·F; attenuated, a·F·(1 − e^(−τ)).
            assert!(s > 0.0 && s <= prev && s * t <= 1.0, "τ = {t}: {s} after {prev}");
            prev = s;
        }
    }
}
