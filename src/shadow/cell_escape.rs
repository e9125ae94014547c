//! How much of a uniformly emitting, absorbing ball's own light leaves it, and how much stays
//! (the near field of a secondary light at σt·h ≫ 1). A multiple-scattering pass turns every
//! scattering cell into a light of the power it scatters (lgh.md §5); that light is born
//! throughout the cell, not at its centre. Part of it is scattered or absorbed again before it
//! leaves the cell; the rest escapes through the cell's surface. The level-0 ball rule
//! (lgh.md §1, `lights::ball_falloff`) ignores attenuation inside the ball: its fluence at the
//! cell's own centre is σs·F·R per unit fluence F, which exceeds the albedo's bound a·F as soon
//! as σt·R > 1, so every pass gained energy in thick smoke. With these two quantities a cell
//! re-absorbs a·(1 − P_esc) of the light it received and passes a·P_esc on: never more than a.
//!
//! Pure functions of the ball's optical radius τ = σt·R; knows nothing of grids or lights.

/// Escape probability of light emitted uniformly and isotropically inside a homogeneous ball of
/// optical radius τ = σt·R (first-flight escape, the classical result for a sphere):
/// P_esc(τ) = 3/(8τ³) · [2τ² − 1 + (1 + 2τ)·e^(−2τ)]. 1 − ¾τ for thin balls (¾R is the mean
/// chord from a uniform point to the surface), 3/(4τ) for thick ones (only the skin's light
/// leaves). Evaluated by its series below τ = 0.05 (the closed form cancels there).
pub fn escape_probability(tau: f32) -> f32 {
    let t = tau.max(0.0) as f64;
    if t < 0.05 {
        // 1 − 3t/4 + 2t²/5 − t³/6 + 2t⁴/35 (next term t⁵/60 < 6e-9 here).
        return (1.0 - t * (0.75 - t * (0.4 - t * (1.0 / 6.0 - t * (2.0 / 35.0))))) as f32;
    }
    let bracket = 2.0 * t * t - 1.0 + (1.0 + 2.0 * t) * (-2.0 * t).exp();
    (3.0 / (8.0 * t * t * t) * bracket) as f32
}

/// Mean fluence inside a homogeneous ball of radius `r` and optical radius τ per unit radiant
/// intensity I of its own uniform emission: what the ball absorbs or scatters of its own light,
/// σt·F̄·ΔV = 4π·I·(1 − P_esc), so F̄/I = 3·(1 − P_esc(τ))/(τ·R²). 2.25/R² for a thin ball (the
/// unattenuated ball rule's mean, between its 3/R² at the centre and 1.5/R² at the surface),
/// 3/(τR²) for a thick one; as fluence per unit of the fluence F that made the light
/// (I = σs·F·ΔV/4π), a·(1 − P_esc) ≤ a.
pub fn self_fluence(tau: f32, r: f32) -> f32 {
    let t = tau.max(0.0);
    let ratio = if t < 0.05 {
        // (1 − P_esc)/τ = 3/4 − 2t/5 + t²/6 − 2t³/35.
        0.75 - t * (0.4 - t * (1.0 / 6.0 - t * (2.0 / 35.0)))
    } else {
        (1.0 - escape_probability(t)) / t
    };
    3.0 * ratio / (r * r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form of P_esc, in f64 (valid away from τ = 0).
    fn closed(t: f64) -> f64 {
        3.0 / (8.0 * t * t * t) * (2.0 * t * t - 1.0 + (1.0 + 2.0 * t) * (-2.0 * t).exp())
    }

    #[test]
    fn escape_probability_limits_and_continuity() {
        assert_eq!(escape_probability(0.0), 1.0);
        // Thin: 1 − ¾τ (mean chord ¾R); thick: 3/(4τ).
        assert!((escape_probability(1e-3) - (1.0 - 0.75e-3)).abs() < 1e-6);
        for t in [50.0f32, 200.0, 1000.0] {
            assert!((escape_probability(t) * 4.0 * t / 3.0 - 1.0).abs() < 2.0 / t, "{t}");
        }
        // Values of the closed form, and the series joins it at 0.05.
        for t in [0.05, 0.1, 0.5, 1.0, 3.0, 10.0] {
            assert!((escape_probability(t as f32) as f64 - closed(t)).abs() < 1e-6, "{t}");
        }
        let (below, above) = (escape_probability(0.05 - 1e-6), escape_probability(0.05 + 1e-6));
        assert!((below - above).abs() < 1e-5, "{below} vs {above}");
        // Decreasing in τ, inside (0, 1].
        let mut prev = 1.0;
        for i in 1..4000 {
            let p = escape_probability(i as f32 * 0.01);
            assert!(p > 0.0 && p <= prev, "τ = {}: {p} after {prev}", i as f32 * 0.01);
            prev = p;
        }
    }

    /// The mean self-fluence is the ball rule's mean 2.25/R² when thin, falls as 3/(τR²) when
    /// thick, and as a share of the fluence that made the light never exceeds 1 (times the
    /// albedo): a cell cannot re-absorb more of its own light than it scattered.
    #[test]
    fn self_fluence_is_bounded_by_what_the_cell_scattered() {
        let r = 0.4f32;
        assert!((self_fluence(0.0, r) * r * r - 2.25).abs() < 1e-6);
        assert!((self_fluence(100.0, r) * r * r * 100.0 / 3.0 - 1.0).abs() < 0.02);
        for i in 0..2000 {
            let tau = i as f32 * 0.05;
            // I = σs·F·ΔV/4π with σs = τ/R (albedo 1), ΔV = 4πR³/3: I/F = τR²/3.
            let share = self_fluence(tau, r) * tau * r * r / 3.0;
            let expected = 1.0 - escape_probability(tau);
            assert!(share <= 1.0 && (share - expected).abs() < 1e-5, "τ = {tau}: {share} vs {expected}");
        }
        let (below, above) = (self_fluence(0.05 - 1e-6, r), self_fluence(0.05 + 1e-6, r));
        assert!((below / above - 1.0).abs() < 1e-5);
    }
}
