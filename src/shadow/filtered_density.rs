//! [`FilteredDensity`]: ρ_ℓ, the density convolved with a tent of size h_ℓ (Eq. 5–6), built
//! level by level from ρ_ℓ−1 by 3×3×3 reads with the weights of Eq. 6 (¼, ½, ¼ per axis) on a
//! lattice of spacing h_ℓ−1, and ρ(x, δ), the blend of Eq. 7. ρ_0 is the density grid itself.
//!
//! **Storage (decision, measured in `benches/shadows.rs`)**: `Reduced` (default) keeps ρ_ℓ on a
//! grid of spacing h_ℓ−1 = h_ℓ/2 — the resolution its tent of half-width h_ℓ allows — so each
//! level holds ~1/8 of the voxels of the one below; decimating by 2 adds the ¼, ½, ¼
//! anti-alias on the input lattice, which keeps the integral exact. `Full` keeps every level at
//! the voxel size with the Eq. 6 taps spread 2^(ℓ−1) voxels apart (the literal scheme; memory
//! grows with the dilated bounding region of every level).

use std::time::Instant;

use glam::{IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashSet;

use crate::grid::{SparseGrid, BLOCK_DIM, BLOCK_VOXELS};

/// How each filtered level is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterResolution {
    #[default]
    Reduced,
    Full,
}

/// Eq. 6: the 27 weights of the 3×3×3 lattice, w(a) = Π_k (½ if a_k = 0 else ¼).
pub fn eq6_weights() -> [f32; 27] {
    let w1 = [0.25f32, 0.5, 0.25];
    let mut w = [0.0; 27];
    for (n, wn) in w.iter_mut().enumerate() {
        *wn = w1[n / 9] * w1[(n / 3) % 3] * w1[n % 3];
    }
    w
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct FilterLevelStats {
    pub level: usize,
    /// Voxel size of the stored grid (world units).
    pub voxel_size: f32,
    pub blocks: u64,
    pub memory_bytes: usize,
    pub build_seconds: f64,
}

#[derive(Debug, Clone)]
pub struct FilteredDensity<'a> {
    base: &'a SparseGrid,
    /// ρ_1 … ρ_L.
    levels: Vec<SparseGrid>,
    h0: f32,
    stats: Vec<FilterLevelStats>,
}

/// `row += wt · src` element by element (`row = wt · src` when `first`).
#[inline(always)]
fn axpy(row: &mut [f32], wt: f32, src: &[f32], first: bool) {
    if first {
        for (r, &v) in row.iter_mut().zip(src) {
            *r = wt * v;
        }
    } else {
        for (r, &v) in row.iter_mut().zip(src) {
            *r += wt * v;
        }
    }
}

