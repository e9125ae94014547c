//! The march wing: what a camera ray integrates through the medium — the ray marcher with
//! emission and single scattering, its opaque steps and footprint pyramid, and its brute-force
//! twins (the unbiased path tracer, many-light Monte Carlo). Reads lighting; builds none.

pub(crate) mod footprint_pyramid;
pub(crate) mod integrator;
pub(crate) mod many_light;
pub(crate) mod opaque_steps;
pub(crate) mod path_tracer;
