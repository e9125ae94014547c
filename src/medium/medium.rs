//! [`Medium`]: σt, σs, σa and the phase function of a frame, and exact transmittance.

use glam::{IVec3, Vec3};
use serde::{Deserialize, Serialize};

use crate::grid::{box_exit, floor_ivec3, DenseBrick, IndexPoint, SparseGrid, BLOCK_SHIFT};

/// Optical settings of the volume (scene file `[volume]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MediumSettings {
    /// σt = density × `density_scale` (per world unit; default 1, Blender's "Density").
    pub density_scale: f32,
    /// Single-scattering albedo σs/σt per RGB channel (default 0.5 grey, Blender's default).
    pub albedo: [f32; 3],
    /// Henyey–Greenstein asymmetry g in (−1, 1) (default 0: isotropic).
    pub g: f32,
}

impl Default for MediumSettings {
    fn default() -> Self {
        MediumSettings { density_scale: 1.0, albedo: [0.5; 3], g: 0.0 }
    }
}

impl MediumSettings {
    /// σa per unit density: scale × (1 − albedo).
    pub fn sigma_a_per_density(&self) -> Vec3 {
        self.density_scale * (Vec3::ONE - Vec3::from_array(self.albedo))
    }
}

/// The medium of one frame. Borrows the density grid; `Sync`.
#[derive(Debug, Clone, Copy)]
pub struct Medium<'a> {
    density: Option<&'a SparseGrid>,
    pub settings: MediumSettings,
    /// Exact-march step in voxels (default 0.5).
    pub step_voxels: f32,
}

impl<'a> Medium<'a> {
    pub fn new(density: Option<&'a SparseGrid>, settings: MediumSettings) -> Self {
        Medium { density, settings, step_voxels: 0.5 }
    }

    pub fn density(&self) -> Option<&'a SparseGrid> {
        self.density
    }

    /// Voxel size of the density grid (its largest edge), or 1 without density.
    pub fn voxel_size(&self) -> f32 {
        self.density.map_or(1.0, |d| d.transform().voxel_size().max_element())
    }

    /// σt at a world point.
    #[inline]
    pub fn sigma_t(&self, x: Vec3) -> f32 {
        self.density.map_or(0.0, |d| d.sample_world(x) * self.settings.density_scale)
    }

    pub fn albedo(&self) -> Vec3 {
        Vec3::from_array(self.settings.albedo)
    }

    /// Exact optical depth ∫σt from `a` to `b`: midpoint rule with a step of at most
    /// `step_voxels` voxels, skipping blocks whose trilinear samples are all zero (the skipped
    /// samples are exactly zero, so the sum equals the plain march).
    pub fn optical_depth(&self, a: Vec3, b: Vec3) -> f32 {
        self.optical_depth_through(a, b, None)
    }

    /// [`optical_depth`](Self::optical_depth), reading the density from `brick` (a dense copy
    /// of it) where the brick holds the samples: the same samples and sum, bit for bit, without
    /// a block look-up per sample. Emptiness is looked up once per block the ray enters.
    pub fn optical_depth_through(&self, a: Vec3, b: Vec3, brick: Option<&DenseBrick>) -> f32 {
        self.optical_depth_capped(a, b, brick, f32::INFINITY)
    }

    /// [`optical_depth_through`](Self::optical_depth_through) that stops once the depth
    /// reaches `cap` (then returns at least `cap`): a ray whose light is as good as stopped
    /// (e^(−cap)) is not marched further. With `cap` ∞ the same samples and sum.
    pub fn optical_depth_capped(&self, a: Vec3, b: Vec3, brick: Option<&DenseBrick>, cap: f32) -> f32 {
        let Some(grid) = self.density else { return 0.0 };
        let len = (b - a).length();
        if len <= 0.0 {
            return 0.0;
        }
        let t = grid.transform();
        let step = self.step_voxels * t.voxel_size().min_element();
        let n = (len / step).ceil().max(1.0) as usize;
        let dt = len / n as f32;
        let ia = t.index_from_world(a).0;
        let ib = t.index_from_world(b).0;
        let dir = (ib - ia) / len; // index units per world unit
        let mut sum = 0.0f32;
        // The cap in units of the summed density samples.
        let cap_sum = cap / (dt * self.settings.density_scale);
        let mut k = 0usize;
        // The last block found not empty: its samples need no look-up.
        let mut occupied = IVec3::MAX;
        while k < n {
            let s = (k as f32 + 0.5) * dt;
            let p = ia + dir * s;
            let block = floor_ivec3(p + Vec3::splat(0.5)) >> BLOCK_SHIFT;
            if block != occupied {
                if let Some((origin, edge)) = grid.empty_cell(block) {
                    // Jump to the first sample past this empty block (or region).
                    let exit = box_exit(p, dir, origin, edge);
                    let next = ((s + exit) / dt - 0.5).ceil().max(k as f32 + 1.0);
                    k = next as usize;
                    continue;
                }
                occupied = block;
            }
            sum += match brick {
                Some(brick) => brick.sample_index(IndexPoint(p)),
                None => grid.sample_index(IndexPoint(p)),
            };
            if sum >= cap_sum {
                break;
            }
            k += 1;
        }
        sum * dt * self.settings.density_scale
    }

    /// Exact transmittance exp(−∫σt) from `a` to `b`.
    #[inline]
    pub fn transmittance(&self, a: Vec3, b: Vec3) -> f32 {
        (-self.optical_depth(a, b)).exp()
    }
}
