//! The illumination cache's fluence against the exact twin's at a subsample of a frame's
//! voxels — how the illumination levers are measured, shared by `benches/illumination.rs` and
//! `tests/it/illumination.rs` (`tests/it/common` includes this file).

use std::path::Path;

use glam::{IVec3, Vec3};
use pyrolight::eval::luminance;
use pyrolight::grid::{local_coord, SparseGrid};
use pyrolight::lgh::{LightHierarchy, QueryParams};
use pyrolight::lights::emissive_lights;
use pyrolight::render::{
    frame_emission, frame_medium, hierarchy_settings, lattice_plan, lgh_plan, FrameInputs, IlluminationCache, Levels,
    LightSource,
};
use pyrolight::scene::SceneFile;
use pyrolight::shadow::{ExactShadowedTwin, ShadowedLighting};
use pyrolight::volume::FrameGrids;
use rayon::prelude::*;

/// The voxels with density whose every index is a multiple of `every`.
pub fn subsample(density: &SparseGrid, every: i32) -> Vec<IVec3> {
    let mut v = Vec::new();
    density.for_each_block(|o, _| {
        for i in 0..512 {
            let ijk = o + local_coord(i);
            if ijk.x % every == 0 && ijk.y % every == 0 && ijk.z % every == 0 && density.value(ijk) > 0.0 {
                v.push(ijk);
            }
        }
    });
    v
}

/// The frame's grids as `render` opens them (`FrameInputs`), for `s` with its cache at `cache`.
pub fn load(s: &SceneFile, cache: &Path) -> FrameGrids {
    let mut s = s.clone();
    s.volume.path = cache.display().to_string();
    FrameInputs::load(&s).unwrap().grids
}

/// The exact twin's fluence (every voxel light, exact shadows) at `points`.
pub fn twin_fluence(s: &SceneFile, grids: &FrameGrids, points: &[IVec3]) -> Vec<Vec3> {
    let (medium, model) = (frame_medium(s, grids), frame_emission(s, grids));
    let lights = emissive_lights(&model);
    let twin = ExactShadowedTwin::new(&lights, &medium, model.voxel_size().unwrap());
    let t = grids.density().unwrap().transform();
    points.par_iter().map(|&p| LightSource::Reference(&twin).fluence_moments(t.voxel_centre(p)).0).collect()
}

/// The illumination cache a scene builds (the pipeline's own settings) at `points`.
pub fn cache_fluence(s: &SceneFile, grids: &FrameGrids, points: &[IVec3]) -> Vec<Vec3> {
    let (medium, model) = (frame_medium(s, grids), frame_emission(s, grids));
    let lights = emissive_lights(&model);
    let h0 = model.voxel_size().unwrap();
    let lgh = lgh_plan(&s.lighting, hierarchy_settings(s, &model), medium.settings.density_scale);
    let h = LightHierarchy::build(lights.clone(), h0, &lgh.hierarchy);
    let fire = lgh.levels.fire_level(&lights, h0, lgh.hierarchy.luminance);
    let first = lgh.levels.first_level(fire, h.top_level());
    let sl =
        ShadowedLighting::build(&h, &medium, QueryParams { alpha: lgh.alpha, l_min: first }, lgh.shadows, &|_, _| {});
    let plan = lattice_plan(&lgh, &h, Levels { first, fire }, &medium);
    let c = IlluminationCache::build(grids.density().unwrap(), &LightSource::Lgh(&sl), &plan, false, None, &|_, _| {});
    points.iter().map(|&p| c.fluence(p)).collect()
}

/// Luminance relative RMSE (metrics.md) of `test` against `reference` values.
pub fn lum_rel_rmse(test: &[Vec3], reference: &[Vec3]) -> f64 {
    let y = |v: &Vec3| luminance(v.to_array());
    let se: f64 = test.iter().zip(reference).map(|(a, b)| (y(a) - y(b)).powi(2)).sum();
    let mean: f64 = reference.iter().map(y).sum::<f64>() / reference.len() as f64;
    (se / reference.len() as f64).sqrt() / mean
}
