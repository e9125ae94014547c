//! [`pareto_front`]: which (time, error) points of a speed/error chart no other point beats on
//! both axes. Pure; knows nothing of how the points were measured.

/// For each point `(seconds, error)`, whether it is on the Pareto front: no other point is at
/// least as fast and at least as accurate while strictly better on one of the two. Points with a
/// non-finite coordinate are never on the front.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            t.is_finite()
                && e.is_finite()
                && !points.iter().any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e) && t2.is_finite())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_beaten_on_both_axes_is_off_the_front() {
        // (1, 5) and (4, 1) trade time for error; (3, 6) is slower and worse than (1, 5);
        // (4, 2) is as fast as (4, 1) and worse; the NaN point is never on the front.
        let p = [(1.0, 5.0), (3.0, 6.0), (4.0, 1.0), (4.0, 2.0), (f64::NAN, 0.1)];
        assert_eq!(pareto_front(&p), vec![true, false, true, false, false]);
    }

    #[test]
    fn identical_points_are_both_on_the_front() {
        assert_eq!(pareto_front(&[(2.0, 2.0), (2.0, 2.0)]), vec![true, true]);
    }
}
