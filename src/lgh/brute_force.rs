//! [`BruteForce`]: the twin of the hierarchy query — every level-0 light, with the same
//! near-field rule (lgh.md §1).

use glam::Vec3;

use crate::lights::{ball_falloff, ball_radius, PointLight};

#[derive(Debug, Clone, Copy)]
pub struct BruteForce<'a> {
    lights: &'a [PointLight],
    radius: f32,
}

impl<'a> BruteForce<'a> {
    /// `h0` is the voxel size the lights came from (the near-field ball radius is 0.62·h0).
    pub fn new(lights: &'a [PointLight], h0: f32) -> Self {
        BruteForce { lights, radius: ball_radius(h0) }
    }

    /// Hands every light with its fall-off and distance to `f`.
    #[inline]
    pub fn query(&self, x: Vec3, mut f: impl FnMut(&PointLight, f32, f32)) {
        for l in self.lights {
            let d = (l.position - x).length();
            f(l, ball_falloff(d, self.radius), d);
        }
    }

    /// Unshadowed illumination at `x`: Σ_j I_j · φ(|x − p_j|).
    pub fn illumination(&self, x: Vec3) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.query(x, |l, falloff, _| sum += l.intensity * falloff);
        sum
    }
}
