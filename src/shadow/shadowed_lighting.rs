//! [`ShadowedLighting`]: the hierarchy query with every light's transmittance V_ℓ (lgh.md §3–4):
//! cube shadow maps for the levels from `map_from_level` up (few lights, long ranges), the cone
//! march through ρ(x, δ) below it (ranges of a few voxels, filter widths of a few voxels).

use std::ops::RangeInclusive;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::cell_escape::self_absorption;
use super::cone_march::cone_optical_depth;
use super::cube_shadow_map::{CubeShadowMap, MapLight, MapSettings};
use super::filtered_density::{FilterResolution, FilteredDensity};
use crate::grid::{DenseBrick, SparseGrid};
use crate::lgh::{blend, LightHierarchy, LightVisit, QueryParams, MAX_TOP_LEVEL};
use crate::lights::ball_radius;
use crate::medium::Medium;

/// Shadow settings (scene file `[lighting.shadows]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShadowSettings {
    /// Levels ≥ this one use precomputed cube shadow maps; finer levels march on the fly
    /// (default 31: none). The illumination cache's coarse lattices query the coarse levels at
    /// few points, so marching them is far cheaper than precomputing maps, at the same error and
    /// half the peak memory. Maps pay for placement `sample` and `lattice = 0`.
    pub map_from_level: usize,
    /// Texels per cube face edge (default 16).
    pub map_resolution: usize,
    /// Optical-depth samples along each map direction (default 48).
    pub depth_samples: usize,
    /// Shadow march step as a fraction of the filter width δ (default 1: finer steps give the
    /// same error, slower).
    pub step_factor: f32,
    /// Shadow maps: distance from the light, in units of h_ℓ, over which the filter width
    /// shrinks from h_ℓ to h0 (default 1; 0 marches unfiltered density): 0 leaks least but
    /// misses the cluster averaging that dense smoke needs, 2 leaks through a thin wall; 1 keeps
    /// both small.
    pub map_narrowing: f32,
    /// Storage of the filtered densities: `reduced` (default) or `full`.
    pub filter_resolution: FilterResolution,
    /// Disable shadows (transmittance 1) — for comparisons only.
    pub enabled: bool,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        ShadowSettings {
            map_from_level: MAX_TOP_LEVEL + 1,
            map_resolution: 16,
            depth_samples: 48,
            step_factor: 1.0,
            map_narrowing: 1.0,
            filter_resolution: FilterResolution::Reduced,
            enabled: true,
        }
    }
}

/// Shadow data of one level (for `pyrolight lights --shadows`).
#[derive(Debug, Clone, Serialize)]
pub struct ShadowLevelStats {
    pub level: usize,
    /// "map" (precomputed cube maps) or "march" (on the fly).
    pub method: &'static str,
    pub filtered_density_bytes: usize,
    pub shadow_map_bytes: usize,
    pub precompute_seconds: f64,
}

pub struct ShadowedLighting<'a> {
    hierarchy: &'a LightHierarchy,
    filtered: Option<FilteredDensity<'a>>,
    density_scale: f32,
    params: QueryParams,
    settings: ShadowSettings,
    maps: Vec<Vec<CubeShadowMap>>,
    stats: Vec<ShadowLevelStats>,
    /// The optical radius τ = σt·R of every first-level light's cell (R its ball radius, σt
    /// from the density filtered to the first level at the light), with shadows on. A receiver
    /// inside a first-level light's ball gets the ball rule times (1 − e^(−τ))/τ, what the
    /// cell's own extinction lets reach its centre (`cell_escape`); outside the ball the shadow
    /// march from the centre already attenuates through the cell. Thin cells (τ → 0) keep the
    /// ball rule. For the fire's lights and the secondary lights of multiple scattering alike,
    /// as for their twin (`ExactShadowedTwin`).
    cells: Option<Vec<f32>>,
    /// The filter width every marched shadow narrows to at its receiver (world units): h0, or
    /// the spacing of a coarse cache's grid ([`set_receiver_spacing`](Self::set_receiver_spacing)).
    receiver_width: f32,
}

