//! [`Surface`]: a plane the camera sees behind and under the volume — a ground or a wall that
//! catches the fire's light (`[[surface]]` in the scene file, `scene::SurfaceSettings`). A
//! Lambertian reflector lit by the fire alone (no sky, no bounce back into the smoke); it does
//! not cast shadows onto the smoke. Owns the geometry (intersection, bounds); its lighting is
//! `surface_lighting.rs`'s.

use super::SurfaceSettings;
use glam::Vec3;

/// A plane, render-ready.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub origin: Vec3,
    /// Unit normal.
    pub normal: Vec3,
    pub albedo: Vec3,
    /// Half edge lengths along u and v (`None`: unbounded).
    half_size: Option<[f32; 2]>,
    u: Vec3,
    v: Vec3,
}

/// A camera ray's hit of a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Which surface (its index in the scene's list).
    pub index: usize,
    /// Distance along the (unit) ray.
    pub t: f32,
    pub point: Vec3,
}

impl Surface {
    pub fn new(s: &SurfaceSettings) -> Self {
        let normal = Vec3::from(s.normal).normalize();
        let (u, v) = Self::axes(normal);
        Surface {
            origin: Vec3::from(s.position),
            normal,
            albedo: Vec3::from(s.albedo),
            half_size: s.size.map(|[a, b]| [0.5 * a, 0.5 * b]),
            u,
            v,
        }
    }

    /// The plane's in-plane axes for `size`: u = the world axis least aligned with the normal,
    /// made perpendicular to it (X for a ground facing +Z), v = n × u (Y for that ground).
    pub fn axes(normal: Vec3) -> (Vec3, Vec3) {
        let a = normal.abs();
        let pick = if a.x <= a.y && a.x <= a.z {
            Vec3::X
        } else if a.y <= a.z {
            Vec3::Y
        } else {
            Vec3::Z
        };
        let u = (pick - normal * normal.dot(pick)).normalize();
        (u, normal.cross(u))
    }

    /// Where the ray `o + t·d` (t > 0) meets the plane within its bounds, from either side.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3) -> Option<f32> {
        let denom = self.normal.dot(d);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = self.normal.dot(self.origin - o) / denom;
        if !(t > 0.0) {
            return None;
        }
        if let Some([hu, hv]) = self.half_size {
            let q = o + d * t - self.origin;
            if q.dot(self.u).abs() > hu || q.dot(self.v).abs() > hv {
                return None;
            }
        }
        Some(t)
    }

    /// Radiance a Lambertian surface of this albedo reflects under irradiance `e`: ρ/π · E.
    #[inline]
    pub fn reflected(&self, e: Vec3) -> Vec3 {
        lambertian_radiance(self.albedo, e)
    }
}

/// Radiance reflected by a Lambertian surface of albedo ρ under irradiance E: L = ρ·E/π.
#[inline]
pub fn lambertian_radiance(albedo: Vec3, e: Vec3) -> Vec3 {
    albedo * e / std::f32::consts::PI
}

/// The nearest hit of the ray among `surfaces`.
#[inline]
pub fn nearest_hit(surfaces: &[Surface], o: Vec3, d: Vec3) -> Option<SurfaceHit> {
    let mut best: Option<SurfaceHit> = None;
    for (index, s) in surfaces.iter().enumerate() {
        if let Some(t) = s.intersect(o, d) {
            if best.is_none_or(|b| t < b.t) {
                best = Some(SurfaceHit { index, t, point: o + d * t });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ground(size: Option<[f32; 2]>) -> Surface {
        Surface::new(&SurfaceSettings { position: [0.0, 0.0, 1.0], normal: [0.0, 0.0, 2.0], albedo: [0.5; 3], size })
    }

    #[test]
    fn rays_meet_the_plane_within_its_bounds() {
        let g = ground(None);
        assert_eq!(g.normal, Vec3::Z);
        let t = g.intersect(Vec3::new(3.0, 4.0, 5.0), Vec3::new(0.0, 0.6, -0.8)).unwrap();
        assert!((t - 5.0).abs() < 1e-5, "{t}");
        assert_eq!(g.intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::Z), None, "behind the ray");
        assert_eq!(g.intersect(Vec3::new(0.0, 0.0, 5.0), Vec3::X), None, "parallel");
        let b = ground(Some([2.0, 4.0]));
        assert_eq!(Surface::axes(Vec3::Z), (Vec3::X, Vec3::Y));
        assert!(b.intersect(Vec3::new(0.9, 1.9, 3.0), -Vec3::Z).is_some());
        assert!(b.intersect(Vec3::new(1.1, 0.0, 3.0), -Vec3::Z).is_none(), "beyond u's half edge 1");
        assert!(b.intersect(Vec3::new(0.0, 2.1, 3.0), -Vec3::Z).is_none(), "beyond v's half edge 2");
        let two =
            [g, Surface::new(&SurfaceSettings { position: [0.0, 0.0, 2.0], ..SurfaceSettings::default_for_test() })];
        let hit = nearest_hit(&two, Vec3::new(0.0, 0.0, 5.0), -Vec3::Z).unwrap();
        assert_eq!((hit.index, hit.t), (1, 3.0));
    }

    #[test]
    fn a_lambertian_surface_reflects_albedo_over_pi() {
        // Under irradiance E a Lambertian surface of albedo ρ has radiance ρE/π, whose
        // exitance π·L is ρE: energy conserved.
        let l = lambertian_radiance(Vec3::splat(0.5), Vec3::new(2.0, 4.0, 6.0));
        assert!((l * std::f32::consts::PI - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6);
    }

    #[test]
    fn bad_settings_name_their_field() {
        let s = SurfaceSettings::default_for_test();
        assert_eq!(s.validate(), Ok(()));
        assert_eq!(SurfaceSettings { normal: [0.0; 3], ..s }.validate().unwrap_err().0, "normal");
        assert_eq!(SurfaceSettings { normal: [f32::NAN, 0.0, 1.0], ..s }.validate().unwrap_err().0, "normal");
        assert_eq!(SurfaceSettings { albedo: [1.5, 0.0, 0.0], ..s }.validate().unwrap_err().0, "albedo");
        assert_eq!(SurfaceSettings { size: Some([0.0, 1.0]), ..s }.validate().unwrap_err().0, "size");
        assert_eq!(SurfaceSettings { position: [f32::INFINITY, 0.0, 0.0], ..s }.validate().unwrap_err().0, "position");
    }

    impl SurfaceSettings {
        fn default_for_test() -> Self {
            SurfaceSettings { position: [0.0; 3], normal: [0.0, 0.0, 1.0], albedo: [0.5; 3], size: None }
        }
    }
}
