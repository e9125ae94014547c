//! [`Camera`]: a pinhole camera from the scene's camera settings.

use glam::{Mat4, Vec3, Vec4};

use crate::scene::CameraSettings;

/// The near and far distances `world_to_ndc` maps to z = 0 and 1 (world units).
pub const NDC_NEAR: f32 = 1e-3;
pub const NDC_FAR: f32 = 1e6;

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

    /// [`project`](Self::project) with the depth of `p` clamped at `near` (world units): a point
    /// nearer the camera plane than `near`, or behind it, projects as if it were at `near` with
    /// its offset across the view kept, so the result is finite. The flag says it was clamped.
    pub fn project_clamped(&self, p: Vec3, near: f32) -> ((f32, f32), bool) {
        let d = p - self.origin;
        let z = d.dot(self.forward);
        let clamped = !(z >= near);
        let z = if clamped { near } else { z };
        let u = d.dot(self.right) / (z * self.half_w);
        let v = d.dot(self.up) / (z * self.half_h);
        (((u + 1.0) * 0.5 * self.width as f32, (1.0 - v) * 0.5 * self.height as f32), clamped)
    }

    /// OpenEXR's `worldToCamera` (column vectors; written transposed, Imath's row-vector
    /// convention): OpenEXR's (and RenderMan's) camera space, left-handed, with the camera at
    /// the origin, +X right and +Y up in the image and +Z the viewing direction.
    pub fn world_to_camera(&self) -> Mat4 {
        let (r, u, f, o) = (self.right, self.up, self.forward, self.origin);
        Mat4::from_cols(
            Vec4::new(r.x, u.x, f.x, 0.0),
            Vec4::new(r.y, u.y, f.y, 0.0),
            Vec4::new(r.z, u.z, f.z, 0.0),
            Vec4::new(-r.dot(o), -u.dot(o), -f.dot(o), 1.0),
        )
    }

    /// OpenEXR's `worldToNDC` (column vectors): after the division by w, x and y are the
    /// image position with (0, 0) the display window's top-left corner and (1, 1) its
    /// bottom-right (y down, as OpenEXR and RenderMan define NDC); z runs from 0 at
    /// [`NDC_NEAR`] to 1 at [`NDC_FAR`] in front of the camera.
    pub fn world_to_ndc(&self) -> Mat4 {
        let (n, f) = (NDC_NEAR, NDC_FAR);
        let (sx, sy) = (0.5 / self.half_w, 0.5 / self.half_h);
        let projection = Mat4::from_cols(
            Vec4::new(sx, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -sy, 0.0, 0.0),
            Vec4::new(0.5, 0.5, f / (f - n), 1.0),
            Vec4::new(0.0, 0.0, -f * n / (f - n), 0.0),
        );
        projection * self.world_to_camera()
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
    fn the_exr_matrices_project_as_the_camera_does() {
        let s = CameraSettings {
            position: [1.0, -3.0, 2.0],
            look_at: [2.0, 2.0, 1.0],
            resolution: [320, 240],
            ..CameraSettings::default()
        };
        let c = Camera::new(&s);
        let p = Vec3::new(2.5, 1.0, 1.4);
        let cam = c.world_to_camera().project_point3(p);
        assert!(cam.z > 0.0, "in front of the camera: +Z (OpenEXR's left-handed camera space)");
        assert!((cam.length() - (p - c.origin).length()).abs() < 1e-4, "a rigid motion");
        // NDC: (0, 0) top-left, (1, 1) bottom-right of the display window.
        let ndc = c.world_to_ndc().project_point3(p);
        let (px, py) = c.project(p).unwrap();
        assert!((ndc.x * 320.0 - px).abs() < 1e-2, "{} vs pixel {px}", ndc.x);
        assert!((ndc.y * 240.0 - py).abs() < 1e-2, "{} vs pixel {py}", ndc.y);
        assert!(ndc.z > 0.0 && ndc.z < 1.0);
    }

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
