//! The participating medium of a frame (`../shared/design/lgh.md` §0): extinction, scattering
//! and phase from the density grid and the optics settings ([`Medium`]), and the exact
//! ray-marched transmittance every shadow approximation is measured against. Knows nothing of
//! lights.

#[allow(clippy::module_inception)] // one concept per file, named after its type
mod medium;
mod phase;

pub use medium::{Medium, MediumSettings};
pub use phase::{direction_about, henyey_greenstein, henyey_greenstein_from, sample_henyey_greenstein};
