//! [`ImageMetrics`]: the error of an image against a reference in the conventions of
//! `../shared/design/metrics.md` — relative RMSE of RGB and of luminance (RMSE over the mean of
//! the reference, background pixels included), the mean luminance ratio, and the mean and
//! 99th-percentile relative error of the bright pixels (Y_R above 1% of max Y_R).

use serde::Serialize;

use crate::render::FrameImage;

/// Rec.709 luminance.
#[inline]
pub fn luminance(rgb: [f32; 3]) -> f64 {
    0.2126 * rgb[0] as f64 + 0.7152 * rgb[1] as f64 + 0.0722 * rgb[2] as f64
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImageMetrics {
    /// sqrt(mean over pixels and channels of (T − R)²) / mean(R).
    pub rel_rmse_rgb: f64,
    /// The same on Y.
    pub rel_rmse_lum: f64,
    /// mean(Y_T) / mean(Y_R).
    pub mean_lum_ratio: f64,
    /// Mean |Y_T − Y_R| / Y_R over the bright pixels.
    pub mean_rel_bright: f64,
    /// 99th percentile of the same.
    pub p99_rel_bright: f64,
}

impl ImageMetrics {
    /// Metrics of RGB planes `test` against `reference` (same length).
    pub fn of_rgb(test: &[[f32; 3]], reference: &[[f32; 3]]) -> Self {
        assert_eq!(test.len(), reference.len(), "images of different sizes");
        let n = reference.len().max(1) as f64;
        let (mut se_rgb, mut sum_rgb, mut se_y, mut sum_y, mut sum_ty) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut max_y = 0.0f64;
        for (t, r) in test.iter().zip(reference) {
            for c in 0..3 {
                se_rgb += (t[c] as f64 - r[c] as f64).powi(2);
                sum_rgb += r[c] as f64;
            }
            let (yt, yr) = (luminance(*t), luminance(*r));
            se_y += (yt - yr).powi(2);
            sum_y += yr;
            sum_ty += yt;
            max_y = max_y.max(yr);
        }
        let mut rel: Vec<f64> = test
            .iter()
            .zip(reference)
            .filter(|(_, r)| luminance(**r) > 0.01 * max_y && max_y > 0.0)
            .map(|(t, r)| (luminance(*t) - luminance(*r)).abs() / luminance(*r))
            .collect();
        rel.sort_by(f64::total_cmp);
        let mean_rel = if rel.is_empty() { 0.0 } else { rel.iter().sum::<f64>() / rel.len() as f64 };
        let p99 = if rel.is_empty() { 0.0 } else { rel[((rel.len() - 1) as f64 * 0.99).round() as usize] };
        let mean_r = sum_rgb / (3.0 * n);
        let mean_y = sum_y / n;
        ImageMetrics {
            rel_rmse_rgb: (se_rgb / (3.0 * n)).sqrt() / mean_r.max(1e-300),
            rel_rmse_lum: (se_y / n).sqrt() / mean_y.max(1e-300),
            mean_lum_ratio: sum_ty / mean_y.max(1e-300) / n,
            mean_rel_bright: mean_rel,
            p99_rel_bright: p99,
        }
    }

    /// Metrics of two frames' beauty RGB.
    pub fn of(test: &FrameImage, reference: &FrameImage) -> Self {
        Self::of_rgb(&test.rgb(), &reference.rgb())
    }
}

/// Relative RMSE of RGB (metrics.md) of pixel slices.
pub fn relative_rmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    ImageMetrics::of_rgb(test, reference).rel_rmse_rgb
}

/// Luminance relative RMSE (metrics.md) of pixel slices.
pub fn luminance_relative_rmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    ImageMetrics::of_rgb(test, reference).rel_rmse_lum
}

/// mean(Y_T) / mean(Y_R) of pixel slices.
pub fn mean_luminance_ratio(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    ImageMetrics::of_rgb(test, reference).mean_lum_ratio
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_follow_the_metrics_md_definitions() {
        // metrics.md: relative RMSE = RMSE / mean of the reference, background included.
        let reference = vec![[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [3.0, 3.0, 3.0], [0.0, 0.0, 0.0]];
        let test = vec![[1.5, 1.5, 1.5], [0.0, 0.0, 0.0], [3.0, 3.0, 3.0], [0.0, 0.0, 0.0]];
        let m = ImageMetrics::of_rgb(&test, &reference);
        // Mean R = 1; squared errors 0.25 on one of four pixels: RMSE 0.25.
        assert!((m.rel_rmse_rgb - 0.25).abs() < 1e-12, "{m:?}");
        assert!((m.rel_rmse_lum - 0.25).abs() < 1e-6, "{m:?}");
        assert!((m.mean_lum_ratio - 4.5 / 4.0).abs() < 1e-6, "{m:?}");
        // Bright pixels: the first (+50%) and the third (exact).
        assert!((m.mean_rel_bright - 0.25).abs() < 1e-6, "{m:?}");
        assert!((m.p99_rel_bright - 0.5).abs() < 1e-6, "{m:?}");
        let same = ImageMetrics::of_rgb(&reference, &reference);
        assert_eq!((same.rel_rmse_rgb, same.rel_rmse_lum, same.mean_lum_ratio), (0.0, 0.0, 1.0));
    }

    #[test]
    fn luminance_error_ignores_a_hue_shift_of_equal_luminance() {
        let reference = vec![[1.0, 1.0, 1.0]; 4];
        // Shift red against blue keeping Y: 0.2126·dr + 0.0722·db = 0.
        let dr = 0.1;
        let db = -0.2126 * dr / 0.0722;
        let test = vec![[1.0 + dr, 1.0, 1.0 + db]; 4];
        let m = ImageMetrics::of_rgb(&test, &reference);
        assert!(m.rel_rmse_lum < 1e-6 && m.rel_rmse_rgb > 0.1, "{m:?}");
    }
}
