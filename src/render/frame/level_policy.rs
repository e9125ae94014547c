//! [`LevelPolicy`]: which hierarchy levels light the medium — the first level the single
//! scattering uses (the levels cap raises it only through cells optically thin where the fire
//! is), the passes' first level, whether the first level sits on its lattice and whether the
//! cache moves to the density filtered to it (lgh.md §9). Lowered from the `[lighting]` keys
//! by the planner; the pipeline and the cost estimate ask it, never the keys.

use glam::Vec3;

use crate::lgh::LightHierarchy;
use crate::lights::PointLight;
use crate::medium::Medium;

/// The level keys of `[lighting]` a frame's lighting follows.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelPolicy {
    /// `lighting.l_min`: the first level the scene asks for.
    pub l_min: usize,
    /// `lighting.levels`: at most this many levels up to the fire's top light the medium.
    pub levels: usize,
    /// `lighting.top_level`: the hierarchy's top level; `None` from the emissive extent.
    pub top_level: Option<usize>,
    /// The shot's fire level (a `--frames` batch); `None` takes the frame's own.
    pub shot_fire_level: Option<usize>,
    /// The shot's fire optical depth per voxel (a `--frames` batch); `None` takes the frame's own.
    pub shot_fire_depth: Option<f32>,
    /// `lighting.first_on_lattice`.
    pub first_on_lattice: bool,
    /// `lighting.coarse_cache` with `lighting.lattice` > 0 (the cache's coarse grid needs lattices).
    pub coarse_cache: bool,
    /// The defaults' `l_min` and `levels`, and which of the two the scene changed (as
    /// `lighting.key = value`): a first level raised above the defaults' is warned with them.
    pub defaults: (usize, usize),
    pub changed: [Option<String>; 2],
}

impl LevelPolicy {
    /// The first level used on a hierarchy whose top level is `top` for a fire spanning
    /// `fire` levels: `l_min`, raised so that at most `levels` levels up to the fire's top are
    /// used (never above `top`).
    pub fn first_level(&self, fire: usize, top: usize) -> usize {
        first_level(self.l_min, self.levels, fire, top)
    }

    /// [`first_level`](Self::first_level) where the fire's voxels have optical depth
    /// `tau_fire` (σt·h0 where its light is born): `levels` raises the first level
    /// only as far as its cells stay optically thin where the fire is ([`thin_level`]).
    pub fn first_level_thin(&self, fire: usize, top: usize, tau_fire: f32) -> usize {
        let capped = self.first_level(fire, top);
        let l_min = self.l_min.min(top);
        capped.min(thin_level(tau_fire).max(l_min))
    }

    /// The passes' first level, given the single scattering's `first` on a hierarchy whose top
    /// level is `top`: `l_min_ms` raised by as many levels as `levels` raised `first` above
    /// `l_min` (the passes follow the fire as the single scattering does), never below `first`.
    pub fn first_level_ms(&self, l_min_ms: usize, first: usize, top: usize) -> usize {
        (l_min_ms + first.saturating_sub(self.l_min.min(top))).max(first)
    }

    /// The first level at the default `l_min` and `levels`, and the scene's keys among those two
    /// that differ from the defaults.
    pub fn first_level_at_defaults(&self, fire: usize, top: usize) -> (usize, Vec<String>) {
        let (l_min, levels) = self.defaults;
        (first_level(l_min, levels, fire, top), self.changed.iter().flatten().cloned().collect())
    }

    /// Whether the first level `first` (of a hierarchy whose top level is `top`) is evaluated
    /// on its lattice: one that `levels` raised above `l_min` sits at the resolution of the
    /// levels kept (`first_on_lattice`); an `l_min` the scene asks for stays at the voxels.
    pub fn first_on_its_lattice(&self, first: usize, top: usize) -> bool {
        self.first_on_lattice && first > self.l_min.min(top)
    }

    /// Whether the illumination cache and the passes live on the density filtered to the first
    /// level (`coarse_cache`): a first level ≥ 2 on its lattice lights the medium no finer than h_ℓ.
    pub fn coarse_cache_applies(&self, first: usize, top: usize) -> bool {
        self.coarse_cache && first >= 2 && self.first_on_its_lattice(first, top)
    }

    /// The fire's optical depth per voxel: the shot's when a batch fixed it, else that of the
    /// level-0 `lights` in `medium` ([`fire_optical_depth`]).
    pub fn fire_depth(&self, lights: &[PointLight], medium: &Medium<'_>, h0: f32, luminance: Vec3) -> f32 {
        self.shot_fire_depth.unwrap_or_else(|| fire_optical_depth(lights, medium, h0, luminance))
    }

