//! [`LatticePlan`]: where the illumination cache evaluates each hierarchy level. A level-ℓ
//! contribution is band-limited at h_ℓ (its lights are spaced h_ℓ and used only beyond r_ℓ/2,
//! its shadows start in density filtered at h_ℓ), so it is evaluated on a lattice of spacing
//! `fraction`·h_ℓ of the density grid's voxels and interpolated trilinearly to the voxels; the
//! fine levels, whose spacing rounds to one voxel, are evaluated at every voxel. Owns only this
//! choice; the evaluation is `IlluminationCache`'s.

use std::ops::RangeInclusive;

/// Levels evaluated on one lattice.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LatticeGroup {
    /// Lattice spacing in voxels of the density grid (a power of two, ≥ 1).
    pub spacing: i32,
    pub levels: RangeInclusive<usize>,
}

/// The groups of a hierarchy, finest first; together they cover every level once.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticePlan {
    pub groups: Vec<LatticeGroup>,
    /// σt per unit density when the coarse lattices leave the receiver's last stretch of
    /// each shadow to the voxels (`lighting.near_shadow`); `None` interpolates whole shadows.
    pub near_shadow: Option<f32>,
    /// Near thin, optically thick sheets the coarse levels are evaluated at the voxels
    /// themselves instead of interpolated (`lighting.refine_depth`); `None` interpolates
    /// everywhere.
    pub refine: Option<Refinement>,
}

/// Where the coarse lattices give way to the voxels (`lighting.refine_depth`). A sheet of
/// smoke a few voxels thin and optically thick (`depth` or more above the density on both
/// sides) casts a shadow that changes within a voxel; a coarse lattice interpolates light from
/// corners on the sheet's lit side to the voxels behind it, and the near shadow's stretch and
/// the corners' shadows leave a gap between them where the sheet may lie, so thin smoke behind
/// it is lit through it. Within one lattice cell of such a sheet, the thin voxels evaluate the
/// coarse levels themselves (shadows marched from each light to the voxel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refinement {
    /// Optical depth σt·h by which a sheet stands above its sides before the voxels take over
    /// (unitless, > 0): in part from `depth`, in full from twice it.
    pub depth: f32,
    /// σt per unit density (the volume's density scale).
    pub sigma_t_per_density: f32,
}

impl Refinement {
    /// The share of a voxel's value its coarse levels evaluate at the voxel itself, near a
    /// sheet of optical depth `sheet` (σt·h above its sides) for a voxel of optical depth `own`
    /// across itself: rising linearly from 0 at `depth` to 1 at twice it, and only for voxels
    /// thin enough to be seen through (in full up to `depth`/4, none from `depth`/2; the
    /// sheet's own voxels keep the interpolation). Continuous in both, so a sheet thickening
    /// from frame to frame does not pop.
    #[inline]
    pub fn weight(&self, sheet: f32, own: f32) -> f32 {
        (sheet / self.depth - 1.0).clamp(0.0, 1.0) * (2.0 - 4.0 * own / self.depth).clamp(0.0, 1.0)
    }
}

/// Coarsest lattice spacing, in voxels: beyond it the lattice saves nothing measurable.
pub const MAX_LATTICE_SPACING: i32 = 64;

/// Lattice spacing in voxels for a level of spacing `h_level` on a grid of voxel size
/// `h_voxel`: the largest power of two ≤ `fraction`·h_level/h_voxel, at least 1 (at most
/// [`MAX_LATTICE_SPACING`]). `fraction` 0 evaluates every level at every voxel.
pub fn lattice_spacing(h_level: f32, h_voxel: f32, fraction: f32) -> i32 {
    let s = fraction * h_level / h_voxel;
    if !(s >= 2.0) {
        return 1;
    }
    let p = s.log2().floor().min(MAX_LATTICE_SPACING.ilog2() as f32) as u32;
    // Guard the rounding of log2 at exact powers of two.
    let mut v = 1i32 << p;
    if ((v * 2) as f32) <= s && v < MAX_LATTICE_SPACING {
        v *= 2;
    }
    v
}

/// The lattice spacing of each level as a fraction of its own spacing: `fraction`
/// (`lighting.lattice`), and `top` × `fraction` from level `far` up (`lighting.top_lattice`,
/// from the fire's top level). The fire's top level lights the far field beyond the fire, and
/// its blend weight rises from 0 at h to 1 at 2h (the hierarchy's top never falls), so on a
/// lattice of spacing h the whole rise lies within one cell and the light interpolated there
/// sags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeFractions {
    pub fraction: f32,
    pub top: f32,
    pub far: usize,
}