/// One separable filter pass set: output voxel j reads input samples `factor·j + o` for the
/// taps (o, w) of `kernel` on each axis.
fn filter_grid(input: &SparseGrid, factor: i32, kernel: &[(i32, f32)], name: String) -> SparseGrid {
    let kw = kernel.iter().map(|(o, _)| o.abs()).max().unwrap_or(0);
    let mut candidates: FxHashSet<IVec3> = FxHashSet::default();
    input.for_each_block(|origin, _| {
        let lo = (origin - IVec3::splat(kw)).as_vec3() / factor as f32;
        let hi = (origin + IVec3::splat(BLOCK_DIM - 1 + kw)).as_vec3() / factor as f32;
        let b0: IVec3 = lo.ceil().as_ivec3() >> 3i32;
        let b1: IVec3 = hi.floor().as_ivec3() >> 3i32;
        for x in b0.x..=b1.x {
            for y in b0.y..=b1.y {
                for z in b0.z..=b1.z {
                    candidates.insert(IVec3::new(x, y, z));
                }
            }
        }
    });
    let mut candidates: Vec<IVec3> = candidates.into_iter().collect();
    candidates.sort_unstable_by_key(|b| (b.x, b.y, b.z));
    let w = (7 * factor + 1 + 2 * kw) as usize;
    let blocks: Vec<(IVec3, Vec<f32>)> = candidates
        .par_iter()
        .filter_map(|&b| {
            let out_origin = b * BLOCK_DIM;
            let in_origin = out_origin * factor - IVec3::splat(kw);
            let mut win = vec![0.0f32; w * w * w];
            if !input.gather_box(in_origin, IVec3::splat(w as i32), &mut win) {
                return None;
            }
            let tap = |j: usize, o: i32| ((factor as usize * j) as i32 + kw + o) as usize;
            // Each output is its taps' products added in kernel order, the first assigned (the
            // sum `Iterator::sum` makes); a pass runs tap by tap over contiguous rows, so the
            // rows vectorise. Pass x: [8][w][w].
            let ww = w * w;
            let mut a = vec![0.0f32; 8 * ww];
            for j in 0..8 {
                let row = &mut a[j * ww..(j + 1) * ww];
                for (n, &(o, wt)) in kernel.iter().enumerate() {
                    let src = &win[tap(j, o) * ww..(tap(j, o) + 1) * ww];
                    axpy(row, wt, src, n == 0);
                }
            }
            // Pass y: [8][8][w].
            let mut bb = vec![0.0f32; 8 * 8 * w];
            for i in 0..8 {
                for j in 0..8 {
                    let row = &mut bb[(i * 8 + j) * w..(i * 8 + j + 1) * w];
                    for (n, &(o, wt)) in kernel.iter().enumerate() {
                        let at = (i * w + tap(j, o)) * w;
                        axpy(row, wt, &a[at..at + w], n == 0);
                    }
                }
            }
            // Pass z: [8][8][8] in block order x*64 + y*8 + z.
            let mut out = vec![0.0f32; BLOCK_VOXELS];
            let mut nonzero = false;
            for i in 0..8 {
                for j in 0..8 {
                    for k in 0..8 {
                        let v: f32 = kernel.iter().map(|&(o, wt)| wt * bb[(i * 8 + j) * w + tap(k, o)]).sum();
                        nonzero |= v != 0.0;
                        out[i * 64 + j * 8 + k] = v;
                    }
                }
            }
            nonzero.then_some((out_origin, out))
        })
        .collect();
    SparseGrid::from_blocks(name, 0.0, input.transform().coarsened(factor as f32), blocks)
}

/// `input` reduced by two along each axis: voxel j of the result is ¼, ½, ¼ of the input's
/// voxels 2j − 1, 2j, 2j + 1 per axis (so it sits at the input's index 2j, and the integral of
/// the input is kept: every input voxel gives half of itself per axis). A chain of these is the
/// camera march's pyramid of what it integrates (`render::FootprintPyramid`).
pub fn reduce_by_two(input: &SparseGrid, name: String) -> SparseGrid {
    filter_grid(input, 2, &[(-1, 0.25), (0, 0.5), (1, 0.25)], name)
}

impl<'a> FilteredDensity<'a> {
    /// Builds ρ_1 … ρ_top from the density grid (voxel size h0).
    pub fn build(base: &'a SparseGrid, top_level: usize, resolution: FilterResolution) -> Self {
        let h0 = base.transform().voxel_size().max_element();
        let mut levels: Vec<SparseGrid> = Vec::with_capacity(top_level);
        let mut stats = Vec::with_capacity(top_level);
        for level in 1..=top_level {
            let t = Instant::now();
            let input = levels.last().unwrap_or(base);
            let name = format!("{}_filtered_{level}", base.name());
            let grid = match resolution {
                FilterResolution::Full => {
                    let s = 1i32 << (level - 1);
                    filter_grid(input, 1, &[(-s, 0.25), (0, 0.5), (s, 0.25)], name)
                }
                FilterResolution::Reduced if level == 1 => {
                    filter_grid(input, 1, &[(-1, 0.25), (0, 0.5), (1, 0.25)], name)
                }
                FilterResolution::Reduced => {
                    // Eq. 6 taps at ±2 input samples (= ±h_ℓ−1) convolved with the ¼, ½, ¼ decimation
                    // filter: [1, 2, 3, 4, 3, 2, 1] / 16.
                    let k: Vec<(i32, f32)> = [1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0]
                        .iter()
                        .enumerate()
                        .map(|(i, &v)| (i as i32 - 3, v / 16.0))
                        .collect();
                    filter_grid(input, 2, &k, name)
                }
            };
            stats.push(FilterLevelStats {
                level,
                voxel_size: grid.transform().voxel_size().max_element(),
                blocks: grid.block_count(),
                memory_bytes: grid.memory_bytes(),
                build_seconds: t.elapsed().as_secs_f64(),
            });
            levels.push(grid);
        }
        FilteredDensity { base, levels, h0, stats }
    }

