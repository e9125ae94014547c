//! [`MotionBlurSettings`]: the `[motion_blur]` table (shutter length, its position about
//! the frame, the shot's frame rate), read by the advection (`advection.rs`) and by the film's
//! shutter times.

use serde::{Deserialize, Serialize};

/// Where the shutter interval sits about the frame (Cycles' "Position").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShutterPosition {
    /// The interval is centred on the frame (Cycles' "Center on Frame"; default).
    #[default]
    Center,
    /// The shutter opens at the frame.
    Start,
    /// The shutter closes at the frame.
    End,
}

/// `[motion_blur]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionBlurSettings {
    /// Blur the volume (and a `camera.file` camera) over the shutter. Default false, as in the
    /// hosts.
    pub enabled: bool,
    /// Shutter length (frames). Default 0.5 (a 180° shutter).
    pub shutter: f32,
    /// `center` (default), `start` or `end`.
    pub position: ShutterPosition,
    /// Frames per second of the shot: converts velocities per second to per frame. Default 24.
    pub fps: f32,
}

impl Default for MotionBlurSettings {
    fn default() -> Self {
        MotionBlurSettings { enabled: false, shutter: 0.5, position: ShutterPosition::Center, fps: 24.0 }
    }
}

impl MotionBlurSettings {
    /// The shutter interval [open, close] in frames relative to the frame.
    pub fn interval(&self) -> (f32, f32) {
        let s = self.shutter;
        match self.position {
            ShutterPosition::Center => (-0.5 * s, 0.5 * s),
            ShutterPosition::Start => (0.0, s),
            ShutterPosition::End => (-s, 0.0),
        }
    }

    /// Shutter time (frames relative to the frame) of a sample whose shutter coordinate is
    /// `u` in [0, 1): uniform over the interval.
    #[inline]
    pub fn time(&self, u: f32) -> f32 {
        let (open, close) = self.interval();
        open + u * (close - open)
    }

    /// The furthest shutter time from the frame (frames).
    pub fn max_time(&self) -> f32 {
        let (open, close) = self.interval();
        open.abs().max(close.abs())
    }

    /// Whether a render with these settings is blurred at all.
    pub fn blurs(&self) -> bool {
        self.enabled && self.shutter > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shutter_intervals_follow_the_position() {
        let mut s = MotionBlurSettings { enabled: true, shutter: 0.5, ..Default::default() };
        assert_eq!(s.interval(), (-0.25, 0.25));
        assert_eq!(s.time(0.5), 0.0);
        s.position = ShutterPosition::Start;
        assert_eq!((s.time(0.0), s.time(1.0)), (0.0, 0.5));
        s.position = ShutterPosition::End;
        assert_eq!(s.interval(), (-0.5, 0.0));
        assert!(!MotionBlurSettings::default().blurs());
    }
}
