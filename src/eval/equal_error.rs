//! [`time_to_error`]: the time a method with a ladder of measured (time, error) points needs to
//! reach a given error — the "equal-error time" of the speed/error chart. Pure.
//!
//! Between two measured points the ladder is interpolated linearly in log time and log error
//! (straight lines on the log–log chart). Below the most accurate measured point the error of a
//! Monte Carlo method falls as time^(−½) (its variance as 1/samples), so the ladder is
//! extrapolated with that slope from its last point, and the answer says so.

/// Seconds to reach an error, and whether the ladder had to be extrapolated to get it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EqualError {
    pub seconds: f64,
    /// True when `target` lies below every measured error (Monte Carlo slope −½ assumed).
    pub extrapolated: bool,
}

/// The first time at which the ladder `points` (time, error; any order) reaches `target`:
/// `None` for an empty ladder or a non-positive target. Already reached at the fastest point:
/// that point's time.
pub fn time_to_error(points: &[(f64, f64)], target: f64) -> Option<EqualError> {
    let mut p: Vec<(f64, f64)> =
        points.iter().copied().filter(|(t, e)| *t > 0.0 && *e > 0.0 && t.is_finite() && e.is_finite()).collect();
    if p.is_empty() || !(target > 0.0) {
        return None;
    }
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if p[0].1 <= target {
        return Some(EqualError { seconds: p[0].0, extrapolated: false });
    }
    for w in p.windows(2) {
        let ((t0, e0), (t1, e1)) = (w[0], w[1]);
        if e1 <= target {
            // log e is linear in log t between the two points.
            let s = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
            return Some(EqualError { seconds: (t0.ln() + s * (t1.ln() - t0.ln())).exp(), extrapolated: false });
        }
    }
    // Most accurate point: the one with the smallest error; e ∝ t^(−½) from there.
    let &(t, e) = p.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    Some(EqualError { seconds: t * (e / target).powi(2), extrapolated: true })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_on_the_log_log_line() {
        // e = 1/√t exactly: (1, 1), (4, 0.5), (16, 0.25); e = 0.35 at t = (1/0.35)² = 8.163.
        let ladder = [(16.0, 0.25), (1.0, 1.0), (4.0, 0.5)];
        let r = time_to_error(&ladder, 0.35).unwrap();
        assert!(!r.extrapolated);
        assert!((r.seconds - 1.0 / 0.35f64.powi(2)).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn below_the_ladder_extrapolates_with_the_monte_carlo_slope() {
        let r = time_to_error(&[(1.0, 1.0), (4.0, 0.5)], 0.1).unwrap();
        assert!(r.extrapolated);
        assert!((r.seconds - 4.0 * 25.0).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn already_reached_and_degenerate_ladders() {
        assert_eq!(
            time_to_error(&[(2.0, 0.1), (8.0, 0.05)], 0.5),
            Some(EqualError { seconds: 2.0, extrapolated: false })
        );
        assert_eq!(time_to_error(&[], 0.5), None);
        assert_eq!(time_to_error(&[(1.0, 1.0)], 0.0), None);
    }
}
