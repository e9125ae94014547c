//! [`EmissionModel`]: the emission coefficient ε(x) (radiance added per unit length, linear
//! RGB) of a frame, from its grids and the emission settings.

use glam::{IVec3, Vec3};
use serde::{Deserialize, Serialize};

use super::blackbody::{Blackbody, BlackbodyMode, ColorSpace};
use super::kelvin_mapping::KelvinMapping;
use crate::grid::SparseGrid;
use crate::volume::{FrameGrids, GridRole};

/// Emission settings (scene file table `[volume.emission]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EmissionSettings {
    /// Grid value → Kelvin (default: Blender's flame preset).
    pub kelvin: KelvinMapping,
    /// Kelvin → radiance: `planck`, `cycles` (default) or `normalized`.
    pub blackbody: BlackbodyMode,
    /// Working colour space: `rec709` (default) or `acescg`.
    pub color_space: ColorSpace,
    /// Multiplier of the emission (default 1; Blender's "Blackbody Intensity").
    pub intensity: f32,
    /// pbrt style: ε = σa · Le (emission scales with density). Default false (Cycles style:
    /// ε = Le, not multiplied by density).
    pub scale_by_sigma_a: bool,
    /// A grid that multiplies the emission (`flame`, `temperature` or `density`); default none.
    pub intensity_grid: Option<String>,
}

impl Default for EmissionSettings {
    fn default() -> Self {
        EmissionSettings {
            kelvin: KelvinMapping::default(),
            blackbody: BlackbodyMode::default(),
            color_space: ColorSpace::default(),
            intensity: 1.0,
            scale_by_sigma_a: false,
            intensity_grid: None,
        }
    }
}

impl EmissionSettings {
    /// The grid roles the emission reads.
    pub fn roles(&self) -> Vec<GridRole> {
        let mut r = vec![self.kelvin.source()];
        if self.scale_by_sigma_a {
            r.push(GridRole::Density);
        }
        if let Some(role) = self.intensity_role() {
            r.push(role);
        }
        r.sort();
        r.dedup();
        r
    }

    fn intensity_role(&self) -> Option<GridRole> {
        let name = self.intensity_grid.as_deref()?;
        GridRole::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

/// ε(x) of one frame. Borrows the frame's grids; cheap to share across threads.
#[derive(Debug, Clone)]
pub struct EmissionModel<'a> {
    source: Option<&'a SparseGrid>,
    density: Option<&'a SparseGrid>,
    intensity_grid: Option<&'a SparseGrid>,
    kelvin: KelvinMapping,
    blackbody: Blackbody,
    intensity: f32,
    /// σa per unit density (density scale × (1 − albedo)) when emission scales with σa.
    sigma_a_per_density: Option<Vec3>,
}

impl<'a> EmissionModel<'a> {
    /// `sigma_a_per_density` is the medium's density scale × (1 − albedo), used in pbrt style.
    pub fn new(settings: &EmissionSettings, grids: &'a FrameGrids, sigma_a_per_density: Vec3) -> Self {
        EmissionModel {
            source: grids.get(settings.kelvin.source()),
            density: grids.density(),
            intensity_grid: settings.intensity_role().and_then(|r| grids.get(r)),
            kelvin: settings.kelvin,
            blackbody: Blackbody::new(settings.blackbody, settings.color_space),
            intensity: settings.intensity,
            sigma_a_per_density: settings.scale_by_sigma_a.then_some(sigma_a_per_density),
        }
    }

    /// The grid whose voxels emit (the Kelvin source), if the frame has it.
    pub fn source(&self) -> Option<&'a SparseGrid> {
        self.source
    }

    /// Voxel size h0 of the emitting grid (its largest edge): the spacing of the level-0 lights.
    pub fn voxel_size(&self) -> Option<f32> {
        self.source.map(|s| s.transform().voxel_size().max_element())
    }

    /// ε for a source value at world point `x` (other grids sampled at `x`).
    #[inline]
    fn emission_of_value(&self, value: f32, x: Vec3) -> Vec3 {
        let Some(k) = self.kelvin.kelvin(value) else { return Vec3::ZERO };
        let mut e = self.blackbody.radiance(k) * self.intensity;
        if e == Vec3::ZERO {
            return e;
        }
        if let Some(sa) = self.sigma_a_per_density {
            e *= sa * self.density.map_or(0.0, |d| d.sample_world(x));
        }
        if let Some(g) = self.intensity_grid {
            e *= g.sample_world(x);
        }
        e
    }

    /// ε at a world point (grids sampled trilinearly, then mapped).
    #[inline]
    pub fn emission(&self, x: Vec3) -> Vec3 {
        match self.source {
            Some(s) => self.emission_of_value(s.sample_world(x), x),
            None => Vec3::ZERO,
        }
    }

    /// ε at the centre of source voxel `ijk` with value `value`.
    #[inline]
    pub fn voxel_emission(&self, ijk: IVec3, value: f32) -> Vec3 {
        match self.source {
            Some(s) => self.emission_of_value(value, s.transform().voxel_centre(ijk)),
            None => Vec3::ZERO,
        }
    }
}
