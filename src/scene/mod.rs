//! The editable scene: the TOML scene file ([`SceneFile`]) with its defaults, validation (range
//! errors located at their key's line, [`KeyOrigin`]), `--set key=value` overrides and the
//! command line's typed ones ([`SceneFlags`]), paths
//! resolved against the scene file, and per-frame cameras from a camera file ([`CameraTrack`]).
//! The settings of the render's own tables are here; components below the renderer keep theirs
//! beside their code (`medium`, `emission`, `shadow`, `motion`, `surface`) and the scene file
//! assembles them. Nothing here imports `render`.
//! Parsing only: loading caches and building render data
//! belong to `render`.

mod camera_track;
mod exr_compression;
mod frame_pattern;
mod host_preset;
mod key_origin;
mod scene_file;
mod scene_flags;
mod scene_view;
mod validation;

pub use camera_track::{CameraKey, CameraTrack};
pub use exr_compression::{ExrCompression, EXR_COMPRESSIONS};
pub use frame_pattern::{expand_frame_pattern, frame_pattern_problem, MAX_FRAME_PAD};
pub use host_preset::HostPreset;
pub use key_origin::KeyOrigin;
pub use scene_flags::SceneFlags;
pub use scene_view::is_view_key;
pub use validation::Invalid;

pub use scene_file::{
    CameraSettings, LightingSettings, Method, OutputSettings, Placement, RenderSettings, SceneFile, SecondaryLights,
    VolumeSettings,
};
