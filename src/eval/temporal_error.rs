//! [`temporal_error`] and [`flicker_index`]: how a method's frame-to-frame change departs from
//! the reference's own (`../shared/design/metrics.md`, "Temporal error"). A method that is
//! accurate in each frame but noisy differently in each shows it here even when its per-frame
//! error looks small. Pure; reads RGB planes only.

/// Temporal error between frames f and f+1: the RMSE (over pixels and the R, G, B channels
/// together) of (T_{f+1} − T_f) − (R_{f+1} − R_f), divided by mean(R_f) (metrics.md).
pub fn temporal_error(test: (&[[f32; 3]], &[[f32; 3]]), reference: (&[[f32; 3]], &[[f32; 3]])) -> f64 {
    let (t0, t1) = test;
    let (r0, r1) = reference;
    assert!(t0.len() == r0.len() && t1.len() == r0.len() && r1.len() == r0.len(), "images of different sizes");
    let (mut se, mut sum) = (0.0f64, 0.0f64);
    for i in 0..r0.len() {
        for c in 0..3 {
            let d = (t1[i][c] as f64 - t0[i][c] as f64) - (r1[i][c] as f64 - r0[i][c] as f64);
            se += d * d;
            sum += r0[i][c] as f64;
        }
    }
    let n = (3 * r0.len()).max(1) as f64;
    (se / n).sqrt() / (sum / n).max(1e-300)
}

/// Flicker index of a sequence: the mean of its temporal errors (metrics.md).
pub fn flicker_index(temporal_errors: &[f64]) -> f64 {
    if temporal_errors.is_empty() {
        return 0.0;
    }
    temporal_errors.iter().sum::<f64>() / temporal_errors.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_bias_does_not_flicker_but_changing_noise_does() {
        // metrics.md: the error of the change, not of the frames. Reference frames 1 → 2.
        let r = (vec![[1.0f32; 3]; 4], vec![[2.0f32; 3]; 4]);
        // 10% too bright in both frames: the change is 10% too large, 0.1 of mean(R_f) = 1.
        let biased = (vec![[1.1f32; 3]; 4], vec![[2.2f32; 3]; 4]);
        let e = temporal_error((&biased.0, &biased.1), (&r.0, &r.1));
        assert!((e - 0.1).abs() < 1e-6, "{e}");
        // A constant offset cancels in the change.
        let offset = (vec![[1.5f32; 3]; 4], vec![[2.5f32; 3]; 4]);
        assert!(temporal_error((&offset.0, &offset.1), (&r.0, &r.1)) < 1e-12);
        // Noise +0.2 on one pixel in frame 1, −0.2 in frame 2: change error 0.4 on 1 of 4 pixels.
        let mut noisy = r.clone();
        noisy.0[0] = [1.2; 3];
        noisy.1[0] = [1.8; 3];
        let e = temporal_error((&noisy.0, &noisy.1), (&r.0, &r.1));
        assert!((e - (0.16f64 / 4.0).sqrt()).abs() < 1e-6, "{e}");
        assert!((flicker_index(&[0.1, 0.3]) - 0.2).abs() < 1e-12);
    }
}
