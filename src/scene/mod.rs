//! The editable scene: the TOML scene file ([`SceneFile`]) with its defaults, validation and
//! `--set key=value` overrides, paths resolved against the scene file. Parsing only: loading
//! caches and building render data belong to `render`.

mod frame_pattern;
mod scene_file;

pub use frame_pattern::expand_frame_pattern;

pub use scene_file::{
    CameraSettings, LightingSettings, Method, OutputSettings, Placement, RenderSettings, SceneFile, VolumeSettings,
};
