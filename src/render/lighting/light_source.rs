//! [`LightSource`]: where in-scattered light comes from — the shadowed hierarchy or the exact
//! reference (every level-0 light, exact transmittance). Both hand out the same quantities.

use std::ops::RangeInclusive;

use glam::Vec3;

use crate::grid::{DenseBrick, SparseGrid};
use crate::lgh::{blend, MAX_TOP_LEVEL};
use crate::medium::{henyey_greenstein_from, Medium};
use crate::shadow::{ExactShadowedTwin, ShadowedLighting};

/// How the hierarchy is queried at a surface point (`lighting.surface_alpha`,
/// `lighting.surface_near_shadow`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceQuery {
    pub alpha: f32,
    pub near_cells: f32,
}

#[derive(Clone, Copy)]
pub enum LightSource<'a> {
    Lgh(&'a ShadowedLighting<'a>),
    Reference(&'a ExactShadowedTwin<'a>),
}

impl LightSource<'_> {
    /// The filtered grids whose dense copies serve the shadow marches of `level`'s lights
    /// (none for the reference or mapped levels).
    pub fn marched_grids(&self, level: usize) -> Vec<Option<&SparseGrid>> {
        match self {
            LightSource::Lgh(sl) => sl.marched_grids(level),
            LightSource::Reference(_) => Vec::new(),
        }
    }

    /// Reach of `level`'s lights from a receiver (2·r_ℓ below the top; ∞ for the reference).
    pub fn reach(&self, level: usize) -> f32 {
        match self {
            LightSource::Lgh(sl) => {
                let h = sl.hierarchy();
                let top = h.top_level();
                let l = level.min(top);
                let r = sl.params().alpha * h.levels()[l].spacing();
                blend::support(l, sl.params().l_min.min(top), top, r).1
            }
            LightSource::Reference(_) => f32::INFINITY,
        }
    }

    /// Calls `f(light position, fluence)` for every contributing light: fluence = I·falloff·V
    /// (times the blend weight for the hierarchy), per RGB channel.
    ///
    /// `levels` restricts the hierarchy to some of its levels; the reference has none and
    /// hands out every light for any range that contains level 0.
    #[inline]
    fn for_each(
        &self,
        x: Vec3,
        levels: RangeInclusive<usize>,
        bricks: &[Option<DenseBrick>],
        mut f: impl FnMut(Vec3, Vec3),
    ) {
        match self {
            LightSource::Lgh(sl) => sl.query_levels(x, levels, bricks, |v, t| {
                f(v.light.position, v.light.intensity * (v.weight * v.falloff * t))
            }),
            LightSource::Reference(_) if *levels.start() > 0 => {}
            LightSource::Reference(twin) => twin.query(x, |l, falloff, t| f(l.position, l.intensity * (falloff * t))),
        }
    }

    /// Irradiance on a surface at `x` facing `n` (unit), shadowed and unshadowed:
    /// Σ fluence_j · max(0, n·ω_j) with ω_j the direction toward light j (the fluence is
    /// I·falloff, 1/d² beyond the light's ball), with and without the transmittance to it.
    /// Lights behind the surface add nothing.
    /// With the hierarchy, each light's shadow ends in an exact march over the last
    /// `q.near_cells` of its level's spacing through `medium`, and the levels blend with
    /// `q.alpha` ([`ShadowedLighting::query_near`]).
    #[inline]
    pub fn surface_irradiance(&self, x: Vec3, n: Vec3, medium: &Medium<'_>, q: SurfaceQuery) -> (Vec3, Vec3) {
        let (mut shadowed, mut unshadowed) = (Vec3::ZERO, Vec3::ZERO);
        let mut add = |p: Vec3, fluence: Vec3, t: f32| {
            let d = p - x;
            let len = d.length();
            let cos = if len > 0.0 { n.dot(d) / len } else { 0.0 };
            if cos > 0.0 {
                unshadowed += fluence * cos;
                shadowed += fluence * (cos * t);
            }
        };
        match self {
            LightSource::Lgh(sl) => sl.query_near(x, medium, q.near_cells, q.alpha, |v, t| {
                add(v.light.position, v.light.intensity * (v.weight * v.falloff), t)
            }),
            LightSource::Reference(twin) => {
                twin.query_facing(x, n, |l, falloff, t| add(l.position, l.intensity * falloff, t))
            }
        }
        (shadowed, unshadowed)
    }

    /// In-scattered radiance per unit σs toward `wo` (unit, pointing back to the viewer):
    /// Σ fluence · p(cos θ), θ between the light's travel direction and `wo`.
    #[inline]
    pub fn in_scattered(&self, x: Vec3, wo: Vec3, g: f32) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.for_each(x, 0..=MAX_TOP_LEVEL, &[], |p, fl| sum += fl * henyey_greenstein_from(p, x, wo, g));
        sum
    }

    /// Fluence Σ F_j and its first directional moment Σ F_j ω_j (ω_j: light travel direction),
    /// per RGB channel — what the illumination cache stores.
    #[inline]
    pub fn fluence_moments(&self, x: Vec3) -> (Vec3, [Vec3; 3]) {
        self.fluence_moments_in(x, 0..=MAX_TOP_LEVEL, &[])
    }

    /// [`fluence_moments`](Self::fluence_moments) of the hierarchy levels in `levels` only, the
    /// shadow marches reading filtered level ℓ from `bricks[ℓ]` (dense copies around `x`).
    #[inline]
    pub fn fluence_moments_in(
        &self,
        x: Vec3,
        levels: RangeInclusive<usize>,
        bricks: &[Option<DenseBrick>],
    ) -> (Vec3, [Vec3; 3]) {
        let mut f0 = Vec3::ZERO;
        let mut f1 = [Vec3::ZERO; 3];
        self.for_each(x, levels, bricks, |p, fl| {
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

    /// The far field of the levels in `levels` at a lattice point `q`, split by where the
    /// light comes from into the six axis directions (±x, ±y, ±z; a light seen in unit
    /// direction u counts with weight u_axis² toward the bin of its sign, Σ = 1). Each light's
    /// shadow stops `near` short of `q` (the transmittance is taken at the point `near` from
    /// `q` toward the light): the receiver's own last stretch is applied per voxel by the
    /// cache, through the unfiltered density, where it varies. Per bin: fluence and its first
    /// moment, as [`fluence_moments`](Self::fluence_moments), and the bin's direction toward
    /// its lights weighted by their fluence (summed over channels; not normalised); a light at
    /// `q` itself counts ⅙ in every bin and toward none.
    pub fn far_field_binned(
        &self,
        q: Vec3,
        levels: RangeInclusive<usize>,
        near: f32,
        bricks: &[Option<DenseBrick>],
    ) -> [(Vec3, [Vec3; 3], Vec3); 6] {
        let mut bins = [(Vec3::ZERO, [Vec3::ZERO; 3], Vec3::ZERO); 6];
        let LightSource::Lgh(sl) = self else {
            return bins;
        };
        sl.hierarchy().query_levels(sl.params(), q, levels, |v| {
            let to_light = v.light.position - q;
            let d = v.distance;
            if !(d > 0.0) {
                // A light at the lattice point itself (a vertex light, a lone voxel's light)
                // comes from no direction: its fluence goes to the six bins equally.
                let (falloff, t) = sl.falloff_and_transmittance(&v, q, bricks);
                let fl = v.light.intensity * (v.weight * falloff * t);
                for bin in bins.iter_mut() {
                    bin.0 += fl / 6.0;
                }
                return;
            }
            let u = to_light / d;
            let y = if d > near { q + u * near } else { q };
            let (falloff, t) = sl.falloff_and_transmittance(&v, y, bricks);
            let fl = v.light.intensity * (v.weight * falloff * t);
            let w = -u; // travel direction of the light at q
            for axis in 0..3 {
                let share = u[axis] * u[axis];
                if share > 0.0 {
                    let bin = &mut bins[2 * axis + (u[axis] < 0.0) as usize];
                    let f = fl * share;
                    bin.0 += f;
                    for k in 0..3 {
                        bin.1[k] += f * w[k];
                    }
                    bin.2 += u * (f.x + f.y + f.z);
                }
            }
        });
        bins
    }
}
