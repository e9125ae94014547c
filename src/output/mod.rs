//! Writing images — and reading one back ([`RgbImage`]) — baked VDBs ([`write_baked_vdb`]) and light rigs ([`write_light_rig`]): the production EXR (half RGBA beauty,
//! AOV channels, metadata), its deep EXR ([`write_deep_exr`]) and the 8-bit sRGB PNG preview, and the rules every output obeys
//! ([`AtomicFile`]): written under a temporary name beside the target and renamed into place, so
//! a failed or interrupted write never leaves a partial file; only ever a regular file; never
//! one of the inputs ([`check_outputs`]). [`check_complete_exr`], [`check_complete_deep_exr`] and
//! [`check_complete_png`] tell a whole output from a cut-short one. Knows nothing of how the
//! image was rendered.

mod atomic_file;
mod baked_vdb;
mod complete_exr;
mod complete_png;
mod deep_exr_output;
mod exr_input;
mod exr_output;
mod output_paths;
mod png_preview;
mod usd_rig;
mod vdb_uuid;

pub use atomic_file::{check_output_target, remove_temporaries_on_signals, write_atomically, AtomicFile};
pub use baked_vdb::{check_complete_bake, write_baked_vdb, SCATTER_GRID, SCATTER_UNIT};
pub use complete_exr::{check_complete_deep_exr, check_complete_exr};
pub use complete_png::check_complete_png;
pub use deep_exr_output::write_deep_exr;
pub use exr_input::RgbImage;
pub use exr_output::{write_exr, ExrMetadata, ExrPlanes};
pub use output_paths::{check_outputs, OutputTarget};
pub use png_preview::{srgb_encode, write_png};
pub use usd_rig::{rig_json, usd_color_intensity, usda_text, write_light_rig, RigDescription};