    /// The fire's top level: the shot's when a batch fixed it, else that of the level-0
    /// `lights` (voxel size `h0`; [`LightHierarchy::fire_top_level`]).
    pub fn fire_level(&self, lights: &[PointLight], h0: f32, luminance: Vec3) -> usize {
        self.shot_fire_level.unwrap_or_else(|| LightHierarchy::fire_top_level(lights, h0, luminance))
    }
}

/// A coarse light stands at the centre of a cell for light born all over it: its light leaves
/// the cell as from the centre, where the cell's emission, spread uniformly, would leave with
/// sinh(τ/2)/(τ/2) as much (a slab of optical depth τ along the ray), 1 + τ²/24 to second order.
/// A cell is thin while that error stays within 1%: τ ≤ √0.24 ≈ 0.5.
pub const THIN_CELL_DEPTH: f32 = 0.5;

/// Lights per run of [`fire_optical_depth`]'s sum (fixed, so the sum does not depend on the
/// threads).
const DEPTH_RUN: usize = 1 << 16;

/// The fire's optical depth per voxel: σt·h0 where its light is born, as the root mean
/// square over the level-0 `lights` weighted by their luminance (the point-in-cell error of a
/// coarse light grows as the square of its cell's depth, so the mean of the square). 0 without
/// a density. Summed per fixed run of lights, then the runs in order: the same on any number
/// of threads.
pub fn fire_optical_depth(lights: &[PointLight], medium: &Medium<'_>, h0: f32, luminance: Vec3) -> f32 {
    use rayon::prelude::*;
    if medium.density().is_none() {
        return 0.0;
    }
    let runs: Vec<(f64, f64)> = lights
        .par_chunks(DEPTH_RUN)
        .map(|run| {
            run.iter().fold((0.0f64, 0.0f64), |(weighted, total), l| {
                let y = l.intensity.dot(luminance).max(0.0) as f64;
                let tau = (medium.sigma_t(l.position) * h0) as f64;
                (weighted + y * tau * tau, total + y)
            })
        })
        .collect();
    let (weighted, total) = runs.iter().fold((0.0, 0.0), |(w, t), r| (w + r.0, t + r.1));
    if total > 0.0 {
        (weighted / total).sqrt() as f32
    } else {
        0.0
    }
}

/// The coarsest level whose cells, 2^ℓ voxels wide, stay optically thin ([`THIN_CELL_DEPTH`])
/// for voxels of optical depth `tau_voxel`; unbounded (`usize::MAX`) in empty space.
pub fn thin_level(tau_voxel: f32) -> usize {
    if !(tau_voxel > 0.0) {
        return usize::MAX;
    }
    let ratio = THIN_CELL_DEPTH / tau_voxel;
    if ratio < 1.0 {
        0
    } else {
        ratio.log2().floor().min(63.0) as usize
    }
}

