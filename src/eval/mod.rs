//! Evaluation: comparing rendered images with their references. Sits above `render` and
//! beside `batch`; only reads images, never renders or writes files itself. The metrics are
//! those of `../shared/design/metrics.md`, shared by tests and benchmarks.

mod image_metrics;

pub use image_metrics::{luminance, luminance_relative_rmse, mean_luminance_ratio, relative_rmse, ImageMetrics};
