//! [`ScatterField`]: the light a lit frame scatters, as an emission coefficient per voxel of
//! its density grid — ε_s = σs · F / (4π) (F the fluence of single and multiple scattering,
//! the isotropic phase function's share of it; linear RGB, radiance per unit length of the
//! shot's world). A host that renders it as emission, with its own scattering off, sees the
//! frame lit as pyrolight lights it (`pyrolight bake`). Owns the evaluation over the voxels;
//! knows nothing of how the light was computed or where the field is written.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use crate::grid::{local_coord, SparseGrid, BLOCK_VOXELS};

/// ε_s per density voxel, in 8³ blocks of the density's index space.
#[derive(Debug, Clone, Default)]
pub struct ScatterField {
    /// Block origins and their 512 values (OpenVDB's voxel order, x*64 + y*8 + z); only
    /// blocks holding a non-zero value.
    pub blocks: Vec<(IVec3, Vec<[f32; 3]>)>,
    /// Voxels with a non-zero value.
    pub voxels: usize,
    /// The largest value per channel.
    pub max: Vec3,
}

/// The emission coefficient of scattered light at a point: σs · L_s, with `in_scattered` the
/// in-scattered radiance per unit σs (F/(4π) for the isotropic phase function).
#[inline]
pub fn scattered_emission(sigma_s: Vec3, in_scattered: Vec3) -> Vec3 {
    sigma_s * in_scattered
}

impl ScatterField {
    /// Evaluates every voxel of `density` that holds density: σs = density × `sigma_s_per_density`
    /// and `in_scattered(x)` at the voxel's centre x (world). In parallel over blocks; the
    /// result does not depend on the thread count.
    pub fn evaluate(
        density: &SparseGrid,
        sigma_s_per_density: Vec3,
        in_scattered: &(dyn Fn(Vec3) -> Vec3 + Sync),
    ) -> Self {
        let mut origins = Vec::new();
        density.for_each_block(|origin, _| origins.push(origin));
        let t = *density.transform();
        let blocks: Vec<(IVec3, Vec<[f32; 3]>, usize, Vec3)> = origins
            .par_iter()
            .filter_map(|&origin| {
                let block = density.block(origin >> crate::grid::BLOCK_SHIFT)?;
                let mut values = vec![[0.0f32; 3]; BLOCK_VOXELS];
                let (mut count, mut max) = (0, Vec3::ZERO);
                for (i, v) in values.iter_mut().enumerate() {
                    let rho = block.value(i);
                    if !(rho > 0.0) {
                        continue;
                    }
                    let x = t.voxel_centre(origin + local_coord(i));
                    let e = scattered_emission(rho * sigma_s_per_density, in_scattered(x));
                    if e.max_element() > 0.0 {
                        *v = e.to_array();
                        count += 1;
                        max = max.max(e);
                    }
                }
                (count > 0).then_some((origin, values, count, max))
            })
            .collect();
        let mut field = ScatterField::default();
        for (origin, values, count, max) in blocks {
            field.voxels += count;
            field.max = field.max.max(max);
            field.blocks.push((origin, values));
        }
        field
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridTransform;

    #[test]
    fn emission_is_sigma_s_times_in_scattered_light() {
        // lgh.md §1: L_s = ∫ σs p L dω; isotropic p = 1/(4π), so σs · F/(4π).
        let f = Vec3::new(4.0, 8.0, 12.0) * std::f32::consts::PI;
        let e = scattered_emission(Vec3::new(0.5, 0.25, 1.0), f / (4.0 * std::f32::consts::PI));
        assert!((e - Vec3::new(0.5, 0.5, 3.0)).length() < 1e-6, "{e}");
    }

    #[test]
    fn evaluates_only_voxels_with_density() {
        let mut a = vec![0.0f32; BLOCK_VOXELS];
        a[crate::grid::local_index(IVec3::new(1, 2, 3))] = 2.0;
        let mut b = vec![0.0f32; BLOCK_VOXELS];
        b[crate::grid::local_index(IVec3::new(9, 0, 0))] = 0.5;
        let empty = vec![0.0f32; BLOCK_VOXELS];
        let blocks = vec![(IVec3::ZERO, a), (IVec3::new(8, 0, 0), b), (IVec3::new(0, 8, 0), empty)];
        let grid = SparseGrid::from_blocks("density", 0.0, GridTransform::uniform(0.5), blocks);
        let field = ScatterField::evaluate(&grid, Vec3::new(1.0, 2.0, 3.0), &|x| Vec3::splat(x.x + 1.0));
        assert_eq!(field.voxels, 2);
        assert_eq!(field.blocks.len(), 2);
        let (origin, values) = &field.blocks[0];
        assert_eq!(*origin, IVec3::ZERO);
        let l = crate::grid::local_index(IVec3::new(1, 2, 3));
        // x = 0.5 (voxel 1 at 0.5 per voxel): L = 1.5; σs = 2 × (1, 2, 3).
        assert_eq!(values[l], [3.0, 6.0, 9.0]);
        assert_eq!(values.iter().filter(|v| v[0] > 0.0).count(), 1);
        assert_eq!(field.max, Vec3::new(3.0, 6.0, 9.0));
    }
}
