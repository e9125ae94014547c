//! [`FrameInputs`]: a frame's scene lowered once into what every consumer opens a frame with —
//! the cache's grids loaded and placed as the scene binds and places them — and, from those,
//! the frame's medium, emission model, hierarchy layout and velocity units. The renderer, the
//! shot's levels, `pyrolight lights` and the reference's estimate open a frame through it, so
//! that each sees the frame `render` sees (the same preset, grid names, voxel placement and
//! lattice origin).

use glam::{IVec3, Vec3};

use crate::emission::EmissionModel;
use crate::grid::VelocityGrid;
use crate::lgh::HierarchySettings;
use crate::medium::Medium;
use crate::motion::{Advection, VelocityUnits};
use crate::scene::SceneFile;
use crate::vdb::{CacheFile, VdbError};
use crate::volume::{FrameGrids, GridRole};

/// The scene of a frame and its loaded grids.
pub struct FrameInputs<'s> {
    pub scene: &'s SceneFile,
    /// The cache as messages name it (its path and frame).
    pub file: CacheFile,
    pub grids: FrameGrids,
}

impl<'s> FrameInputs<'s> {
    /// Loads every grid the scene reads (density and its emission's grids, and the velocity
    /// with motion blur).
    pub fn load(scene: &'s SceneFile) -> Result<Self, VdbError> {
        Self::load_roles(scene, &scene.volume.roles())
    }

    /// Loads only the grids of `roles` (the shot's levels read the emission alone).
    pub fn load_roles(scene: &'s SceneFile, roles: &[GridRole]) -> Result<Self, VdbError> {
        let file = scene.cache_file();
        let v = &scene.volume;
        let mut grids = FrameGrids::load_placed(&file, &v.grids, roles, &v.placement())?;
        if (scene.motion_blur.blurs() || scene.output.motion_vectors) && roles.contains(&GridRole::Density) {
            // The velocity reaches as far beyond the smoke as the shutter can carry it.
            let units = velocity_units(scene);
            let max_time = scene.motion_blur.max_time();
            grids.load_velocity(v.grids.velocity.as_deref(), &|max_length, voxel| {
                // Saturating: a velocity near f32's largest reaches beyond any layer count.
                ((units.reach(max_length, voxel, max_time) / voxel).ceil() as u32).saturating_add(1)
            })?;
        }
        if let Some(name) = v.emission.scatter_grid.as_deref().filter(|_| roles.contains(&GridRole::Density)) {
            grids.load_emission_vector(name)?;
        }
        Ok(FrameInputs { scene, file, grids })
    }

    /// The frame's participating medium (σt = density × `volume.density_scale`).
    pub fn medium(&self) -> Medium<'_> {
        frame_medium(self.scene, &self.grids)
    }

    /// The frame's emission ε(x).
    pub fn emission(&self) -> EmissionModel<'_> {
        frame_emission(self.scene, &self.grids)
    }

    /// The hierarchy layout of the frame: the scene's lighting keys, with the level lattices
    /// attached to the emitting grid (at its voxel 0), so that moving the cache
    /// (`volume.transform`, `voxel_centers`) moves them with it.
    pub fn hierarchy_settings(&self, model: &EmissionModel<'_>) -> HierarchySettings {
        hierarchy_settings(self.scene, model)
    }
}

/// [`FrameInputs::medium`] of grids loaded once and read with another scene's settings (a
/// benchmark's variants of one frame).
pub fn frame_medium<'g>(scene: &SceneFile, grids: &'g FrameGrids) -> Medium<'g> {
    Medium::new(grids.density(), scene.volume.medium())
}

/// [`FrameInputs::emission`] of grids loaded once and read with another scene's settings.
pub fn frame_emission<'g>(scene: &SceneFile, grids: &'g FrameGrids) -> EmissionModel<'g> {
    let v = &scene.volume;
    EmissionModel::new(&v.emission, grids, v.medium().sigma_a_per_density())
}

/// [`FrameInputs::hierarchy_settings`] for a scene and the emission model of its frame.
pub fn hierarchy_settings(scene: &SceneFile, model: &EmissionModel<'_>) -> HierarchySettings {
    let l = &scene.lighting;
    HierarchySettings {
        top_level: l.top_level,
        luminance: scene.volume.emission.color_space.luminance_weights(),
        merge_dim: l.merge_dim,
        merge_levels: l.merge_levels,
        origin: model.source().map_or(Vec3::ZERO, |s| s.transform().voxel_centre(IVec3::ZERO)),
        stored_from: 0,
    }
}

/// The advection of a frame's velocity over the scene's shutter, in the volume's velocity units.
pub fn advection<'a>(scene: &SceneFile, velocity: &'a VelocityGrid) -> Advection<'a> {
    Advection::new(velocity, velocity_units(scene), scene.motion_blur.max_time())
}

/// The scene's velocity units (`[volume]` and `motion_blur.fps`).
pub fn velocity_units(scene: &SceneFile) -> VelocityUnits {
    let (unit, scale) = scene.volume.velocity();
    let outlier_threshold = scene.volume.velocity_outlier_threshold;
    VelocityUnits { unit, scale, fps: scene.motion_blur.fps, outlier_threshold }
}
