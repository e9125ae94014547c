//! The level blend weights of `../shared/design/lgh.md` §3 (Eq. 2–4), r = r_ℓ = α·h_ℓ.
//! Consecutive levels' weights sum to 1 at every distance: level ℓ falls from 1 at r_ℓ to 0 at
//! 2r_ℓ = r_ℓ+1 exactly where level ℓ+1 rises from 0 at r_ℓ+1/2 to 1 at r_ℓ+1.

/// Eq. 2, a level between the first and the top: 0 up to r/2, rising linearly to 1 at r,
/// falling linearly to 0 at 2r.
#[inline]
pub fn middle(d: f32, r: f32) -> f32 {
    if d <= 0.5 * r || d >= 2.0 * r {
        0.0
    } else if d <= r {
        (d - 0.5 * r) / (0.5 * r)
    } else {
        (2.0 * r - d) / r
    }
}

/// Eq. 3, the first used level (0 or ℓmin): 1 up to r, falling linearly to 0 at 2r.
#[inline]
pub fn first(d: f32, r: f32) -> f32 {
    if d <= r {
        1.0
    } else if d >= 2.0 * r {
        0.0
    } else {
        (2.0 * r - d) / r
    }
}

/// Eq. 4, the top level: 0 up to r/2, rising linearly to 1 at r, then 1 (never falls off).
#[inline]
pub fn top(d: f32, r: f32) -> f32 {
    if d <= 0.5 * r {
        0.0
    } else if d >= r {
        1.0
    } else {
        (d - 0.5 * r) / (0.5 * r)
    }
}

/// The weight of `level` at distance `d` in a hierarchy using levels `first_level..=top_level`.
/// A single used level takes every distance (weight 1).
#[inline]
pub fn weight(level: usize, first_level: usize, top_level: usize, d: f32, r: f32) -> f32 {
    if first_level == top_level {
        1.0
    } else if level == first_level {
        first(d, r)
    } else if level == top_level {
        top(d, r)
    } else {
        middle(d, r)
    }
}

/// The distance range [lo, hi) in which `level` has non-zero weight (hi = ∞ for the top).
#[inline]
pub fn support(level: usize, first_level: usize, top_level: usize, r: f32) -> (f32, f32) {
    let lo = if level == first_level { 0.0 } else { 0.5 * r };
    let hi = if level == top_level { f32::INFINITY } else { 2.0 * r };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consecutive_levels_sum_to_one_at_every_distance() {
        // lgh.md §3 Eq. 2–4: Σ_ℓ B_ℓ(d) = 1, with and without ℓmin, top level by Eq. 4.
        let h0 = 0.03125f32;
        for alpha in [1.0f32, 1.5, 2.0, 4.0] {
            for (first_level, top_level) in [(0usize, 5usize), (2, 5), (0, 1), (3, 3), (1, 7)] {
                let n = 200_000;
                let dmax = 4.0 * alpha * h0 * (1 << top_level) as f32;
                for i in 0..=n {
                    let d = dmax * i as f32 / n as f32;
                    let sum: f32 = (first_level..=top_level)
                        .map(|l| weight(l, first_level, top_level, d, alpha * h0 * (1 << l) as f32))
                        .sum();
                    assert!((sum - 1.0).abs() < 1e-5, "α={alpha} levels {first_level}..={top_level} d={d}: {sum}");
                    // At most two levels contribute at any distance.
                    let nonzero = (first_level..=top_level)
                        .filter(|&l| weight(l, first_level, top_level, d, alpha * h0 * (1 << l) as f32) > 0.0)
                        .count();
                    assert!(nonzero <= 2);
                }
            }
        }
    }

    #[test]
    fn shapes_of_eq_2_to_4() {
        let r = 2.0;
        assert_eq!(middle(0.9, r), 0.0);
        assert_eq!(middle(1.5, r), 0.5);
        assert_eq!(middle(2.0, r), 1.0);
        assert_eq!(middle(3.0, r), 0.5);
        assert_eq!(middle(4.0, r), 0.0);
        assert_eq!(first(0.0, r), 1.0);
        assert_eq!(first(3.0, r), 0.5);
        assert_eq!(top(1.5, r), 0.5);
        assert_eq!(top(1e9, r), 1.0);
        assert_eq!(support(2, 0, 4, r), (1.0, 4.0));
        assert_eq!(support(0, 0, 4, r), (0.0, 4.0));
        assert_eq!(support(4, 0, 4, r), (1.0, f32::INFINITY));
    }
}
