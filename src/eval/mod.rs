//! Evaluation: comparing rendered images with their references. Sits above `render` and
//! beside `batch`; reads images and measured (time, error) points, never renders or writes
//! files itself. The metrics are those of `../shared/design/metrics.md`, shared by tests and
//! benchmarks (`benches/eval/` is the evaluation harness that renders and reports).

mod equal_error;
mod image_metrics;
mod pareto_front;
mod temporal_error;

pub use equal_error::{time_to_error, EqualError};
pub use image_metrics::{luminance, luminance_relative_rmse, mean_luminance_ratio, relative_rmse, ImageMetrics};
pub use pareto_front::pareto_front;
pub use temporal_error::{flicker_index, temporal_error};
