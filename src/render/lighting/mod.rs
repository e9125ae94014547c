//! The lighting wing: single scattering's light — the light source (hierarchy or exact twin),
//! the lattices the illumination cache is evaluated on (lgh.md §9), the cache itself, the
//! surfaces' irradiance and the baked scatter field. Reads the shadows; knows no camera.

pub(crate) mod illumination_cache;
pub(crate) mod lattice_plan;
pub(crate) mod light_source;
pub(crate) mod scatter_field;
pub(crate) mod surface_lighting;