impl LatticeFractions {
    /// Every level at `fraction` of its spacing.
    pub fn uniform(fraction: f32) -> Self {
        LatticeFractions { fraction, top: 1.0, far: usize::MAX }
    }
}

impl LatticePlan {
    /// Every level at every voxel (the reference, or `fraction` 0).
    pub fn per_voxel(levels: RangeInclusive<usize>) -> Self {
        LatticePlan { groups: vec![LatticeGroup { spacing: 1, levels }], near_shadow: None, refine: None }
    }

    /// Groups levels `levels` (level ℓ of spacing h0·2^ℓ) by their lattice spacing. The first
    /// level reaches down to distance 0 (the ball rule near its lights): it varies at the
    /// voxels, so it is always evaluated there. The lattices' spacings are `f`'s.
    pub fn new(levels: RangeInclusive<usize>, h0: f32, h_voxel: f32, f: LatticeFractions, near: Option<f32>) -> Self {
        Self::grouped(levels, h0, h_voxel, f, near, true)
    }

    /// [`new`](Self::new) with the first level on the lattice of its own spacing too — what
    /// the multiple-scattering passes use (their light is smooth), and the fire's lights when
    /// `lighting.levels` raised their first level. It differs from `new` only when the first
    /// level's spacing rounds to two voxels or more.
    pub fn smooth(
        levels: RangeInclusive<usize>,
        h0: f32,
        h_voxel: f32,
        f: LatticeFractions,
        near: Option<f32>,
    ) -> Self {
        Self::grouped(levels, h0, h_voxel, f, near, false)
    }

    /// This plan with `lighting.refine_depth`'s refinement (`None`: off).
    pub fn refined(self, refine: Option<Refinement>) -> Self {
        LatticePlan { refine, ..self }
    }

