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
    // Sized once for every active voxel: growing by doubling copied the lights at every step
    // (at 15 M lights the last copy alone held 580 MB at once).
    let mut lights = Vec::with_capacity(usize::try_from(source.active_voxels()).unwrap_or(0));
    source.for_each_voxel(|ijk, value| {
        let e = model.voxel_emission(ijk, value);
        if e.max_element() > 0.0 {
            lights.push(PointLight { position: t.voxel_centre(ijk), intensity: e * dv });
        }
    });
    lights
}
