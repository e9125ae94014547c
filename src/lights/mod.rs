//! Point lights and their fall-off: the level-0 lights of a frame (every emissive voxel, no
//! threshold), the secondary lights of multiple scattering (every scattering voxel re-emitting
//! its in-scattered light) and the near-field rule shared by the hierarchy and its brute-force twin
//! (`../shared/design/lgh.md` §1), and picking one light in proportion to its power (the many-light
//! method). Knows nothing of the hierarchy that samples them.

mod emissive_lights;
mod point_light;
mod power_sampler;
mod scattered_lights;

pub use emissive_lights::emissive_lights;
pub use point_light::{ball_falloff, ball_radius, inverse_square, PointLight};
pub use power_sampler::PowerSampler;
pub use scattered_lights::{scattered_intensity, scattered_lights, scattered_vertex_lights};
