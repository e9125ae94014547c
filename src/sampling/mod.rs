//! Random numbers that make images deterministic: [`PixelRng`], a generator seeded per pixel
//! and sample, shared by the film, the Monte Carlo integrators and the tests of the layers
//! below them. Knows nothing of what it samples.

mod pixel_rng;

pub use pixel_rng::PixelRng;
