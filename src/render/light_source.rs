//! [`LightSource`]: where in-scattered light comes from — the shadowed hierarchy or the exact
//! reference (every level-0 light, exact transmittance). Both hand out the same quantities.

use glam::Vec3;

use crate::medium::henyey_greenstein;
use crate::shadow::{ExactShadowedTwin, ShadowedLighting};

#[derive(Clone, Copy)]
pub enum LightSource<'a> {
    Lgh(&'a ShadowedLighting<'a>),
    Reference(&'a ExactShadowedTwin<'a>),
}

impl LightSource<'_> {
    /// Calls `f(light position, fluence)` for every contributing light: fluence = I·falloff·V
    /// (times the blend weight for the hierarchy), per RGB channel.
    #[inline]
    fn for_each(&self, x: Vec3, mut f: impl FnMut(Vec3, Vec3)) {
        match self {
            LightSource::Lgh(sl) => {
                sl.query(x, |v, t| f(v.light.position, v.light.intensity * (v.weight * v.falloff * t)))
            }
            LightSource::Reference(twin) => twin.query(x, |l, falloff, t| f(l.position, l.intensity * (falloff * t))),
        }
    }

    /// In-scattered radiance per unit σs toward `wo` (unit, pointing back to the viewer):
    /// Σ fluence · p(cos θ), θ between the light's travel direction and `wo`.
    #[inline]
    pub fn in_scattered(&self, x: Vec3, wo: Vec3, g: f32) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.for_each(x, |p, fl| {
            let d = x - p;
            let len = d.length();
            let cos = if len > 0.0 { d.dot(wo) / len } else { 0.0 };
            sum += fl * henyey_greenstein(cos, g);
        });
        sum
    }

    /// Fluence Σ F_j and its first directional moment Σ F_j ω_j (ω_j: light travel direction),
    /// per RGB channel — what the illumination cache stores.
    #[inline]
    pub fn fluence_moments(&self, x: Vec3) -> (Vec3, [Vec3; 3]) {
        let mut f0 = Vec3::ZERO;
        let mut f1 = [Vec3::ZERO; 3];
        self.for_each(x, |p, fl| {
            f0 += fl;
            let d = x - p;
            let len = d.length();
            if len > 0.0 {
                let w = d / len;
                for k in 0..3 {
                    f1[k] += fl * w[k];
                }
            }
        });
        (f0, f1)
    }
}
