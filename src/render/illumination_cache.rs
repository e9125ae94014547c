//! [`IlluminationCache`]: in-scattered light evaluated once per voxel of the medium (lgh.md §9
//! placement (b)) and interpolated by the march. Stores the fluence F0 per RGB channel and, for
//! anisotropic phase functions, its first moment F1 = Σ F_j ω_j, so that
//! Ls(ωo) ≈ (F0 + 3g·F1·ωo) / 4π — Henyey–Greenstein to first order in spherical harmonics.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::light_source::LightSource;
use crate::grid::{local_coord, IndexPoint, SparseGrid, BLOCK_VOXELS};

pub struct IlluminationCache {
    f0: [SparseGrid; 3],
    /// F1 per axis and channel (x.R, x.G, x.B, y.R, …) when g ≠ 0.
    f1: Option<Vec<SparseGrid>>,
    voxels: usize,
}

impl IlluminationCache {
    /// Evaluates `light` at the centre of every voxel of the density grid whose 27-neighbourhood
    /// holds density (the voxels the march's trilinear lookups can reach), in parallel over
    /// blocks. `progress(done, total)` is called per block.
    pub fn build(
        density: &SparseGrid,
        light: &LightSource<'_>,
        anisotropic: bool,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Self {
        let mut origins = Vec::new();
        density.for_each_block(|o, _| origins.push(o));
        let t = *density.transform();
        let done = AtomicUsize::new(0);
        let channels = if anisotropic { 12 } else { 3 };
        let blocks: Vec<(IVec3, Vec<Vec<f32>>, usize)> = origins
            .par_iter()
            .map(|&origin| {
                let mut planes = vec![vec![0.0f32; BLOCK_VOXELS]; channels];
                let mut n = 0;
                // Occupancy of the block and a one-voxel border, read once (10³ look-ups).
                let mut occupied = [false; 1000];
                for (k, o) in occupied.iter_mut().enumerate() {
                    let c = IVec3::new(k as i32 / 100, (k as i32 / 10) % 10, k as i32 % 10) - IVec3::ONE;
                    *o = density.value(origin + c) > 0.0;
                }
                for i in 0..BLOCK_VOXELS {
                    let l = local_coord(i);
                    let needed = (0..27).any(|k| {
                        let c = l + IVec3::new(k / 9, (k / 3) % 3, k % 3); // border-shifted
                        occupied[(c.x * 100 + c.y * 10 + c.z) as usize]
                    });
                    if !needed {
                        continue;
                    }
                    let ijk = origin + l;
                    n += 1;
                    let x = t.voxel_centre(ijk);
                    let (f0, f1) = light.fluence_moments(x);
                    for c in 0..3 {
                        planes[c][i] = f0[c];
                    }
                    if anisotropic {
                        for axis in 0..3 {
                            for c in 0..3 {
                                planes[3 + axis * 3 + c][i] = f1[axis][c];
                            }
                        }
                    }
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(d, origins.len());
                (origin, planes, n)
            })
            .collect();
        let voxels = blocks.iter().map(|b| b.2).sum();
        let grid = |c: usize| {
            let bl: Vec<(IVec3, Vec<f32>)> = blocks.iter().map(|(o, p, _)| (*o, p[c].clone())).collect();
            SparseGrid::from_blocks(format!("illumination_{c}"), 0.0, t, bl)
        };
        let f0 = [grid(0), grid(1), grid(2)];
        let f1 = anisotropic.then(|| (3..12).map(grid).collect());
        IlluminationCache { f0, f1, voxels }
    }

    /// Voxels evaluated.
    pub fn voxels(&self) -> usize {
        self.voxels
    }

    pub fn memory_bytes(&self) -> usize {
        self.f0.iter().chain(self.f1.iter().flatten()).map(SparseGrid::memory_bytes).sum()
    }

    /// In-scattered radiance per unit σs toward `wo` at index point `p` of the density grid.
    #[inline]
    pub fn in_scattered(&self, p: IndexPoint, wo: Vec3, g: f32) -> Vec3 {
        let f0 = Vec3::new(self.f0[0].sample_index(p), self.f0[1].sample_index(p), self.f0[2].sample_index(p));
        let mut l = f0;
        if let Some(f1) = &self.f1 {
            let mut dot = Vec3::ZERO;
            for axis in 0..3 {
                let m = Vec3::new(
                    f1[axis * 3].sample_index(p),
                    f1[axis * 3 + 1].sample_index(p),
                    f1[axis * 3 + 2].sample_index(p),
                );
                dot += m * wo[axis];
            }
            l += 3.0 * g * dot;
        }
        l.max(Vec3::ZERO) / (4.0 * std::f32::consts::PI)
    }
}
