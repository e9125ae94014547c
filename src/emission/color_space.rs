//! [`ColorSpace`]: the linear RGB working spaces (Rec.709, ACEScg) — their matrices from XYZ,
//! luminance weights and EXR chromaticities — and [`xyz_to_linear`] with its gamut handling.
//! Colour science only: shared by the blackbody table and Cycles' measured colour, it knows
//! neither.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// The linear RGB working space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpace {
    /// Rec.709 / sRGB primaries, D65 white.
    #[default]
    Rec709,
    /// ACEScg (AP1 primaries, D60 white; Bradford adaptation from D65).
    Acescg,
}

impl ColorSpace {
    /// XYZ (D65) → linear RGB matrix.
    pub fn rgb_from_xyz(self) -> Mat3 {
        let rows = match self {
            ColorSpace::Rec709 => [
                [3.240_454_2, -1.537_138_5, -0.498_531_4],
                [-0.969_266, 1.876_010_8, 0.041_556_0],
                [0.055_643_4, -0.204_025_9, 1.057_225_2],
            ],
            ColorSpace::Acescg => [
                [1.641_023_4, -0.324_803_3, -0.236_424_7],
                [-0.663_662_9, 1.615_331_6, 0.016_756_3],
                [0.011_721_9, -0.008_284_4, 0.988_394_9],
            ],
        };
        Mat3::from_cols_array_2d(&rows).transpose()
    }

    /// Luminance weights (the Y row of RGB → XYZ).
    pub fn luminance_weights(self) -> Vec3 {
        match self {
            ColorSpace::Rec709 => Vec3::new(0.2126, 0.7152, 0.0722),
            ColorSpace::Acescg => Vec3::new(0.272_228_7, 0.674_081_8, 0.053_689_5),
        }
    }

    /// The (x, y) chromaticities of the primaries and white (EXR `chromaticities`).
    pub fn chromaticities(self) -> [[f32; 2]; 4] {
        match self {
            ColorSpace::Rec709 => [[0.64, 0.33], [0.30, 0.60], [0.15, 0.06], [0.3127, 0.3290]],
            ColorSpace::Acescg => [[0.713, 0.293], [0.165, 0.830], [0.128, 0.044], [0.32168, 0.33767]],
        }
    }
}

/// XYZ → linear RGB with the documented gamut handling: negative components (saturated reds
/// below ~1900 K fall just outside Rec.709) are clamped to zero and the colour is rescaled to
/// keep its luminance. The result is finite and non-negative.
pub fn xyz_to_linear(xyz: [f64; 3], space: ColorSpace) -> Vec3 {
    let v = Vec3::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32);
    let rgb = space.rgb_from_xyz() * v;
    let clamped = rgb.max(Vec3::ZERO);
    let w = space.luminance_weights();
    let (y, yc) = (w.dot(rgb), w.dot(clamped));
    if yc > 0.0 && y > 0.0 {
        clamped * (y / yc)
    } else {
        Vec3::ZERO
    }
}
