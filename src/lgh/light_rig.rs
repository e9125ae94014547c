//! [`LightRig`]: the fire of a shot as a fixed set of lights another renderer can light a set
//! with — the lights of one hierarchy level (lgh.md §2), each keyed by its vertex on that
//! level's lattice, so that a light keeps its identity from frame to frame and its position
//! and intensity can be interpolated between them. The level is the finest whose lights, over
//! all the frames, number at most the rig's budget. Eq. 1's weights sum to 1, so every level
//! holds the fire's whole intensity: the rig emits the fire's power. Knows nothing of files or
//! of the smoke (the caller may scale each light's intensity, [`RigLevels::scale_intensities`]).

use glam::{IVec3, Vec3};

use super::hierarchy::{HierarchySettings, LightHierarchy, MAX_TOP_LEVEL};
use crate::lights::{ball_radius, PointLight};

/// Levels above a frame's natural top level a rig may take ([`RigLevels::new`]).
pub const RIG_LEVELS_ABOVE_TOP: usize = 4;

/// One frame's candidate rig levels: the vertex lights of every level whose light count fits
/// the budget.
#[derive(Debug, Clone)]
pub struct RigLevels {
    pub frame: i64,
    /// Level ℓ's vertex lights, or `None` where the level has more lights than the budget.
    levels: Vec<Option<Vec<(IVec3, PointLight)>>>,
    /// Σ of the level-0 intensities, each channel clamped at 0 (W/sr per RGB channel).
    pub total_intensity: Vec3,
}

impl RigLevels {
    /// The levels of `level0` (voxel size `h0`, lattices of `settings`) that fit `max_lights`,
    /// from level 0 to [`RIG_LEVELS_ABOVE_TOP`] above the frame's natural top level (where its
    /// fire spans at most two cells; a moving fire's union of vertices over the shot may still
    /// shrink above it); a frame without fire has every level, empty. A light cannot emit a
    /// negative power: each voxel's negative channels (Cycles' blackbody fit dips below 0 in
    /// blue at low temperatures) are clamped to 0 first, so every rig light is non-negative and
    /// the rig still sums to the fire.
    /// The lights are clamped in place (no copy of a frame's lights is made).
    pub fn new(
        frame: i64,
        mut level0: Vec<PointLight>,
        h0: f32,
        settings: &HierarchySettings,
        max_lights: usize,
    ) -> Self {
        for l in &mut level0 {
            l.intensity = l.intensity.max(Vec3::ZERO);
        }
        let level0 = &level0[..];
        let total_intensity = level0.iter().fold(glam::DVec3::ZERO, |s, l| s + l.intensity.as_dvec3()).as_vec3();
        if level0.is_empty() {
            return RigLevels { frame, levels: vec![Some(Vec::new()); MAX_TOP_LEVEL + 1], total_intensity };
        }
        let last = (LightHierarchy::natural_top_level(level0, h0) + RIG_LEVELS_ABOVE_TOP).min(MAX_TOP_LEVEL);
        let levels = (0..=last)
            .map(|level| {
                // Level 0 fits only if the fire has that few voxels.
                let fits = level > 0 || level0.len() <= max_lights;
                fits.then(|| LightHierarchy::vertex_lights(level0, level, h0, settings))
                    .filter(|l| l.len() <= max_lights)
            })
            .collect();
        RigLevels { frame, levels, total_intensity }
    }

    /// Multiplies each candidate light's intensity by `factor(level, position)` (the smoke's
    /// shadowing toward the outside, for example).
    pub fn scale_intensities(&mut self, factor: &(dyn Fn(usize, Vec3) -> f32 + Sync)) {
        use rayon::prelude::*;
        for (level, lights) in self.levels.iter_mut().enumerate() {
            if let Some(lights) = lights {
                lights.par_iter_mut().for_each(|(_, l)| l.intensity *= factor(level, l.position));
            }
        }
    }
}

/// One light of the rig in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSample {
    /// World position (the luminance-weighted centre of what it gathers).
    pub position: Vec3,
    /// Radiant intensity per RGB channel (W/sr).
    pub intensity: Vec3,
}

/// One light of the rig over the shot.
#[derive(Debug, Clone)]
pub struct RigLight {
    /// Its vertex on the level's lattice.
    pub vertex: IVec3,
    /// One per frame of the rig (`None`: not lit in that frame).
    pub samples: Vec<Option<RigSample>>,
}

/// The rig of a shot.
#[derive(Debug, Clone)]
pub struct LightRig {
    pub level: usize,
    /// The level's lattice spacing (world units).
    pub spacing: f32,
    /// The radius of each light: the ball of the volume of one cell (lgh.md §1).
    pub radius: f32,
    pub frames: Vec<i64>,
    pub lights: Vec<RigLight>,
    /// The fire's level-0 intensity per frame (the rig's intensities sum to it, unshadowed).
    pub total_intensity: Vec<Vec3>,
}

