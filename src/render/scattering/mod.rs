//! The scattering wing: multiple scattering reusing the hierarchy (lgh.md §10) — the passes,
//! their energy balance, the diffusion tail and the thick-smoke rules. Reads the illumination
//! cache; knows no camera.

pub(crate) mod diffusion_tail;
pub(crate) mod energy_balance;
pub(crate) mod multiple_scattering;
pub(crate) mod thick_smoke;
