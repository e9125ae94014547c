//! Image error in the project's one convention (`../shared/design/metrics.md`): relative RMSE
//! `sqrt(mean((T − R)²)) / mean(R)` over all pixels and the R, G, B channels together, the same
//! on Rec.709 luminance, and the mean luminance ratio. Images are slices of linear RGB pixels.

use glam::Vec3;

const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

fn check_sizes(test: &[[f32; 3]], reference: &[[f32; 3]]) {
    assert_eq!(test.len(), reference.len(), "images of different sizes");
}

/// Relative RMSE of RGB: sqrt(mean over pixels and channels of (T − R)²) / mean(R).
pub fn relative_rmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    check_sizes(test, reference);
    let (mut sq, mut sum) = (0.0f64, 0.0f64);
    for (t, r) in test.iter().zip(reference) {
        for c in 0..3 {
            sq += ((t[c] - r[c]) as f64).powi(2);
            sum += r[c] as f64;
        }
    }
    let n = (3 * reference.len()).max(1) as f64;
    (sq / n).sqrt() / (sum / n)
}

fn luminance(p: &[f32; 3]) -> f64 {
    LUMINANCE.dot(Vec3::from(*p)) as f64
}

/// Relative RMSE of Rec.709 luminance.
pub fn luminance_relative_rmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    check_sizes(test, reference);
    let n = reference.len().max(1) as f64;
    let sq: f64 = test.iter().zip(reference).map(|(t, r)| (luminance(t) - luminance(r)).powi(2)).sum();
    (sq / n).sqrt() / (reference.iter().map(luminance).sum::<f64>() / n)
}

/// mean(Y_T) / mean(Y_R).
pub fn mean_luminance_ratio(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    check_sizes(test, reference);
    test.iter().map(luminance).sum::<f64>() / reference.iter().map(luminance).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_follow_the_convention() {
        let r = vec![[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]];
        let t = vec![[1.0, 1.0, 1.0], [0.5, 0.5, 0.5]];
        // mean(R) = 0.5; mean((T − R)²) = 0.125 → sqrt = 0.3536; / 0.5 = 0.7071.
        assert!((relative_rmse(&t, &r) - 0.5f64.sqrt()).abs() < 1e-6);
        assert!((luminance_relative_rmse(&t, &r) - 0.5f64.sqrt()).abs() < 1e-6);
        assert!((mean_luminance_ratio(&t, &r) - 1.5).abs() < 1e-6);
        assert_eq!(relative_rmse(&r, &r), 0.0);
    }
}