/// Each level's shadow statistics before its maps are built: its method, the bytes and build
/// time of its filtered density (`filtered`; none at level 0, the density itself).
fn level_stats(top: usize, settings: &ShadowSettings, filtered: Option<&FilteredDensity<'_>>) -> Vec<ShadowLevelStats> {
    (0..=top)
        .map(|level| ShadowLevelStats {
            level,
            method: if level >= settings.map_from_level { "map" } else { "march" },
            filtered_density_bytes: filtered.filter(|_| level > 0).map_or(0, |f| f.level_grid(level).memory_bytes()),
            shadow_map_bytes: 0,
            precompute_seconds: filtered.filter(|_| level > 0).map_or(0.0, |f| f.stats()[level - 1].build_seconds),
        })
        .collect()
}

/// The optical radius τ = σt·R of every light of level `first` (R its ball radius, σt from the
/// density filtered to that level at the light; see `ShadowedLighting::cells`).
fn cell_depths(hierarchy: &LightHierarchy, fd: &FilteredDensity<'_>, first: usize, density_scale: f32) -> Vec<f32> {
    let lv = &hierarchy.levels()[first];
    let r = ball_radius(lv.spacing());
    let grid = fd.level_grid(first.min(fd.top_level()));
    lv.lights().par_iter().map(|l| grid.sample_world(l.position).max(0.0) * density_scale * r).collect()
}

/// What the shadow maps of every level read: the hierarchy, the filtered density and its scale,
/// the query, the top level, the α the maps reach as far as, the density's world bounds and
/// how each map is marched.
struct MapBuild<'b, 'a> {
    hierarchy: &'b LightHierarchy,
    fd: &'b FilteredDensity<'a>,
    density_scale: f32,
    params: QueryParams,
    top: usize,
    reach_alpha: f32,
    bounds: (Vec3, Vec3),
    map: MapSettings,
}

impl MapBuild<'_, '_> {
    /// The shadow maps of `level`'s lights, in parallel, each reaching as far as the level's
    /// blend support (at most the density's farthest corner, at least h_ℓ); `tick` per map.
    fn level_maps(&self, level: usize, tick: &(dyn Fn() + Sync)) -> Vec<CubeShadowMap> {
        let (params, top) = (self.params, self.top);
        let (lo, hi) = self.bounds;
        let lv = &self.hierarchy.levels()[level];
        let h = lv.spacing();
        let r = self.reach_alpha * h;
        let (_, support_hi) = blend::support(level, params.l_min.min(top), top, r);
        lv.lights()
            .par_iter()
            .map(|light| {
                let far = farthest_corner(light.position, lo, hi);
                let range = support_hi.min(far).max(h);
                let m = CubeShadowMap::build(
                    self.fd,
                    self.density_scale,
                    MapLight { origin: light.position, h_level: h, range },
                    self.map,
                );
                tick();
                m
            })
            .collect()
    }
}

impl<'a> ShadowedLighting<'a> {
    /// Filters the density and precomputes the shadow maps (in parallel over lights;
    /// `progress(done, total)` is called as maps complete).
    pub fn build(
        hierarchy: &'a LightHierarchy,
        medium: &Medium<'a>,
        params: QueryParams,
        settings: ShadowSettings,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Self {
        Self::build_reaching(hierarchy, medium, params, settings, params.alpha, progress)
    }

    /// [`build`](Self::build) with each level's shadow maps reaching as far as a query of
    /// accuracy knob `map_alpha` visits its lights (at least `params.alpha`): a surface queried
    /// with a larger α ([`query_near`](Self::query_near)) sees lights from farther away, and a
    /// map holds its edge value beyond its range.
    pub fn build_reaching(
        hierarchy: &'a LightHierarchy,
        medium: &Medium<'a>,
        params: QueryParams,
        settings: ShadowSettings,
        map_alpha: f32,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Self {
        let top = hierarchy.top_level();
        let density_scale = medium.settings.density_scale;
        let filtered = medium
            .density()
            .filter(|_| settings.enabled)
            .map(|d| FilteredDensity::build(d, top, settings.filter_resolution));
        let mut maps: Vec<Vec<CubeShadowMap>> = vec![Vec::new(); top + 1];
        let mut stats = level_stats(top, &settings, filtered.as_ref());
        if let (Some(fd), Some(density)) = (&filtered, medium.density()) {
            let build = MapBuild {
                hierarchy,
                fd,
                density_scale,
                params,
                top,
                reach_alpha: params.alpha.max(map_alpha),
                bounds: density.world_bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO)),
                map: MapSettings {
                    res: settings.map_resolution,
                    depth: settings.depth_samples,
                    narrowing: settings.map_narrowing,
                    step_factor: settings.step_factor,
                },
            };
            let total: usize = (settings.map_from_level..=top).map(|l| hierarchy.levels()[l].lights().len()).sum();
            let done = AtomicUsize::new(0);
            for level in settings.map_from_level..=top {
                let t = Instant::now();
                let level_maps = build.level_maps(level, &|| progress(done.fetch_add(1, Ordering::Relaxed) + 1, total));
                stats[level].shadow_map_bytes = level_maps.iter().map(CubeShadowMap::memory_bytes).sum();
                stats[level].precompute_seconds += t.elapsed().as_secs_f64();
                maps[level] = level_maps;
            }
        }
        // The first level's lights as cells that absorb their own light (see `cells`).
        let cells = filtered.as_ref().map(|fd| cell_depths(hierarchy, fd, params.l_min.min(top), density_scale));
        let receiver_width = filtered.as_ref().map_or(0.0, FilteredDensity::h0);
        ShadowedLighting { hierarchy, filtered, density_scale, params, settings, maps, stats, cells, receiver_width }
    }

