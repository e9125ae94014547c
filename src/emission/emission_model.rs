//! [`EmissionModel`]: the emission coefficient ε(x) (radiance added per unit length, linear
//! RGB) of a frame, from its grids and the emission settings.

use glam::{IVec3, Vec3};
use serde::{Deserialize, Serialize};

use super::blackbody::{Blackbody, BlackbodyMode};
use super::color_space::ColorSpace;
use super::kelvin_mapping::KelvinMapping;
use crate::grid::SparseGrid;
use crate::volume::{FrameGrids, GridRole};

/// The largest accepted `intensity`: beyond it the emission of a hot voxel summed over a
/// cache's lights can overflow f32 (Planck radiance at 10 000 K is ~2e8 W·m⁻²·sr⁻¹).
pub const MAX_INTENSITY: f32 = 1e12;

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
    /// A vec3 grid added to ε as linear RGB emission per unit length (a baked `scatter` grid,
    /// `pyrolight bake`): the march sees it and it is no light of the hierarchy (`pathtrace`,
    /// which gathers emission wherever its paths go, sees it after bounces too). Default none.
    pub scatter_grid: Option<String>,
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
            scatter_grid: None,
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

    /// Checks ranges serde cannot: `Err((key, why))` names the key within `[volume.emission]`
    /// (`kelvin.scale`, `intensity`, `intensity_grid`, …).
    pub fn validate(&self) -> Result<(), (String, String)> {
        self.kelvin.validate().map_err(|(field, why)| (format!("kelvin.{field}"), why))?;
        let i = self.intensity;
        if !(i.is_finite() && (0.0..=MAX_INTENSITY).contains(&i)) {
            return Err((
                "intensity".into(),
                format!("{} must be within [0, {MAX_INTENSITY:e}]", crate::error::shown(i)),
            ));
        }
        if let Some(name) = self.intensity_grid.as_deref() {
            if self.intensity_role().is_none() {
                return Err(("intensity_grid".into(), format!("'{name}' is not one of flame, temperature, density")));
            }
        }
        Ok(())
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
    /// The vec3 emission grid's components (`scatter_grid`).
    added: Option<&'a [SparseGrid; 3]>,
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
            added: grids.emission_vector(),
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

    /// ε at a world point (grids sampled trilinearly, then mapped), with the vec3 emission
    /// grid's value added.
    #[inline]
    pub fn emission(&self, x: Vec3) -> Vec3 {
        self.emission_with_source(self.source.map(|s| s.sample_world(x)), x)
    }

    /// [`emission`](Self::emission) at `x` given the source grid's trilinear sample there
    /// (`None` without a source), for a caller that sampled it already.
    #[inline]
    pub fn emission_with_source(&self, source_value: Option<f32>, x: Vec3) -> Vec3 {
        let e = match source_value {
            Some(v) => self.emission_of_value(v, x),
            None => Vec3::ZERO,
        };
        match self.added {
            Some([r, g, b]) => e + Vec3::new(r.sample_world(x), g.sample_world(x), b.sample_world(x)),
            None => e,
        }
    }

    /// The vec3 emission grid's components (`scatter_grid`), if the frame has it: emission the
    /// camera sees, not a light.
    pub fn added(&self) -> Option<&'a [SparseGrid; 3]> {
        self.added
    }

    /// ε at the centre of source voxel `ijk` with value `value` (the light of that voxel: the
    /// vec3 emission grid is not part of it).
    #[inline]
    pub fn voxel_emission(&self, ijk: IVec3, value: f32) -> Vec3 {
        match self.source {
            Some(s) => self.emission_of_value(value, s.transform().voxel_centre(ijk)),
            None => Vec3::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_key() {
        let with = |f: &dyn Fn(&mut EmissionSettings)| {
            let mut s = EmissionSettings::default();
            f(&mut s);
            s.validate()
        };
        assert_eq!(with(&|_| ()), Ok(()));
        for name in ["flame", "temperature", "density"] {
            assert_eq!(with(&|s| s.intensity_grid = Some(name.into())), Ok(()), "{name}");
        }
        let (key, why) = with(&|s| s.intensity_grid = Some("bogus".into())).unwrap_err();
        assert_eq!(key, "intensity_grid");
        assert!(why.contains("'bogus'") && why.contains("flame, temperature, density"), "{why}");
        assert_eq!(with(&|s| s.intensity = 0.0), Ok(()));
        assert_eq!(with(&|s| s.intensity = MAX_INTENSITY), Ok(()));
        for bad in [-1.0, f32::NAN, f32::INFINITY, 1e13, f32::MAX] {
            assert_eq!(with(&|s| s.intensity = bad).unwrap_err().0, "intensity", "{bad}");
        }
        let flame = KelvinMapping::BlenderFlame { ignition: 3.0, max: 1.0, threshold: 0.0 };
        assert_eq!(with(&|s| s.kelvin = flame).unwrap_err().0, "kelvin.max");
    }
}
