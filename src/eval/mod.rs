//! Evaluation: comparing rendered images with their references, and the suite of small
//! synthetic scenes where methods fail. Sits above `render` and beside `batch`; the metrics
//! (those of `../shared/design/metrics.md`) only read images; the failure cases render through
//! `render::render_frame` from temporary fixture caches they remove, and write no other file.
//! Shared by tests and benchmarks.

mod failure_cases;
mod image_metrics;

pub use failure_cases::{
    camera_inside_fire, dim_far_field, extreme_settings, failure_cases, moving_emitter, thin_sheet, CaseResult,
};
pub use image_metrics::{luminance, luminance_relative_rmse, mean_luminance_ratio, relative_rmse, ImageMetrics};
