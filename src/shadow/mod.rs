//! Volumetric shadows (`../shared/design/lgh.md` §4): the pre-filtered densities ρ_ℓ (Eq. 5–7,
//! [`FilteredDensity`]), the cone march through them for fine levels, per-light cube shadow
//! maps for coarse levels ([`CubeShadowMap`]), the shadowed hierarchy query
//! ([`ShadowedLighting`]) and its exact twin ([`ExactShadowedTwin`]). Consumes the hierarchy
//! and the medium; knows nothing of cameras or images.

mod cell_escape;
mod cone_march;
mod cube_shadow_map;
mod escape_transmittance;
mod exact_twin;
mod filtered_density;
mod shadowed_lighting;

pub use cell_escape::self_absorption;
pub use cone_march::{cone_optical_depth, cone_width};
pub use cube_shadow_map::CubeShadowMap;
pub use escape_transmittance::{escape_transmittance, footprint_escape, sphere_directions};
pub use exact_twin::ExactShadowedTwin;
pub use filtered_density::{eq6_weights, reduce_by_two, FilterLevelStats, FilterResolution, FilteredDensity};
pub use shadowed_lighting::{ShadowLevelStats, ShadowSettings, ShadowedLighting};
