//! [`ShutterCamera`]: the camera at a shutter time. Still, it is the frame's camera; with motion
//! blur and a `camera.file`, it moves between the file's neighbouring frames — position
//! linearly, orientation by quaternion slerp, field of view linearly. The planner finds the
//! cameras (`frame_plan::shutter_camera`).

use glam::{Mat3, Quat};

use crate::render::film::camera::Camera;

/// The cameras of the frames the shutter spans (`first` is the camera of frame `frame + start`).
#[derive(Debug, Clone)]
pub struct ShutterCamera {
    still: Camera,
    /// Cameras at whole frames `start`, `start + 1`, … relative to the frame; empty: still.
    keys: Vec<Camera>,
    start: i64,
}

impl ShutterCamera {
    /// A camera still over the shutter.
    pub fn still(still: Camera) -> Self {
        ShutterCamera { still, keys: Vec::new(), start: 0 }
    }

    /// The camera `still` at the frame, moving through `keys`, the cameras at whole frames
    /// `start`, `start + 1`, … from the frame (one of them the frame's own).
    pub fn moving(still: Camera, keys: Vec<Camera>, start: i64) -> Self {
        ShutterCamera { still, keys, start }
    }

    /// Whether the camera moves during the shutter.
    pub fn moves(&self) -> bool {
        !self.keys.is_empty()
    }

    /// The camera at shutter time `time` (frames from the frame).
    #[inline]
    pub fn at(&self, time: f32) -> Camera {
        if self.keys.is_empty() {
            return self.still;
        }
        let u = time - self.start as f32;
        let i = (u.floor().max(0.0) as usize).min(self.keys.len() - 1);
        let j = (i + 1).min(self.keys.len() - 1);
        between(&self.keys[i], &self.keys[j], (u - i as f32).clamp(0.0, 1.0))
    }
}

/// The camera a fraction `s` of the way from `a` to `b`.
fn between(a: &Camera, b: &Camera, s: f32) -> Camera {
    let q = |c: &Camera| {
        let (r, u, f) = c.basis();
        Quat::from_mat3(&Mat3::from_cols(r, u, -f))
    };
    let (qa, mut qb) = (q(a), q(b));
    if qa.dot(qb) < 0.0 {
        qb = -qb;
    }
    let m = Mat3::from_quat(qa.slerp(qb, s));
    let (ha, hb) = (a.half_extents(), b.half_extents());
    a.with_pose(
        a.origin.lerp(b.origin, s),
        m.x_axis,
        m.y_axis,
        -m.z_axis,
        (ha.0 + (hb.0 - ha.0) * s, ha.1 + (hb.1 - ha.1) * s),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::CameraSettings;
    use glam::Vec3;

    #[test]
    fn halfway_between_two_cameras_is_the_mean_position_and_the_bisecting_turn() {
        let a =
            Camera::new(&CameraSettings { position: [0.0, 0.0, 0.0], look_at: [0.0, 1.0, 0.0], ..Default::default() });
        let b =
            Camera::new(&CameraSettings { position: [2.0, 0.0, 0.0], look_at: [3.0, 0.0, 0.0], ..Default::default() });
        let m = between(&a, &b, 0.5);
        assert!((m.origin - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-6);
        let mid = m.direction(m.width as f32 / 2.0, m.height as f32 / 2.0);
        assert!((mid - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-5, "{mid}");
        let end = between(&a, &b, 1.0).direction(a.width as f32 / 2.0, a.height as f32 / 2.0);
        assert!((end - Vec3::X).length() < 1e-5, "{end}");
    }
}