    /// Receivers live on a grid of spacing `h` (world units), coarser than the voxels (a coarse
    /// cache, `lighting.coarse_cache`): the marched shadows narrow to h, not h0, at them (their
    /// values hold nothing finer), and read the filtered levels from the one h falls in — no
    /// march step or dense copy finer than the receivers. A spacing at or below h0 changes
    /// nothing.
    pub fn set_receiver_spacing(&mut self, h: f32) {
        if let Some(fd) = &self.filtered {
            self.receiver_width = h.max(fd.h0());
        }
    }

    /// The filtered level the marches end in at their receivers: ⌊log2(receiver width / h0)⌋.
    fn receiver_level(&self) -> usize {
        match &self.filtered {
            Some(fd) => ((self.receiver_width / fd.h0()).log2() + 1e-4).floor().max(0.0) as usize,
            None => 0,
        }
    }

    pub fn stats(&self) -> &[ShadowLevelStats] {
        &self.stats
    }
    pub fn hierarchy(&self) -> &'a LightHierarchy {
        self.hierarchy
    }
    pub fn params(&self) -> &QueryParams {
        &self.params
    }
    pub fn filtered(&self) -> Option<&FilteredDensity<'a>> {
        self.filtered.as_ref()
    }
    /// Bytes of filtered densities and shadow maps.
    pub fn memory_bytes(&self) -> usize {
        self.stats.iter().map(|s| s.filtered_density_bytes + s.shadow_map_bytes).sum()
    }

    /// Transmittance V_ℓ from a visited light to `x`, the marches reading filtered level ℓ
    /// from `bricks[ℓ]` where given (dense copies around `x`; the same values).
    #[inline]
    pub fn transmittance(&self, visit: &LightVisit<'_>, x: Vec3, bricks: &[Option<DenseBrick>]) -> f32 {
        let Some(fd) = &self.filtered else { return 1.0 };
        let tau = match self.maps[visit.level].get(visit.index) {
            Some(map) => map.optical_depth(x),
            None => {
                let h = self.hierarchy.levels()[visit.level].spacing();
                let (p, sf) = (visit.light.position, self.settings.step_factor);
                cone_optical_depth(fd, bricks, self.density_scale, p, x, h, self.receiver_width, sf)
            }
        };
        (-tau).exp()
    }

    /// The fluence per unit intensity of a visited light at `x` and its transmittance, as the
    /// query hands them out: the hierarchy's falloff (attenuated inside a first-level light's
    /// ball, see `cells`) and V_ℓ.
    #[inline]
    pub fn falloff_and_transmittance(
        &self,
        visit: &LightVisit<'_>,
        x: Vec3,
        bricks: &[Option<DenseBrick>],
    ) -> (f32, f32) {
        let t = self.transmittance(visit, x, bricks);
        match &self.cells {
            Some(cells)
                if visit.level == self.params.l_min.min(self.hierarchy.top_level())
                    && visit.distance <= ball_radius(self.hierarchy.levels()[visit.level].spacing()) =>
            {
                (visit.falloff * self_absorption(cells[visit.index]), t)
            }
            _ => (visit.falloff, t),
        }
    }

    /// Whether shadows are marched (not mapped) at `level` and through which filtered grids,
    /// by level (0…): the grids worth copying densely around receivers — the two finest a
    /// march reads near its receiver; `None` for the finer ones it never reads.
    pub fn marched_grids(&self, level: usize) -> Vec<Option<&SparseGrid>> {
        match &self.filtered {
            Some(fd) if level < self.settings.map_from_level => {
                let finest = self.receiver_level().min(level);
                (0..=(finest + 1).min(level).min(fd.top_level()))
                    .map(|l| (l >= finest).then(|| fd.level_grid(l)))
                    .collect()
            }
            _ => Vec::new(),
        }
    }

    /// Hands every contributing light, its blend weight and falloff (`LightVisit`) and its
    /// transmittance to `f`.
    #[inline]
    pub fn query(&self, x: Vec3, f: impl FnMut(&LightVisit<'_>, f32)) {
        self.query_levels(x, 0..=MAX_TOP_LEVEL, &[], f)
    }

    /// [`query`](Self::query) over the levels in `levels` only, the marches reading `bricks`.
    #[inline]
    pub fn query_levels(
        &self,
        x: Vec3,
        levels: RangeInclusive<usize>,
        bricks: &[Option<DenseBrick>],
        mut f: impl FnMut(&LightVisit<'_>, f32),
    ) {
        self.hierarchy.query_levels(&self.params, x, levels, |mut v| {
            let (falloff, t) = self.falloff_and_transmittance(&v, x, bricks);
            v.falloff = falloff;
            f(&v, t)
        });
    }

    /// [`query`](Self::query) for a receiver outside the smoke's voxels (a surface): each
    /// light's filtered shadow stops `near_cells` of its level's spacing short of `x` (at y, on
    /// the way to the light), and the last stretch y → x is marched exactly through `medium`'s
    /// own density — where a surface touches the smoke, the filtered density smears the smoke's
    /// edge over the cells around it (as the illumination cache's near shadow corrects for a
    /// voxel). `near_cells` 0: the filtered shadow all the way. The levels blend with accuracy
    /// knob `alpha` (the medium's own is [`params`](Self::params)'s).
    #[inline]
    pub fn query_near(
        &self,
        x: Vec3,
        medium: &crate::medium::Medium<'_>,
        near_cells: f32,
        alpha: f32,
        mut f: impl FnMut(&LightVisit<'_>, f32),
    ) {
        let params = QueryParams { alpha, ..self.params };
        let exact_near = near_cells > 0.0 && medium.density().is_some();
        self.hierarchy.query_levels(&params, x, 0..=MAX_TOP_LEVEL, |mut v| {
            if !exact_near {
                let (falloff, t) = self.falloff_and_transmittance(&v, x, &[]);
                v.falloff = falloff;
                return f(&v, t);
            }
            let near = near_cells * self.hierarchy.levels()[v.level].spacing();
            let to_light = v.light.position - x;
            let d = to_light.length();
            let (falloff, t) = if d > near && d > 0.0 {
                // Beyond the first level's ball (near ≥ 2 cells): the hierarchy's own falloff.
                let y = x + to_light * (near / d);
                (v.falloff, self.transmittance(&v, y, &[]) * medium.transmittance(x, y))
            } else {
                // Within the stretch: the exact transmittance all the way, and the plain
                // falloff (the march already crosses the light's own cell).
                (v.falloff, medium.transmittance(x, v.light.position))
            };
            v.falloff = falloff;
            f(&v, t)
        });
    }

    /// Shadowed illumination Σ B·I·falloff·V at `x` (fluence per RGB channel).
    pub fn illumination(&self, x: Vec3) -> Vec3 {
        let mut sum = Vec3::ZERO;
        self.query(x, |v, t| sum += v.light.intensity * (v.weight * v.falloff * t));
        sum
    }
}

fn farthest_corner(p: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    let far = Vec3::new(
        if (p.x - lo.x).abs() > (hi.x - p.x).abs() { lo.x } else { hi.x },
        if (p.y - lo.y).abs() > (hi.y - p.y).abs() { lo.y } else { hi.y },
        if (p.z - lo.z).abs() > (hi.z - p.z).abs() { lo.z } else { hi.z },
    );
    (far - p).length()
}
