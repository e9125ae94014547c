//! [`CyclesColour`]: Blender Cycles' blackbody colour, looked up in the table measured from
//! Blender 3.4's renders (`cycles_blackbody_table.rs`): linear interpolation in log T between
//! 1024 temperatures from 800 K to 12 000 K, and Cycles' constant colours outside that range.

use glam::{Mat3, Vec3};

use super::color_space::ColorSpace;
use super::cycles_blackbody_table::{CYCLES_ABOVE, CYCLES_BELOW, CYCLES_COLOUR, CYCLES_T_HIGH, CYCLES_T_LOW};

/// Cycles' blackbody colour (unit luminance in Rec.709 to within 4e-4, as Cycles gives it; some
/// channels are negative below ~1900 K, as in Cycles) in a working colour space.
#[derive(Debug, Clone)]
pub struct CyclesColour {
    /// Rec.709 → working space.
    to_space: Mat3,
}

impl CyclesColour {
    pub fn new(space: ColorSpace) -> Self {
        let xyz_from_rec709 = ColorSpace::Rec709.rgb_from_xyz().inverse();
        let to_space = match space {
            ColorSpace::Rec709 => Mat3::IDENTITY,
            other => other.rgb_from_xyz() * xyz_from_rec709,
        };
        CyclesColour { to_space }
    }

    /// The colour at `kelvin` (finite for any finite input; NaN is treated as below the range).
    #[inline]
    pub fn colour(&self, kelvin: f32) -> Vec3 {
        self.to_space * rec709(kelvin)
    }
}

/// The measured Rec.709 colour at `kelvin`.
fn rec709(kelvin: f32) -> Vec3 {
    if !(kelvin >= CYCLES_T_LOW) {
        return Vec3::from(CYCLES_BELOW);
    }
    if kelvin > CYCLES_T_HIGH {
        return Vec3::from(CYCLES_ABOVE);
    }
    let last = (CYCLES_COLOUR.len() - 1) as f32;
    let u = ((kelvin / CYCLES_T_LOW).ln() / (CYCLES_T_HIGH / CYCLES_T_LOW).ln() * last).clamp(0.0, last);
    let i = (u as usize).min(CYCLES_COLOUR.len() - 2);
    let f = u - i as f32;
    Vec3::from(CYCLES_COLOUR[i]).lerp(Vec3::from(CYCLES_COLOUR[i + 1]), f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ends_meet_the_constants_and_luminance_is_one() {
        let c = CyclesColour::new(ColorSpace::Rec709);
        let w = ColorSpace::Rec709.luminance_weights();
        for t in [800.0, 1000.0, 1500.0, 3000.0, 6500.0, 11999.0, 12000.0] {
            assert!((w.dot(c.colour(t)) - 1.0).abs() < 1e-3, "{t}: {}", c.colour(t));
        }
        // Cycles' own clamps: the colour at the ends of the fit is (nearly) the held constant.
        assert!((c.colour(12000.0) - c.colour(20000.0)).length() < 1e-3);
        assert!((c.colour(800.0) - c.colour(700.0)).length() < 1e-2);
        assert_eq!(c.colour(f32::NAN), c.colour(100.0));
        // Red-heavy and blue-negative when cool, blue-heavy when hot.
        assert!(c.colour(1000.0).z < 0.0 && c.colour(1000.0).x > 4.0);
        assert!(c.colour(10000.0).z > c.colour(10000.0).x);
        let a = CyclesColour::new(ColorSpace::Acescg);
        let wa = ColorSpace::Acescg.luminance_weights();
        assert!((wa.dot(a.colour(3000.0)) - 1.0).abs() < 2e-3, "{}", a.colour(3000.0));
    }
}
