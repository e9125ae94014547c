//! The film wing: the camera and its shutter, the per-pixel sample streams, the tiled film that
//! turns camera samples into a [`FrameImage`], and the deep pixels. Knows nothing of the medium
//! or of lighting: a camera sample is a closure handed in by the frame.

pub(crate) mod camera;
pub(crate) mod deep_pixels;
pub(crate) mod film_plan;
pub(crate) mod frame_image;
pub(crate) mod pixel_samples;
pub(crate) mod shutter_camera;
pub(crate) mod tiled_film;