    pub fn h0(&self) -> f32 {
        self.h0
    }
    pub fn top_level(&self) -> usize {
        self.levels.len()
    }
    pub fn stats(&self) -> &[FilterLevelStats] {
        &self.stats
    }
    pub fn memory_bytes(&self) -> usize {
        self.levels.iter().map(SparseGrid::memory_bytes).sum()
    }

    /// The grid of ρ_ℓ (ρ_0 is the density).
    pub fn level_grid(&self, level: usize) -> &SparseGrid {
        if level == 0 {
            self.base
        } else {
            &self.levels[level - 1]
        }
    }

    /// ρ_ℓ(x) at a world point.
    #[inline]
    pub fn level_density(&self, level: usize, x: Vec3) -> f32 {
        self.level_grid(level).sample_world(x)
    }

    /// The distance from `x` along the unit direction `dir` over which ρ(·, δ') is zero for
    /// every δ' ≤ `delta` (0 if it may not be): the empty cell of the widest grid the blend at
    /// `delta` reads, whose support holds that of every narrower level.
    #[inline]
    pub fn empty_run(&self, x: Vec3, dir: Vec3, delta: f32) -> f32 {
        let u = (delta / self.h0).max(1.0).log2();
        let level = (u.ceil() as usize).min(self.levels.len());
        self.level_grid(level).empty_run(x, dir)
    }

    /// Eq. 7: ρ(x, δ) for filter width δ: the linear blend of ρ_ℓ−1 and ρ_ℓ for
    /// h_ℓ−1 ≤ δ ≤ h_ℓ; ρ_0 below h0, ρ_top above h_top.
    #[inline]
    pub fn density(&self, x: Vec3, delta: f32) -> f32 {
        let u = (delta / self.h0).max(1.0).log2();
        let top = self.levels.len() as f32;
        if u >= top {
            return self.level_density(self.levels.len(), x);
        }
        let l = u.floor() as usize; // h_l ≤ δ < h_l+1
        let f = (delta - self.h0 * (1u64 << l) as f32) / (self.h0 * (1u64 << l) as f32);
        let a = self.level_density(l, x);
        if f <= 0.0 {
            return a;
        }
        a + (self.level_density(l + 1, x) - a) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::local_index;

    /// `reduce_by_two`: ¼, ½, ¼ per axis at the input's index 2j, and the integral kept (each
    /// output voxel stands for 2³ input voxels).
    #[test]
    fn reduce_by_two_keeps_the_integral() {
        let t = crate::grid::GridTransform::uniform(0.5);
        let mut v = vec![0.0f32; BLOCK_VOXELS];
        v[local_index(IVec3::new(2, 2, 2))] = 1.0;
        v[local_index(IVec3::new(3, 4, 7))] = 2.0;
        let blocks = vec![(IVec3::ZERO, v), (IVec3::new(8, 0, 0), vec![0.5; BLOCK_VOXELS])];
        let input = SparseGrid::from_blocks("rho", 0.0, t, blocks);
        let out = reduce_by_two(&input, "rho_1".into());
        let (mut sum_in, mut sum_out) = (0.0f64, 0.0f64);
        input.for_each_voxel(|_, x| sum_in += x as f64);
        out.for_each_voxel(|_, x| sum_out += x as f64);
        assert!((sum_out * 8.0 - sum_in).abs() < 1e-4 * sum_in, "{sum_out} × 8 against {sum_in}");
        // The lone voxel at (2, 2, 2) is output (1, 1, 1)'s centre: ½³ of it.
        assert_eq!(out.value(IVec3::new(1, 1, 1)), 0.125);
        assert_eq!(out.transform().voxel_size(), Vec3::splat(1.0));
    }

    #[test]
    fn eq6_weights_sum_to_one() {
        // lgh.md §4 Eq. 6.
        let w = eq6_weights();
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-7);
        assert_eq!(w[13], 0.125);
        assert_eq!(w[0], 1.0 / 64.0);
    }
}
