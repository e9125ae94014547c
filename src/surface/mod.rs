//! The planes the fire lights beside its smoke (`[[surface]]`): their settings
//! ([`SurfaceSettings`]) and their geometry ([`Surface`]: intersection, bounds, Lambertian
//! reflection). How they are lit is `render`'s (`render/surface_lighting.rs`).

// `surface.rs` holds `Surface`, one concept per file named after its main type.
#[allow(clippy::module_inception)]
mod surface;
mod surface_settings;

pub use surface::{lambertian_radiance, nearest_hit, Surface, SurfaceHit};
pub use surface_settings::SurfaceSettings;