    fn grouped(
        levels: RangeInclusive<usize>,
        h0: f32,
        h_voxel: f32,
        LatticeFractions { fraction, top, far }: LatticeFractions,
        near_shadow: Option<f32>,
        first_at_voxels: bool,
    ) -> Self {
        let mut groups: Vec<LatticeGroup> = Vec::new();
        let first = *levels.start();
        for level in levels {
            let spacing = if level == first && first_at_voxels {
                1
            } else {
                let f = if level >= far && level > first { fraction * top } else { fraction };
                lattice_spacing(h0 * (1u64 << level) as f32, h_voxel, f)
            };
            match groups.last_mut() {
                Some(g) if g.spacing == spacing => g.levels = *g.levels.start()..=level,
                _ => groups.push(LatticeGroup { spacing, levels: level..=level }),
            }
        }
        LatticePlan { groups, near_shadow, refine: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each group's spacing and levels, finest first.
    fn spacings_of(p: &LatticePlan) -> Vec<(i32, RangeInclusive<usize>)> {
        p.groups.iter().map(|g| (g.spacing, g.levels.clone())).collect()
    }

    /// The fire's top level and those above on lattices of half their spacing share the level
    /// below's lattice; the first level stays at the voxels even when it is the fire's top.
    #[test]
    fn the_top_level_takes_the_lattice_of_the_level_below() {
        let h = 1.0;
        let p = LatticePlan::new(0..=4, h, h, LatticeFractions { fraction: 1.0, top: 0.5, far: 4 }, None);
        let spacings = spacings_of(&p);
        assert_eq!(spacings, vec![(1, 0..=0), (2, 1..=1), (4, 2..=2), (8, 3..=4)]);
        assert_eq!(
            LatticePlan::new(0..=4, h, h, LatticeFractions { fraction: 1.0, top: 1.0, far: 4 }, None)
                .groups
                .last()
                .unwrap()
                .spacing,
            16
        );
        // From the fire's top level (3) up, below the hierarchy's top (5).
        let p = LatticePlan::new(0..=5, h, h, LatticeFractions { fraction: 1.0, top: 0.5, far: 3 }, None);
        let spacings = spacings_of(&p);
        assert_eq!(spacings, vec![(1, 0..=0), (2, 1..=1), (4, 2..=3), (8, 4..=4), (16, 5..=5)]);
        assert_eq!(
            LatticePlan::new(3..=3, h, h, LatticeFractions { fraction: 1.0, top: 0.5, far: 3 }, None).groups,
            vec![LatticeGroup { spacing: 1, levels: 3..=3 }]
        );
        // Every voxel stays every voxel.
        assert_eq!(
            LatticePlan::new(0..=4, h, h, LatticeFractions { fraction: 0.0, top: 0.5, far: 4 }, None),
            LatticePlan::per_voxel(0..=4)
        );
    }

    #[test]
    fn refinement_takes_over_from_its_depth_and_only_for_thin_voxels() {
        let r = Refinement { depth: 2.0, sigma_t_per_density: 1.0 };
        // Below the depth nothing, in full from twice it, linear between.
        assert_eq!(r.weight(2.0, 0.0), 0.0);
        assert_eq!(r.weight(4.0, 0.0), 1.0);
        assert_eq!(r.weight(40.0, 0.0), 1.0);
        assert!((r.weight(3.0, 0.0) - 0.5).abs() < 1e-6);
        // The receiver: in full up to depth/4, none from depth/2.
        assert_eq!(r.weight(4.0, 0.5), 1.0);
        assert!((r.weight(4.0, 0.75) - 0.5).abs() < 1e-6);
        assert_eq!(r.weight(4.0, 1.0), 0.0);
    }

    #[test]
    fn spacing_is_the_power_of_two_below_the_fraction_of_the_level() {
        let h = 0.03125;
        assert_eq!(lattice_spacing(h, h, 0.5), 1);
        assert_eq!(lattice_spacing(2.0 * h, h, 0.5), 1);
        assert_eq!(lattice_spacing(4.0 * h, h, 0.5), 2);
        assert_eq!(lattice_spacing(8.0 * h, h, 0.5), 4);
        assert_eq!(lattice_spacing(8.0 * h, h, 1.0), 8);
        assert_eq!(lattice_spacing(12.0 * h, h, 1.0), 8);
        assert_eq!(lattice_spacing(1e6 * h, h, 1.0), MAX_LATTICE_SPACING);
        assert_eq!(lattice_spacing(1e6 * h, h, 0.0), 1);
        assert_eq!(lattice_spacing(f32::NAN, h, 1.0), 1);
        // Emission voxels twice the density voxels: level 0 already spans two density voxels.
        assert_eq!(lattice_spacing(2.0 * h, h, 1.0), 2);
    }

    #[test]
    fn groups_cover_every_level_once_finest_first() {
        let h = 0.03125;
        let p = LatticePlan::new(0..=5, h, h, LatticeFractions::uniform(0.5), None);
        assert_eq!(
            p.groups,
            vec![
                LatticeGroup { spacing: 1, levels: 0..=1 },
                LatticeGroup { spacing: 2, levels: 2..=2 },
                LatticeGroup { spacing: 4, levels: 3..=3 },
                LatticeGroup { spacing: 8, levels: 4..=4 },
                LatticeGroup { spacing: 16, levels: 5..=5 },
            ]
        );
        assert_eq!(p.near_shadow, None);
        assert_eq!(LatticePlan::new(2..=5, h, h, LatticeFractions::uniform(0.0), None), LatticePlan::per_voxel(2..=5));
    }

    #[test]
    fn the_smooth_plan_puts_the_first_level_on_its_lattice_too() {
        let h = 0.03125;
        // Level 0 stays at the voxels at lattice 1 (spacing 1 rounds to 1).
        assert_eq!(
            LatticePlan::smooth(0..=4, h, h, LatticeFractions::uniform(1.0), None),
            LatticePlan::new(0..=4, h, h, LatticeFractions::uniform(1.0), None)
        );
        let p = LatticePlan::smooth(2..=5, h, h, LatticeFractions::uniform(1.0), None);
        let spacings = spacings_of(&p);
        assert_eq!(spacings, vec![(4, 2..=2), (8, 3..=3), (16, 4..=4), (32, 5..=5)]);
        // Level 1 first (l_min 1 on a grid whose level 0 is one voxel): a lattice of 2 voxels.
        assert_eq!(
            LatticePlan::smooth(1..=3, h, h, LatticeFractions::uniform(1.0), None).groups[0],
            LatticeGroup { spacing: 2, levels: 1..=1 }
        );
        // Merged with the next group when their spacings agree (lattice 0: every voxel).
        assert_eq!(
            LatticePlan::smooth(2..=5, h, h, LatticeFractions::uniform(0.0), None),
            LatticePlan::per_voxel(2..=5)
        );
    }
}
