//! [`ExactShadowedTwin`]: the reference for shadowed illumination — every level-0 light with
//! exact ray-marched transmittance and the near-field rule of lgh.md §1.

use glam::Vec3;

use crate::lights::{ball_falloff, ball_radius, PointLight};
use crate::medium::Medium;

#[derive(Debug, Clone, Copy)]
pub struct ExactShadowedTwin<'a> {
    lights: &'a [PointLight],
    medium: &'a Medium<'a>,
    radius: f32,
}

impl<'a> ExactShadowedTwin<'a> {
    pub fn new(lights: &'a [PointLight], medium: &'a Medium<'a>, h0: f32) -> Self {
        ExactShadowedTwin { lights, medium, radius: ball_radius(h0) }
    }

    /// The lights, in the order [`query`](Self::query) hands them out.
    pub fn lights(&self) -> &'a [PointLight] {
        self.lights
    }

    /// One light's fall-off at `x` (the near-field rule) and its exact transmittance to `x`.
    #[inline]
    pub fn falloff_and_transmittance(&self, light: &PointLight, x: Vec3) -> (f32, f32) {
        let d = (light.position - x).length();
        (ball_falloff(d, self.radius), self.medium.transmittance(light.position, x))
    }

    /// Hands every light with its fall-off and exact transmittance to `f`.
    pub fn query(&self, x: Vec3, mut f: impl FnMut(&PointLight, f32, f32)) {
        for l in self.lights {
            let (falloff, t) = self.falloff_and_transmittance(l, x);
            f(l, falloff, t);
        }
    }

    /// Σ_j I_j · φ(|x − p_j|) · T(p_j → x).
    pub fn illumination(&self, x: Vec3) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.query(x, |l, falloff, t| sum += l.intensity * (falloff * t));
        sum
    }
}
