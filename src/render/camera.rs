//! [`Camera`]: a pinhole camera from the scene's camera settings.

use glam::Vec3;

use crate::scene::CameraSettings;

#[derive(Debug, Clone, Copy)]
pub struct Camera {
    pub origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// Half extents of the image plane at distance 1.
    half_w: f32,
    half_h: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    pub fn new(s: &CameraSettings) -> Self {
        let origin = Vec3::from(s.position);
        let forward = (Vec3::from(s.look_at) - origin).normalize();
        let right = forward.cross(Vec3::from(s.up)).normalize();
        let up = right.cross(forward);
        let [width, height] = s.resolution;
        let half_w = (s.horizontal_fov().to_radians() * 0.5).tan();
        // A pixel is pixel_aspect times as wide as it is tall.
        let half_h = half_w * height as f32 / (width as f32 * s.pixel_aspect);
        Camera { origin, forward, right, up, half_w, half_h, width, height }
    }

    /// The camera's right, up and forward axes (unit, orthogonal).
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        (self.right, self.up, self.forward)
    }

    /// Half extents of the image plane at distance 1 (horizontal, vertical).
    pub fn half_extents(&self) -> (f32, f32) {
        (self.half_w, self.half_h)
    }

    /// This camera's image at another pose: origin, axes and half extents.
    pub fn with_pose(&self, origin: Vec3, right: Vec3, up: Vec3, forward: Vec3, half: (f32, f32)) -> Self {
        Camera { origin, forward, right, up, half_w: half.0, half_h: half.1, ..*self }
    }

    /// A pixel's smaller edge per unit distance along the view direction (world units): the
    /// footprint of a pixel at distance d is d times this.
    pub fn pixel_footprint(&self) -> f32 {
        (2.0 * self.half_w / self.width as f32).min(2.0 * self.half_h / self.height as f32)
    }

    /// The image position (pixels, 0,0 = top-left corner) world point `p` projects to, if it is
    /// in front of the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let d = p - self.origin;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let u = d.dot(self.right) / (z * self.half_w);
        let v = d.dot(self.up) / (z * self.half_h);
        Some(((u + 1.0) * 0.5 * self.width as f32, (1.0 - v) * 0.5 * self.height as f32))
    }

    /// The unit direction through image position (px, py) in pixels (0,0 = top-left corner).
    pub fn direction(&self, px: f32, py: f32) -> Vec3 {
        let u = (px / self.width as f32) * 2.0 - 1.0;
        let v = 1.0 - (py / self.height as f32) * 2.0;
        (self.forward + self.right * (u * self.half_w) + self.up * (v * self.half_h)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_the_target_and_fov_spans_the_width() {
        let s = CameraSettings { resolution: [200, 100], fov: Some(90.0), ..Default::default() };
        let c = Camera::new(&s);
        let d = c.direction(100.0, 50.0);
        let expect = (Vec3::from(s.look_at) - Vec3::from(s.position)).normalize();
        assert!((d - expect).length() < 1e-6);
        let left = c.direction(0.0, 50.0);
        assert!((left.angle_between(d).to_degrees() - 45.0).abs() < 1e-3);
        assert!(c.direction(100.0, 0.0).z > d.z, "top of the image is up (+Z)");
        // A point along a pixel's ray projects back to that pixel.
        let (px, py) = c.project(c.origin + c.direction(37.5, 81.25) * 3.0).unwrap();
        assert!((px - 37.5).abs() < 1e-3 && (py - 81.25).abs() < 1e-3, "{px} {py}");
        assert!(c.project(c.origin - d).is_none());
    }
}