/// `l_min` raised so that at most `levels` levels up to the fire's top `fire` light the medium,
/// never above `top`.
fn first_level(l_min: usize, levels: usize, fire: usize, top: usize) -> usize {
    l_min.max((fire.min(top) + 1).saturating_sub(levels.max(1))).min(top)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(l_min: usize, levels: usize) -> LevelPolicy {
        LevelPolicy {
            l_min,
            levels,
            top_level: None,
            shot_fire_level: None,
            shot_fire_depth: None,
            first_on_lattice: true,
            coarse_cache: true,
            defaults: (0, 6),
            changed: [None, None],
        }
    }

    #[test]
    fn levels_raise_the_first_level_only_on_deep_hierarchies() {
        let mut l = policy(0, 6);
        // The defaults' 6 levels: res-64 (top 4) and res-128 (top 5) keep level 0, res-256 (top 6) starts at 1.
        let f = |l: &LevelPolicy, top| l.first_level(top, top);
        assert_eq!((f(&l, 4), f(&l, 5), f(&l, 6), f(&l, 8)), (0, 0, 1, 3));
        // A top level raised above the fire's (a shot, `top_level`, a stray voxel) keeps the
        // fire's first level.
        assert_eq!((l.first_level(4, 10), l.first_level(6, 30), l.first_level(8, 8)), (0, 1, 3));
        l.l_min = 2;
        assert_eq!((f(&l, 5), f(&l, 8), f(&l, 1)), (2, 3, 1));
        assert_eq!(l.first_level(4, 10), 2);
        l.levels = 0;
        assert_eq!(f(&l, 3), 3, "at least the top level");
        assert_eq!(l.first_level(3, 5), 3, "at least the fire's top level");
    }

    /// A cell of optical depth τ lit from its centre errs sinh(τ/2)/(τ/2) − 1 against its
    /// emission spread through it; within 1% to τ = 0.5 ([`THIN_CELL_DEPTH`]).
    #[test]
    fn a_cell_is_thin_while_the_point_in_cell_error_is_within_a_per_cent() {
        let error = |tau: f32| (0.5 * tau).sinh() / (0.5 * tau) - 1.0;
        assert!(error(THIN_CELL_DEPTH) <= 0.0105 && error(1.0) > 0.04, "{} {}", error(0.5), error(1.0));
        // Level ℓ's cells are 2^ℓ voxels wide: the coarsest with 2^ℓ·τ ≤ 0.5.
        assert_eq!([0.01, 0.1, 0.25, 0.26, 0.5, 0.51, 3.0].map(thin_level), [5, 2, 1, 0, 0, 0, 0]);
        assert_eq!((thin_level(0.0), thin_level(f32::NAN)), (usize::MAX, usize::MAX));
    }

    #[test]
    fn the_cap_raises_the_first_level_only_through_thin_cells() {
        let l = policy(0, 6);
        // res-256 (fire top 6): the cap's level 1 in thin smoke, level 0 where two voxels are thick.
        assert_eq!((l.first_level_thin(6, 6, 0.05), l.first_level_thin(6, 6, 0.3)), (1, 0));
        // Fire top 8 (cap: level 3): as far as the cells stay thin.
        assert_eq!([0.01, 0.1, 0.2, 1.0].map(|t| l.first_level_thin(8, 8, t)), [3, 2, 1, 0]);
        // An l_min the scene asks for is kept however thick the cells.
        let asked = policy(2, 6);
        assert_eq!((asked.first_level_thin(8, 8, 1.0), asked.first_level_thin(5, 5, 0.01)), (2, 2));
    }

    #[test]
    fn the_passes_first_level_rises_with_the_single_scatterings() {
        let mut l = policy(0, 6);
        let mut l_min_ms = 1;
        // res-64 … res-256 ×4 (fire tops 4 … 8; first levels 0, 0, 1, 2, 3): the passes' first
        // level keeps its offset of one above it.
        let ms = |l: &LevelPolicy, l_min_ms, fire: usize| l.first_level_ms(l_min_ms, l.first_level(fire, fire), fire);
        assert_eq!([4, 5, 6, 7, 8].map(|f| ms(&l, l_min_ms, f)), [1, 1, 2, 3, 4]);
        // A top level raised above the fire's keeps the fire's passes.
        assert_eq!(l.first_level_ms(l_min_ms, l.first_level(6, 12), 12), 2);
        // An l_min the scene asks for is not a raise; the passes are never finer than it, and
        // `levels` raises them with it (fire 10: first level 5, the passes there too).
        l.l_min = 3;
        assert_eq!((ms(&l, l_min_ms, 5), ms(&l, l_min_ms, 8), ms(&l, l_min_ms, 10)), (3, 3, 5));
        l.l_min = 0;
        l_min_ms = 0;
        assert_eq!([5, 6, 8].map(|f| ms(&l, l_min_ms, f)), [0, 1, 3]);
    }

    /// A fire spanning 5 levels: the defaults start at 0 (6 levels), `levels` 4 at 2, and the
    /// changed key is named.
    #[test]
    fn the_defaults_first_level_names_the_changed_keys() {
        let raised = LevelPolicy { changed: [None, Some("lighting.levels = 4".into())], ..policy(0, 4) };
        assert_eq!(raised.first_level(5, 5), 2);
        assert_eq!(raised.first_level_at_defaults(5, 5), (0, vec!["lighting.levels = 4".to_string()]));
        assert_eq!(policy(0, 6).first_level_at_defaults(5, 5), (0, vec![]));
    }

    /// Only a raised first level of 2 or more moves the cache to the filtered density.
    #[test]
    fn the_coarse_cache_needs_a_raised_first_level_of_two() {
        let p = policy(0, 6);
        assert!(!p.coarse_cache_applies(1, 8));
        assert!(p.coarse_cache_applies(2, 8));
        assert!(!policy(2, 6).coarse_cache_applies(2, 8), "an l_min the scene asks for stays at the voxels");
        assert!(!LevelPolicy { coarse_cache: false, ..p }.coarse_cache_applies(3, 8));
    }
}
