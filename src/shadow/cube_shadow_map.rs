//! [`CubeShadowMap`]: optical depth from one light against direction (a cube map of N×N texels
//! per face) and distance (D samples over the light's range), stored as 16-bit fractions of the
//! map's largest depth.
//!
//! **Decision (measured, see `ShadowSettings::map_narrowing` and `benches/RESULTS.md`)**: the
//! filter width shrinks from h_ℓ at the light to h0 within one h_ℓ, not over the whole ray as
//! the cone march does: a width that varies across a thin dense feature loses part of its
//! optical depth (light leaks), while some filtering at the light stands for the spread of the
//! light's cluster.

use glam::Vec3;

use super::filtered_density::FilteredDensity;

#[derive(Debug, Clone)]
pub struct CubeShadowMap {
    origin: Vec3,
    range: f32,
    res: usize,
    depth: usize,
    /// Optical depth per unit of the stored u16.
    scale: f32,
    data: Vec<u16>,
}

/// The light a [`CubeShadowMap`] is built for: its position, its level's spacing h_ℓ and the
/// range the map covers (world units).
#[derive(Debug, Clone, Copy)]
pub struct MapLight {
    pub origin: Vec3,
    pub h_level: f32,
    pub range: f32,
}

/// How a [`CubeShadowMap`] is marched (`[lighting.shadows]`): texels per face edge, optical-depth
/// samples along each direction, the distance in h_ℓ over which the filter narrows to h0
/// (`map_narrowing`) and the step as a fraction of the filter width.
#[derive(Debug, Clone, Copy)]
pub struct MapSettings {
    pub res: usize,
    pub depth: usize,
    pub narrowing: f32,
    pub step_factor: f32,
}

/// Cube face and face coordinates in [−1, 1] of a direction.
#[inline]
fn face_uv(d: Vec3) -> (usize, f32, f32) {
    let a = d.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    let major = d[axis];
    let face = 2 * axis + (major < 0.0) as usize;
    let m = major.abs().max(1e-30);
    (face, d[(axis + 1) % 3] / m, d[(axis + 2) % 3] / m)
}

#[inline]
fn face_dir(face: usize, u: f32, v: f32) -> Vec3 {
    let axis = face / 2;
    let mut d = Vec3::ZERO;
    d[axis] = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    d[(axis + 1) % 3] = u;
    d[(axis + 2) % 3] = v;
    d.normalize()
}

impl CubeShadowMap {
    /// Marches `6·res²` rays of length `range` from the light's `origin` through ρ(x, δ)
    /// (× `density_scale`), recording optical depth at `depth` equally spaced distances (the
    /// first at 0). The filter width δ(t) = max(h0, h_ℓ·(1 − t/(narrowing·h_ℓ))) shrinks from
    /// h_ℓ at the light to h0 at `narrowing`·h_ℓ (0: unfiltered all along); steps are
    /// `step_factor`·δ.
    pub fn build(fd: &FilteredDensity, density_scale: f32, light: MapLight, settings: MapSettings) -> Self {
        let MapLight { origin, h_level, range } = light;
        let MapSettings { res, depth, narrowing, step_factor } = settings;
        let h0 = fd.h0();
        let width = |t: f32| {
            if narrowing <= 0.0 {
                h0
            } else {
                (h_level * (1.0 - t / (narrowing * h_level))).max(h0)
            }
        };
        let mut taus = vec![0.0f32; 6 * res * res * depth];
        let dr = range / (depth - 1) as f32;
        for face in 0..6 {
            for j in 0..res {
                for i in 0..res {
                    let u = (i as f32 + 0.5) / res as f32 * 2.0 - 1.0;
                    let v = (j as f32 + 0.5) / res as f32 * 2.0 - 1.0;
                    let dir = face_dir(face, u, v);
                    let base = ((face * res + j) * res + i) * depth;
                    let mut tau = 0.0f32;
                    for k in 1..depth {
                        let (t0, t1) = ((k - 1) as f32 * dr, k as f32 * dr);
                        let mut t = t0;
                        while t < t1 {
                            let dt = (step_factor * width(t)).min(t1 - t);
                            let tm = t + 0.5 * dt;
                            let rho = fd.density(origin + dir * tm, width(tm));
                            // Where the density is zero, empty space longer than a step (the
                            // filter only narrows along the ray, so the cell stays empty) is
                            // jumped.
                            if rho == 0.0 {
                                let run = fd.empty_run(origin + dir * t, dir, width(t));
                                if run >= dt {
                                    t += run;
                                    continue;
                                }
                            }
                            tau += rho * dt;
                            t += dt;
                        }
                        taus[base + k] = tau * density_scale;
                    }
                }
            }
        }
        let max = taus.iter().cloned().fold(0.0f32, f32::max);
        let scale = if max > 0.0 { max / 65535.0 } else { 1.0 };
        let data = taus.iter().map(|&t| (t / scale).round().min(65535.0) as u16).collect();
        CubeShadowMap { origin, range, res, depth, scale, data }
    }

    pub fn memory_bytes(&self) -> usize {
        self.data.len() * 2 + std::mem::size_of::<Self>()
    }

    /// Optical depth from the light to `x` (bilinear in direction, linear in distance; held
    /// constant beyond the range).
    #[inline]
    pub fn optical_depth(&self, x: Vec3) -> f32 {
        let v = x - self.origin;
        let dist = v.length();
        if dist <= 0.0 {
            return 0.0;
        }
        let (face, u, w) = face_uv(v);
        let n = self.res as f32;
        let su = ((u + 1.0) * 0.5 * n - 0.5).clamp(0.0, n - 1.0);
        let sv = ((w + 1.0) * 0.5 * n - 0.5).clamp(0.0, n - 1.0);
        let (i0, j0) = (su.floor() as usize, sv.floor() as usize);
        let (i1, j1) = ((i0 + 1).min(self.res - 1), (j0 + 1).min(self.res - 1));
        let (fu, fv) = (su - i0 as f32, sv - j0 as f32);
        let q = (dist / self.range * (self.depth - 1) as f32).min((self.depth - 1) as f32);
        let k0 = (q.floor() as usize).min(self.depth - 2);
        let fk = q - k0 as f32;
        let at = |i: usize, j: usize| {
            let b = ((face * self.res + j) * self.res + i) * self.depth + k0;
            let (a, c) = (self.data[b] as f32, self.data[b + 1] as f32);
            a + (c - a) * fk
        };
        let top = at(i0, j0) + (at(i1, j0) - at(i0, j0)) * fu;
        let bottom = at(i0, j1) + (at(i1, j1) - at(i0, j1)) * fu;
        (top + (bottom - top) * fv) * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_round_trip() {
        for d in [Vec3::X, -Vec3::Y, Vec3::new(0.3, -0.2, 0.9), Vec3::new(-0.7, 0.69, 0.1)] {
            let (f, u, v) = face_uv(d);
            assert!((face_dir(f, u, v) - d.normalize()).length() < 1e-6);
        }
    }
}