impl LightRig {
    /// The rig of the finest level at which every frame's lights fit and the union of their
    /// vertices over the frames numbers at most `max_lights`. `Err` names the smallest union
    /// found when no level fits (a fire that moves further than the budget allows).
    pub fn assemble(frames: &[RigLevels], h0: f32, max_lights: usize) -> Result<LightRig, String> {
        let depth = frames.iter().map(|f| f.levels.len()).max().unwrap_or(0);
        let mut smallest = usize::MAX;
        for level in 0..depth {
            let per_frame: Option<Vec<&Vec<(IVec3, PointLight)>>> =
                frames.iter().map(|f| f.levels.get(level).and_then(Option::as_ref)).collect();
            let Some(per_frame) = per_frame else { continue };
            let mut vertices: Vec<IVec3> = per_frame.iter().flat_map(|ls| ls.iter().map(|(k, _)| *k)).collect();
            vertices.sort_by_key(|k| (k.x, k.y, k.z));
            vertices.dedup();
            smallest = smallest.min(vertices.len());
            if vertices.len() > max_lights {
                continue;
            }
            let spacing = h0 * (1u64 << level) as f32;
            let lights = vertices
                .iter()
                .map(|&vertex| RigLight {
                    vertex,
                    samples: per_frame
                        .iter()
                        .map(|ls| {
                            ls.binary_search_by_key(&(vertex.x, vertex.y, vertex.z), |(k, _)| (k.x, k.y, k.z))
                                .ok()
                                .map(|i| RigSample { position: ls[i].1.position, intensity: ls[i].1.intensity })
                        })
                        .collect(),
                })
                .collect();
            return Ok(LightRig {
                level,
                spacing,
                radius: ball_radius(spacing),
                frames: frames.iter().map(|f| f.frame).collect(),
                lights,
                total_intensity: frames.iter().map(|f| f.total_intensity).collect(),
            });
        }
        Err(if smallest == usize::MAX {
            format!("no level has at most {max_lights} lights")
        } else {
            format!("no level fits: the fewest lights a level has over the frames is {smallest}, above {max_lights}")
        })
    }

    /// Σ of the rig's intensities in frame `i` (W/sr per channel).
    pub fn intensity_in_frame(&self, i: usize) -> Vec3 {
        self.lights.iter().filter_map(|l| l.samples[i]).fold(Vec3::ZERO, |s, x| s + x.intensity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fire(offset: Vec3) -> Vec<PointLight> {
        let mut lights = Vec::new();
        for i in 0..12 {
            for j in 0..9 {
                for k in 0..7 {
                    let p = offset + Vec3::new(i as f32, j as f32, k as f32) * 0.1;
                    let hot = 1.0 + (i * j + k) as f32 * 0.05;
                    lights.push(PointLight { position: p, intensity: Vec3::new(hot, 0.5 * hot, 0.1 * hot) });
                }
            }
        }
        lights
    }

    #[test]
    fn the_rig_keeps_the_fires_intensity_and_fits_its_budget() {
        let settings = HierarchySettings::default();
        let frames: Vec<RigLevels> =
            (0..3).map(|f| RigLevels::new(f, fire(Vec3::new(0.05 * f as f32, 0.0, 0.0)), 0.1, &settings, 64)).collect();
        let rig = LightRig::assemble(&frames, 0.1, 64).unwrap();
        assert!(rig.lights.len() <= 64 && rig.lights.len() > 8, "{} lights", rig.lights.len());
        // The finest fitting level: the one below holds more than 64 lights in some frame.
        let finer = LightRig::assemble(&frames, 0.1, rig.lights.len() - 1).unwrap();
        assert!(finer.level > rig.level);
        // Eq. 1's weights sum to 1: every frame's rig holds the fire's intensity.
        for (i, f) in frames.iter().enumerate() {
            let (rig_i, fire_i) = (rig.intensity_in_frame(i), f.total_intensity);
            assert!(((rig_i - fire_i) / fire_i).abs().max_element() < 1e-5, "frame {i}: {rig_i} vs {fire_i}");
        }
        // A light keyed by its vertex moves with the fire between frames, by less than a cell.
        let both = rig.lights.iter().find(|l| l.samples[0].is_some() && l.samples[1].is_some()).unwrap();
        let d = both.samples[1].unwrap().position - both.samples[0].unwrap().position;
        assert!(d.length() < rig.spacing, "{d}");
        assert_eq!(rig.radius, ball_radius(rig.spacing));
    }

    #[test]
    fn a_shot_that_starts_before_ignition_still_finds_its_level() {
        let settings = HierarchySettings::default();
        // Eq. 1 spreads a fire over at least a cell's 8 vertices: 8 is the smallest budget.
        let frames =
            [RigLevels::new(0, Vec::new(), 0.1, &settings, 8), RigLevels::new(1, fire(Vec3::ZERO), 0.1, &settings, 8)];
        let rig = LightRig::assemble(&frames, 0.1, 8).unwrap();
        assert!(rig.lights.len() <= 8 && !rig.lights.is_empty());
        assert!(rig.lights.iter().all(|l| l.samples[0].is_none() && l.samples[1].is_some()), "dark, then lit");
        assert_eq!(rig.intensity_in_frame(0), Vec3::ZERO);
    }

    #[test]
    fn shadowing_scales_the_candidates_and_an_impossible_budget_is_an_error() {
        let settings = HierarchySettings::default();
        let mut frame = RigLevels::new(0, fire(Vec3::ZERO), 0.1, &settings, 16);
        frame.scale_intensities(&|_, _| 0.5);
        let rig = LightRig::assemble(std::slice::from_ref(&frame), 0.1, 16).unwrap();
        let half = rig.intensity_in_frame(0) / frame.total_intensity;
        assert!((half - Vec3::splat(0.5)).abs().max_element() < 1e-5, "{half}");
        assert!(LightRig::assemble(std::slice::from_ref(&frame), 0.1, 0).is_err());
    }
}
