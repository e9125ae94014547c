//! Evaluation: comparing rendered images with their references, and the suite of small
//! synthetic scenes where methods fail. Sits above `render` and beside `batch`; the metrics
//! (those of `../shared/design/metrics.md`: image error, temporal error and flicker, the Pareto
//! front, equal-error times) only read images and measured (time, error) points; the failure
//! cases render through `render::render_frame` from temporary fixture caches they remove, and
//! write no other file. Shared by tests and benchmarks (`benches/eval/` is the evaluation
//! harness that renders and reports).

mod equal_error;
mod failure_cases;
mod image_metrics;
mod pareto_front;
mod temporal_error;

pub use equal_error::{time_to_error, EqualError};
pub use failure_cases::{
    camera_inside_fire, dim_far_field, dim_far_field_each, dim_far_field_with, extreme_settings, failure_cases,
    moving_emitter, thin_sheet, thin_sheet_with, CaseResult,
};
pub use image_metrics::{luminance, luminance_relative_rmse, mean_luminance_ratio, relative_rmse, ImageMetrics};
pub use pareto_front::pareto_front;
pub use temporal_error::{flicker_index, temporal_error};
