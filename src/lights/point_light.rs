//! [`PointLight`] and the fall-off functions (`../shared/design/lgh.md` §1).

use glam::Vec3;

/// An isotropic point light: position (world) and radiant intensity (W/sr per RGB channel).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointLight {
    pub position: Vec3,
    pub intensity: Vec3,
}

/// Radius of the ball with the volume of a cube of edge `h`: h · (3/(4π))^(1/3) ≈ 0.62 h.
pub fn ball_radius(h: f32) -> f32 {
    h * (3.0 / (4.0 * std::f32::consts::PI)).cbrt()
}

/// Plain point-light fall-off 1/d².
#[inline]
pub fn inverse_square(d2: f32) -> f32 {
    1.0 / d2
}

/// Fluence per unit intensity at distance `d` from a uniformly emitting ball of radius `r`
/// (lgh.md §1): φ(d)/I = 3/(2R³d) · [R·d + ½(R² − d²)·ln((d + R)/|d − R|)].
/// Finite everywhere (3/R² at the centre, 1.5/R² on the surface) and continuous: inside
/// R/4 and beyond 2R the formula is evaluated by its series (truncation < 3e-5 relative).
#[inline]
pub fn ball_falloff(d: f32, r: f32) -> f32 {
    if d >= 2.0 * r {
        // Outside: (1/d²)·Σ_{m≥1} 3u^(2m−2)/(4m² − 1), u = R/d.
        let u2 = (r / d) * (r / d);
        let s = 1.0 + u2 * (1.0 / 5.0 + u2 * (3.0 / 35.0 + u2 * (1.0 / 21.0 + u2 * (1.0 / 33.0))));
        return s / (d * d);
    }
    let v = d / r;
    if v < 0.25 {
        // Inside near the centre: (3/R²)·(1 − v²/3 − v⁴/15 − v⁶/35).
        let v2 = v * v;
        return 3.0 / (r * r) * (1.0 - v2 * (1.0 / 3.0 + v2 * (1.0 / 15.0 + v2 / 35.0)));
    }
    let (d, r) = (d as f64, r as f64);
    let gap = (d - r).abs();
    if gap < 1e-9 * r {
        return (1.5 / (r * r)) as f32;
    }
    let bracket = r * d + 0.5 * (r * r - d * d) * ((d + r) / gap).ln();
    (3.0 / (2.0 * r * r * r * d) * bracket) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact(d: f64, r: f64) -> f64 {
        3.0 / (2.0 * r * r * r * d) * (r * d + 0.5 * (r * r - d * d) * ((d + r) / (d - r).abs()).ln())
    }

    #[test]
    fn ball_falloff_limits_and_far_field() {
        // lgh.md §1: 3I/R² at the centre, 1.5I/R² at the surface, within 2.3% of I/d² at 3R.
        let r = 0.7f32;
        assert!((ball_falloff(0.0, r) * r * r - 3.0).abs() < 1e-5);
        assert!((ball_falloff(r, r) * r * r - 1.5).abs() < 1e-4);
        let d = 3.0 * r;
        let ratio = ball_falloff(d, r) * d * d;
        assert!(ratio > 1.0 && ratio < 1.024, "{ratio}"); // 1 + 1/45 + 3/2835 + …
        let d = 100.0 * r;
        assert!((ball_falloff(d, r) * d * d - 1.0).abs() < 1e-4);
    }

    #[test]
    fn ball_falloff_matches_the_formula_and_is_continuous() {
        let r = 1.0f32;
        let mut prev = ball_falloff(0.0, r);
        let n = 40_000;
        for i in 1..=n {
            let d = i as f32 * 5.0 / n as f32;
            let v = ball_falloff(d, r);
            assert!(v.is_finite() && v > 0.0);
            if (d - r).abs() > 1e-3 {
                let e = exact(d as f64, r as f64) as f32;
                assert!((v / e - 1.0).abs() < 5e-5, "d={d}: {v} vs {e}");
            }
            // Monotone decreasing with no jumps: a step of 1.25e-4 R changes it by < 0.5% (the
            // slope is logarithmically steep at the surface d = R, but the value is continuous).
            assert!(v <= prev * 1.000_001 && v > prev * 0.995, "d={d}: {prev} -> {v}");
            prev = v;
        }
    }
}
