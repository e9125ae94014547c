//! [`ManyLight`]: many-light Monte Carlo, the stochastic method a user would otherwise pick for
//! single scattering (`render.method = "manylight"`). Same physics as the `reference` method —
//! every emissive voxel a light with the near-field rule of lgh.md §1, exact ray-marched
//! shadows through the unfiltered density ([`ExactShadowedTwin`]), Henyey–Greenstein phase —
//! but per camera sample ONE light through ONE shadow ray instead of all of them.
//!
//! A camera sample marches the ray exactly as the [`Integrator`] does (same jitter, so the
//! emission, alpha and Z are those of the other methods, bit for bit, and noise-free up to the
//! pixel jitter). The march's single-scattering sum Σ_k T_k·w_k·σs_k·Ls(x_k) (the `reference`
//! method's, with placement `sample`) is estimated without bias by:
//! - one march sample k, chosen with probability p_k = T_k·w_k·σt_k / W (W = Σ of those
//!   weights; weighted reservoir sampling during the march, one uniform per non-empty sample),
//! - one light j, chosen with probability P_j/ΣP in proportion to its power
//!   ([`PowerSampler`], built once per frame),
//! - the estimate W · albedo · I_j·φ(|x_k − p_j|)·T(p_j → x_k)·p_HG(cos θ) / (P_j/ΣP).
//!
//! Writes no image and knows nothing of tiles or threads: the pipeline seeds the generator per
//! pixel and sample.

use glam::Vec3;

use crate::lights::PowerSampler;
use crate::medium::henyey_greenstein_from;
use crate::render::march::integrator::{Integrator, RaySample};
use crate::sampling::PixelRng;
use crate::shadow::ExactShadowedTwin;

pub struct ManyLight<'a> {
    /// The camera march, with `Lighting::None` (emission and absorption only).
    integrator: Integrator<'a>,
    twin: ExactShadowedTwin<'a>,
    sampler: PowerSampler,
}

impl<'a> ManyLight<'a> {
    /// `integrator` marches the camera rays (its own lighting is not used for scattering; give
    /// it `Lighting::None`); the twin's lights are sampled by power.
    pub fn new(integrator: Integrator<'a>, twin: ExactShadowedTwin<'a>) -> Self {
        let sampler = PowerSampler::new(twin.lights());
        ManyLight { integrator, twin, sampler }
    }

    /// One camera sample from `o` along unit `d` with march offset `jitter` (in [0, 1), as for
    /// the ray marcher) at shutter time `time`; `rng` picks the scattering point and the light
    /// (a point where the march read the medium: with motion blur, the frame's lights and
    /// shadows light the medium where it was at the frame).
    pub fn trace(&self, o: Vec3, d: Vec3, jitter: f32, time: f32, rng: &mut PixelRng) -> RaySample {
        let mut total = 0.0f32;
        let mut chosen = None;
        let mut out = self.integrator.trace_visiting(o, d, jitter, time, |s| {
            let w = s.transmittance * s.weight * s.sigma_t;
            if w > 0.0 {
                total += w;
                if rng.next_f32() * total < w {
                    chosen = Some(s.x);
                }
            }
        });
        let Some(x) = chosen else { return out };
        if self.sampler.is_empty() {
            return out;
        }
        let light = &self.twin.lights()[self.sampler.sample(rng.next_u64())];
        let (falloff, t) = self.twin.falloff_and_transmittance(light, x);
        if !(falloff * t > 0.0) {
            return out;
        }
        let medium = &self.integrator.medium;
        let phase = henyey_greenstein_from(light.position, x, -d, medium.settings.g);
        let pdf = self.sampler.pdf(light) as f32;
        out.scattering = medium.albedo() * light.intensity * (total * falloff * t * phase / pdf);
        out.radiance += out.scattering;
        out
    }
}
