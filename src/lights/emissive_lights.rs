//! The level-0 lights of a frame: every emissive voxel (ε > 0) at its centre with intensity
//! I = ε · ΔV (lgh.md §1). No threshold, no culling.

use crate::emission::EmissionModel;

use super::point_light::PointLight;

/// One light per emissive voxel of the emission source grid, in the grid's block order
/// (deterministic).
pub fn emissive_lights(model: &EmissionModel) -> Vec<PointLight> {
    let Some(source) = model.source() else { return Vec::new() };
    let t = *source.transform();
    let dv = t.voxel_volume();
    let mut lights = Vec::new();
    source.for_each_voxel(|ijk, value| {
        let e = model.voxel_emission(ijk, value);
        if e.max_element() > 0.0 {
            lights.push(PointLight { position: t.voxel_centre(ijk), intensity: e * dv });
        }
    });
    lights
}
