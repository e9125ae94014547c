//! [`FilmPlan`]: what the film makes of a frame's camera samples — the camera and its
//! shutter, the samples per pixel and their seed, adaptive sampling, and which planes the image
//! holds. Lowered by the planner (`frame_plan::film_plan`); the film reads nothing else.

use glam::Vec3;

use crate::motion::MotionBlurSettings;
use crate::render::film::camera::Camera;
use crate::render::film::shutter_camera::ShutterCamera;
use crate::vdb::CacheFile;

/// What the film makes of the camera samples.
#[derive(Debug, Clone)]
pub struct FilmPlan {
    /// The frame's camera (`[camera]`; `camera.file` at the frame).
    pub camera: Camera,
    /// The camera over the shutter: moving with motion blur and a `camera.file`.
    pub shutter: ShutterCamera,
    /// The camera one frame later (`camera.file`), which motion vectors are seen by; `camera`
    /// where the file has no such frame.
    pub next_camera: Camera,
    /// The shutter's times; `None` without motion blur.
    pub blur: Option<MotionBlurSettings>,
    /// Samples per pixel (`render.spp`).
    pub spp: u32,
    /// Seed of the pixels' random streams (`render.seed`).
    pub seed: u64,
    /// Adaptive sampling's threshold (`render.adaptive_threshold`); 0 takes every sample.
    pub adaptive_threshold: f32,
    /// Luminance weights of the emission's colour space (adaptive sampling, shadow catcher).
    pub luminance: Vec3,
    /// The EXR is half float (`output.half`): a value above 65504 is refused.
    pub half: bool,
    /// Write the `motion` AOV (`output.motion_vectors`).
    pub motion_vectors: bool,
    /// Write the surface planes: the frame has surfaces and its method renders them.
    pub surface_planes: bool,
    /// Most deep samples per pixel (`output.deep_samples`); 0: no deep image.
    pub deep_samples: u32,
    /// The cache (messages name it) and the frame the shot calls it.
    pub file: CacheFile,
    pub frame: Option<i64>,
}
