//! [`KelvinMapping`]: which grid gives the temperature and how its values become Kelvin.

use serde::{Deserialize, Serialize};

use crate::error::shown;
use crate::volume::GridRole;

/// Grid value → Kelvin. Values that map to no emission give `None`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum KelvinMapping {
    /// `kelvin = value · scale + offset` on the chosen grid (`temperature` or `flame`).
    Linear {
        /// Grid role read: `temperature` (default) or `flame`.
        #[serde(default = "default_linear_grid")]
        grid: GridRoleName,
        /// Kelvin per grid unit (default 1).
        #[serde(default = "one")]
        scale: f32,
        /// Kelvin added (default 0).
        #[serde(default)]
        offset: f32,
    },
    /// Blender's fluid preset: T = 1000 K · (ignition + (max − ignition) · flame) where
    /// flame > `threshold`, else no emission (defaults 1.5, 3.0, 0.01: Blender's).
    BlenderFlame {
        #[serde(default = "ignition")]
        ignition: f32,
        #[serde(default = "max_temp")]
        max: f32,
        #[serde(default = "threshold")]
        threshold: f32,
    },
}

/// The grid a linear mapping reads, as it is written in scene files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GridRoleName {
    Temperature,
    Flame,
}

fn default_linear_grid() -> GridRoleName {
    GridRoleName::Temperature
}
fn one() -> f32 {
    1.0
}
fn ignition() -> f32 {
    1.5
}
fn max_temp() -> f32 {
    3.0
}
fn threshold() -> f32 {
    0.01
}

impl Default for KelvinMapping {
    fn default() -> Self {
        KelvinMapping::BlenderFlame { ignition: ignition(), max: max_temp(), threshold: threshold() }
    }
}

impl KelvinMapping {
    /// The grid whose values are mapped.
    pub fn source(&self) -> GridRole {
        match self {
            KelvinMapping::Linear { grid: GridRoleName::Temperature, .. } => GridRole::Temperature,
            KelvinMapping::Linear { grid: GridRoleName::Flame, .. } | KelvinMapping::BlenderFlame { .. } => {
                GridRole::Flame
            }
        }
    }

    /// Checks the parameters: `Err((field, why))` names the field of the `kelvin` table.
    /// Linear: `scale` finite and ≥ 0 (0: the constant temperature `offset`), `offset` finite. Blender flame: all finite,
    /// `max` > `ignition` ≥ 0, `threshold` ≥ 0.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        match *self {
            KelvinMapping::Linear { scale, offset, .. } => {
                if !(scale.is_finite() && scale >= 0.0) {
                    return Err(("scale", format!("{} must be finite and ≥ 0 (K per grid unit)", shown(scale))));
                }
                if !offset.is_finite() {
                    return Err(("offset", format!("{} must be finite (K)", shown(offset))));
                }
            }
            KelvinMapping::BlenderFlame { ignition, max, threshold } => {
                if !(ignition.is_finite() && ignition >= 0.0) {
                    return Err(("ignition", format!("{} must be finite and ≥ 0", shown(ignition))));
                }
                if !(max.is_finite() && max > ignition) {
                    return Err(("max", format!("{} must be finite and > ignition ({ignition})", shown(max))));
                }
                if !(threshold.is_finite() && threshold >= 0.0) {
                    return Err(("threshold", format!("{} must be finite and ≥ 0", shown(threshold))));
                }
            }
        }
        Ok(())
    }

    /// Kelvin for a grid value, or `None` where nothing is emitted.
    #[inline]
    pub fn kelvin(&self, value: f32) -> Option<f32> {
        match *self {
            KelvinMapping::Linear { scale, offset, .. } => Some(value * scale + offset),
            KelvinMapping::BlenderFlame { ignition, max, threshold } => {
                (value > threshold).then_some(1000.0 * (ignition + (max - ignition) * value))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blender_preset_and_linear() {
        // ../shared/data/README.md: T = 1000 K · (1.5 + 1.5 · flame) where flame > 0.01.
        let b = KelvinMapping::default();
        assert_eq!(b.kelvin(0.005), None);
        assert_eq!(b.kelvin(0.0), None);
        assert!((b.kelvin(1.0).unwrap() - 3000.0).abs() < 1e-3);
        assert!((b.kelvin(0.5).unwrap() - 2250.0).abs() < 1e-3);
        assert_eq!(b.source(), GridRole::Flame);
        let l = KelvinMapping::Linear { grid: GridRoleName::Temperature, scale: 500.0, offset: 300.0 };
        assert_eq!(l.kelvin(2.0), Some(1300.0));
        assert_eq!(l.source(), GridRole::Temperature);
    }

    #[test]
    fn validate_names_the_bad_field() {
        let linear = |scale, offset| KelvinMapping::Linear { grid: GridRoleName::Flame, scale, offset };
        let flame = |ignition, max, threshold| KelvinMapping::BlenderFlame { ignition, max, threshold };
        assert_eq!(KelvinMapping::default().validate(), Ok(()));
        assert_eq!(linear(500.0, -300.0).validate(), Ok(()));
        assert_eq!(linear(0.0, 3000.0).validate(), Ok(()), "a constant temperature");
        assert_eq!(flame(0.0, 0.1, 0.0).validate(), Ok(()));
        let field = |m: KelvinMapping| m.validate().unwrap_err().0;
        for scale in [-1.0, -0.0001, f32::NAN, f32::INFINITY] {
            assert_eq!(field(linear(scale, 0.0)), "scale", "scale {scale}");
        }
        assert_eq!(field(linear(1.0, f32::NAN)), "offset");
        assert_eq!(field(linear(1.0, f32::NEG_INFINITY)), "offset");
        assert_eq!(field(flame(-0.5, 3.0, 0.01)), "ignition");
        assert_eq!(field(flame(f32::NAN, 3.0, 0.01)), "ignition");
        assert_eq!(field(flame(1.5, 1.5, 0.01)), "max");
        assert_eq!(field(flame(1.5, f32::INFINITY, 0.01)), "max");
        assert_eq!(field(flame(1.5, 3.0, -0.1)), "threshold");
        assert_eq!(field(flame(1.5, 3.0, f32::NAN)), "threshold");
        assert!(flame(2.0, 1.0, 0.0).validate().unwrap_err().1.contains("ignition (2)"));
    }
}
