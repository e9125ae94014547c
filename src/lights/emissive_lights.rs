//! The level-0 lights of a frame: every emissive voxel (ε > 0) at its centre with intensity
//! I = ε · ΔV (lgh.md §1). No threshold, no culling.

use glam::IVec3;
use rayon::prelude::*;

use crate::emission::EmissionModel;
use crate::grid::Block;

use super::point_light::PointLight;

/// Blocks of the source lit in parallel at once, then appended in their order (fixed, so the
/// lights do not depend on the thread count).
const BATCH_BLOCKS: usize = 256;

/// One light per emissive voxel of the emission source grid, in the grid's block order and
/// each block's voxel order (deterministic, whatever the threads).
pub fn emissive_lights(model: &EmissionModel) -> Vec<PointLight> {
    let Some(source) = model.source() else { return Vec::new() };
    let t = *source.transform();
    let dv = t.voxel_volume();
    let background = source.background();
    let mut blocks: Vec<(IVec3, Block<'_>)> = Vec::new();
    source.for_each_block(|origin, block| blocks.push((origin, block)));
    let block_lights = |&(origin, block): &(IVec3, Block<'_>)| {
        let mut lights = Vec::new();
        block.for_each_voxel(origin, background, |ijk, value| {
            let e = model.voxel_emission(ijk, value);
            if e.max_element() > 0.0 {
                lights.push(PointLight { position: t.voxel_centre(ijk), intensity: e * dv });
            }
        });
        lights
    };
    // Sized once for every active voxel: growing by doubling copied the lights at every step
    // (at 15 M lights the last copy alone held 580 MB at once). Only a batch's lights are alive
    // beside them.
    let mut lights = Vec::with_capacity(usize::try_from(source.active_voxels()).unwrap_or(0));
    // Each batch's lights are appended while the next batch is lit (the copy into the one
    // vector is serial, and at 15 M lights it was most of the stage): the same order.
    let mut pending: Vec<Vec<PointLight>> = Vec::new();
    let append = |lights: &mut Vec<PointLight>, parts: Vec<Vec<PointLight>>| {
        for part in parts {
            lights.extend(part);
        }
    };
    for batch in blocks.chunks(BATCH_BLOCKS) {
        let done = std::mem::take(&mut pending);
        let (parts, ()) =
            rayon::join(|| batch.par_iter().map(block_lights).collect::<Vec<_>>(), || append(&mut lights, done));
        pending = parts;
    }
    append(&mut lights, pending);
    lights
}
