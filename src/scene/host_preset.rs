//! [`HostPreset`] (`volume.preset`): the conventions of the simulation tool a cache comes from —
//! which grid names play which role and how the temperature becomes Kelvin. A preset only
//! supplies defaults: `[volume.grids]` names and `volume.emission.kelvin` given in the scene
//! (or by `--set`) win. Sources are cited in the README ("Presets").

use serde::{Deserialize, Serialize};

use crate::emission::KelvinMapping;
use crate::volume::AliasTable;
use crate::volume::VelocityUnit;

/// Voxels a Mantaflow cache's smoke moves per frame per unit of its `velocity` grid: the
/// density-weighted centroid's displacement between frames over its density-weighted mean
/// velocity, 0.075–0.084 over mantaflow64 frames 20–46 and mantaflow128 frames 14–19 (README,
/// "Motion blur"; `tests/it/motion_blur.rs` checks it on the data).
pub const MANTAFLOW_VOXELS_PER_FRAME: f32 = 0.08;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HostPreset {
    /// Blender's Mantaflow gas solver (the default): `density`, `flame` (and `temperature`,
    /// Mantaflow's heat); T = 1000 K · (1.5 + 1.5 · flame) where flame > 0.01.
    #[default]
    BlenderMantaflow,
    /// Houdini Pyro: `density`, `temperature`, `flame` (older Pyro's `heat` and `burn` fields as
    /// the flame); T = 400 K + 1300 K · temperature (Houdini's 0–2 range to 400–3000 K).
    HoudiniPyro,
}

impl HostPreset {
    /// Grid names looked for per role (density, temperature, flame).
    pub fn aliases(self) -> AliasTable {
        match self {
            HostPreset::BlenderMantaflow => {
                [&["density", "smoke"], &["temperature", "heat"], &["flame", "flames", "fire"]]
            }
            HostPreset::HoudiniPyro => [&["density"], &["temperature"], &["flame", "heat", "burn"]],
        }
    }

    /// What the tool's velocity grid holds: Mantaflow's staggered `velocity` moves the smoke
    /// 0.08 voxels per frame per unit (measured on the shared bakes; README, "Motion blur"),
    /// Houdini's `vel` is world units per second.
    pub fn velocity(self) -> (VelocityUnit, f32) {
        match self {
            HostPreset::BlenderMantaflow => (VelocityUnit::VoxelsPerFrame, MANTAFLOW_VOXELS_PER_FRAME),
            HostPreset::HoudiniPyro => (VelocityUnit::Second, 1.0),
        }
    }

    /// Metres per world unit of the tool's scenes (a light rig's `metersPerUnit`): Blender's
    /// and Houdini's default unit is the metre.
    pub fn meters_per_unit(self) -> f32 {
        match self {
            HostPreset::BlenderMantaflow | HostPreset::HoudiniPyro => 1.0,
        }
    }

    /// The default Kelvin mapping.
    pub fn kelvin(self) -> KelvinMapping {
        match self {
            HostPreset::BlenderMantaflow => KelvinMapping::default(),
            HostPreset::HoudiniPyro => {
                KelvinMapping::Linear { grid: crate::emission::GridRoleName::Temperature, scale: 1300.0, offset: 400.0 }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::GridRole;

    #[test]
    fn the_default_preset_is_todays_behaviour() {
        let b = HostPreset::default();
        for (i, role) in GridRole::ALL.into_iter().enumerate() {
            assert_eq!(b.aliases()[i], role.aliases(), "{role:?}");
        }
        assert_eq!(b.kelvin(), KelvinMapping::default());
        let h = HostPreset::HoudiniPyro.kelvin();
        assert_eq!(h.kelvin(0.0), Some(400.0));
        assert_eq!(h.kelvin(2.0), Some(3000.0));
    }
}
