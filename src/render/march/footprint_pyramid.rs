//! [`FootprintPyramid`]: what the camera march integrates, pre-filtered for pixels larger than
//! the cache's voxels (`render.footprint_filter`). Level k holds, on a grid of spacing 2^k
//! voxels, the density ρ, the emission ε (RGB) and the in-scattered sources ρ·Ls and ρ·Lms
//! (RGB each: the cached single and multiple scattering per unit σs, F/(4π), times the density),
//! each reduced from the level below by ¼, ½, ¼ per axis ([`reduce_by_two`]), so the integral of
//! every field is kept and the products are filtered as the march multiplies them, not their
//! factors (filtering the temperature, or the density apart from the light, would not keep the
//! image's energy). A ray whose pixel covers P voxels where it enters the volume reads level
//! ⌊log2 P − 2 + bias⌋: the pyramid's kernel and the trilinear read span about 2^(k+1) voxels,
//! at most half the pixel (a span of the whole pixel, ⌊log2 P − 1⌋, blurred the image beyond its
//! pixels: measured in `docs/keys.md`, `render.footprint_filter`), so a cache finer than the image is marched with less of its voxel-scale detail aliased into
//! noise. Filtering extinction is not filtering transmittance: where emission and smoke are
//! correlated at the kernel's scale the image's energy shifts by a few per cent (the reason
//! `render.footprint_filter` is off by default; README).
//!
//! Built once per frame from the render-ready grids and caches, immutable, `Sync`; owns the
//! level grids and nothing else. Knows nothing of the march's steps or of the hierarchy.

use glam::{IVec3, Vec3, Vec4};
use rayon::prelude::*;

use crate::emission::EmissionModel;
use crate::grid::{local_coord, GridTransform, Packed, PackedGrid, SparseGrid, BLOCK_SHIFT, BLOCK_VOXELS};
use crate::shadow::reduce_by_two;

/// The deepest level built (spacing 256 voxels).
pub const MAX_FOOTPRINT_LEVEL: usize = 8;

/// One level: its fields packed for the march, and the grids its empty-space skip reads.
pub struct FootprintLevel {
    /// Channel 0 ρ, 1–3 ε (RGB), 4–6 ρ·Ls (RGB, 0 without single scattering).
    fields: PackedGrid<Packed>,
    /// ρ·Lms (RGB) of the multiple-scattering passes, where the frame has them.
    multiple: Option<PackedGrid<Vec4>>,
    /// ρ and the emission's channels at this level: where all are empty, so is every field.
    skip: Vec<SparseGrid>,
    /// How far (index units of the density grid) this level's fields reach beyond the
    /// density's and emission's own voxels.
    pub reach_voxels: f32,
}

/// One sample of a level: the density, the emission and the sources of the scattering terms
/// (times σs/ρ = albedo × density scale they are the march's σs·Ls and σs·Lms).
#[derive(Debug, Clone, Copy)]
pub struct FootprintSample {
    pub density: f32,
    pub emission: Vec3,
    pub single: Vec3,
    pub multiple: Vec3,
}

impl FootprintLevel {
    #[inline]
    pub fn sample(&self, x: Vec3) -> FootprintSample {
        let f = self.fields.sample_index(self.fields.transform().index_from_world(x));
        let multiple =
            self.multiple.as_ref().map_or(Vec3::ZERO, |m| m.sample_index(m.transform().index_from_world(x)).truncate());
        FootprintSample {
            density: f[0].x,
            emission: Vec3::new(f[0].y, f[0].z, f[0].w),
            single: f[1].truncate(),
            multiple,
        }
    }

    /// As `Integrator`'s skip: `Ok(run)` where every field is zero for `run` along `d` from
    /// `x`, `Err(run)` where a block that is not empty holds `x` for `run`.
    #[inline]
    pub fn skip_run(&self, x: Vec3, d: Vec3) -> Result<f32, f32> {
        SparseGrid::skip_run_of(&self.skip, x, d)
    }
}

/// Levels 1…K of the march's fields, and the rule that picks one per ray.
pub struct FootprintPyramid {
    /// Level k at `levels[k − 1]`.
    levels: Vec<FootprintLevel>,
    /// A pixel's footprint per unit distance (world units).
    pixel_footprint: f32,
    /// The density grid's voxel (world units, its largest edge).
    voxel_size: f32,
    bias: f32,
}

/// The level a pixel of `footprint_voxels` voxels reads at `bias` (levels, + blurrier), before
/// the pyramid's depth caps it: ⌊log2 P − 2 + bias⌋, 0 below 1.
pub fn footprint_level(footprint_voxels: f32, bias: f32) -> usize {
    if !(footprint_voxels > 0.0) {
        return 0;
    }
    let u = (footprint_voxels.log2() - 2.0 + bias).floor();
    if u >= 1.0 {
        (u as usize).min(MAX_FOOTPRINT_LEVEL)
    } else {
        0
    }
}

/// The deepest level a camera at `eye` needs for a volume whose box has world corners
/// `corners` (its farthest corner's footprint), `pixel_footprint` world units a pixel per
/// unit distance, voxels of `voxel_size`: 0 where no pixel reads a level.
pub fn footprint_levels_needed(eye: Vec3, corners: &[Vec3], pixel_footprint: f32, voxel_size: f32, bias: f32) -> usize {
    let farthest = corners.iter().map(|c| c.distance(eye)).fold(0.0f32, f32::max);
    footprint_level(pixel_footprint * farthest / voxel_size, bias)
}

/// Level-0 grids on `t` of the `N` channels `value` gives per voxel, over the blocks `blocks`
/// (block coordinates, sorted, unique); a channel's all-zero blocks are not stored.
fn channel_grids<const N: usize>(
    t: GridTransform,
    blocks: &[IVec3],
    names: [&str; N],
    value: impl Fn(IVec3) -> [f32; N] + Sync,
) -> [SparseGrid; N] {
    let filled: Vec<(IVec3, [Vec<f32>; N])> = blocks
        .par_iter()
        .map(|&b| {
            let origin = b << BLOCK_SHIFT;
            let mut v: [Vec<f32>; N] = std::array::from_fn(|_| vec![0.0; BLOCK_VOXELS]);
            for i in 0..BLOCK_VOXELS {
                let c = value(origin + local_coord(i));
                for (ch, &x) in v.iter_mut().zip(&c) {
                    ch[i] = x;
                }
            }
            (origin, v)
        })
        .collect();
    let mut per_channel: [Vec<(IVec3, Vec<f32>)>; N] = std::array::from_fn(|_| Vec::new());
    for (origin, v) in filled {
        for (ch, values) in per_channel.iter_mut().zip(v) {
            if values.iter().any(|&x| x != 0.0) {
                ch.push((origin, values));
            }
        }
    }
    let mut names = names.into_iter();
    per_channel.map(|blocks| SparseGrid::from_blocks(names.next().unwrap_or("footprint"), 0.0, t, blocks))
}

/// The block coordinates of every grid's stored blocks, sorted and unique.
fn union_blocks(grids: &[&SparseGrid]) -> Vec<IVec3> {
    let mut blocks = Vec::new();
    for g in grids {
        g.for_each_block(|origin, _| blocks.push(origin >> BLOCK_SHIFT));
    }
    blocks.sort_unstable_by_key(|b| (b.x, b.y, b.z));
    blocks.dedup();
    blocks
}

/// F/(4π) of an RGB fluence cache at voxel `ijk` of the density's grid `t`, read as the march
/// reads it there: the cache's own voxel where it shares the grid (`same`), else its trilinear
/// sample.
#[inline]
fn in_scattered_at(planes: &[SparseGrid; 3], t: &GridTransform, same: bool, ijk: IVec3) -> Vec3 {
    let f = if same {
        Vec3::new(planes[0].value(ijk), planes[1].value(ijk), planes[2].value(ijk))
    } else {
        let x = t.voxel_centre(ijk);
        Vec3::new(planes[0].sample_world(x), planes[1].sample_world(x), planes[2].sample_world(x))
    };
    f.max(Vec3::ZERO) / (4.0 * std::f32::consts::PI)
}

impl FootprintPyramid {
    /// Levels 1…`levels` (at most [`MAX_FOOTPRINT_LEVEL`]) of the density, the emission of
    /// `model` and the isotropic fluence caches `single` and `multiple` (RGB planes, `None`:
    /// that term is absent). `None` when there is nothing to build (no level, no density) or
    /// the emission lives on a grid of its own (its voxels are not the density's).
    pub fn build(
        density: &SparseGrid,
        model: &EmissionModel<'_>,
        single: Option<&[SparseGrid; 3]>,
        multiple: Option<&[SparseGrid; 3]>,
        levels: usize,
        pixel_footprint: f32,
        bias: f32,
    ) -> Option<Self> {
        let levels = levels.min(MAX_FOOTPRINT_LEVEL);
        if levels == 0 || !(pixel_footprint > 0.0) {
            return None;
        }
        let t = *density.transform();
        let source = model.source();
        let added = model.added();
        if source.is_some_and(|s| *s.transform() != t) || added.is_some_and(|a| *a[0].transform() != t) {
            return None;
        }
        // Level 0 of each field (ρ is the density grid itself), each reduced to level 1 at once.
        let mut emitters: Vec<&SparseGrid> = source.into_iter().collect();
        emitters.extend(added.into_iter().flatten());
        let emission = (!emitters.is_empty()).then(|| {
            let grids = channel_grids(t, &union_blocks(&emitters), ["emission_r", "emission_g", "emission_b"], |ijk| {
                let e = source.map_or(Vec3::ZERO, |s| model.voxel_emission(ijk, s.value(ijk)))
                    + added.map_or(Vec3::ZERO, |a| Vec3::new(a[0].value(ijk), a[1].value(ijk), a[2].value(ijk)));
                e.to_array()
            });
            grids.map(|g| reduce_by_two(&g, format!("{}_1", g.name())))
        });
        let density_blocks = union_blocks(&[density]);
        let source_of = |planes: &[SparseGrid; 3], name: &str| {
            let names = ["r", "g", "b"].map(|c| format!("{name}_{c}"));
            let same = *planes[0].transform() == t;
            let grids = channel_grids(t, &density_blocks, names.each_ref().map(String::as_str), |ijk| {
                (density.value(ijk).max(0.0) * in_scattered_at(planes, &t, same, ijk)).to_array()
            });
            grids.map(|g| reduce_by_two(&g, format!("{}_1", g.name())))
        };
        let single = single.map(|p| source_of(p, "single"));
        let multiple = multiple.map(|p| source_of(p, "multiple"));
        // Level 1 of every field is reduced above; each level after from the one before: ρ and
        // ε from the grids the level before keeps for its skip.
        let mut first = Some((reduce_by_two(density, format!("{}_footprint_1", density.name())), emission));
        let (mut single, mut multiple) = (single, multiple);
        let mut built: Vec<FootprintLevel> = Vec::with_capacity(levels);
        for k in 1..=levels {
            let next = |g: &SparseGrid| reduce_by_two(g, format!("{}_{k}", g.name()));
            let (rho, emission) = match first.take() {
                Some(level_1) => level_1,
                None => {
                    single = single.map(|e| e.each_ref().map(next));
                    multiple = multiple.map(|e| e.each_ref().map(next));
                    let below = &built[k - 2].skip;
                    (next(&below[0]), (below.len() == 4).then(|| [next(&below[1]), next(&below[2]), next(&below[3])]))
                }
            };
            let e = emission.as_ref();
            let s = single.as_ref();
            let fields = PackedGrid::<Packed>::pack(&[
                Some(&rho),
                e.map(|e| &e[0]),
                e.map(|e| &e[1]),
                e.map(|e| &e[2]),
                s.map(|s| &s[0]),
                s.map(|s| &s[1]),
                s.map(|s| &s[2]),
                None,
            ])?;
            let packed_multiple = match multiple.as_ref() {
                Some(m) => Some(PackedGrid::<Vec4>::pack(&[Some(&m[0]), Some(&m[1]), Some(&m[2]), None])?),
                None => None,
            };
            let mut skip = vec![rho];
            skip.extend(emission.into_iter().flatten());
            // Each reduction spreads a field by one voxel of the level below; the trilinear read
            // by one of its own: 2^k + 2^(k−1) + … + 1 < 2^(k+1).
            let reach_voxels = (1u32 << (k + 1)) as f32;
            built.push(FootprintLevel { fields, multiple: packed_multiple, skip, reach_voxels });
        }
        Some(FootprintPyramid { levels: built, pixel_footprint, voxel_size: t.voxel_size().max_element(), bias })
    }

    /// The level a ray entering the volume at distance `t` reads (`None`: the voxels).
    #[inline]
    pub fn level_at(&self, t: f32) -> Option<&FootprintLevel> {
        let k = footprint_level(self.pixel_footprint * t / self.voxel_size, self.bias).min(self.levels.len());
        (k > 0).then(|| &self.levels[k - 1])
    }

    /// The deepest level's reach beyond the voxels (index units of the density grid).
    pub fn reach_voxels(&self) -> f32 {
        self.levels.last().map_or(0.0, |l| l.reach_voxels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_level_follows_the_footprint_and_the_bias() {
        // ⌊log2 P − 2 + bias⌋: the pyramid's span 2^(k+1) stays within half the pixel.
        assert_eq!(footprint_level(0.0, 0.0), 0);
        assert_eq!(footprint_level(7.9, 0.0), 0);
        assert_eq!(footprint_level(8.0, 0.0), 1);
        assert_eq!(footprint_level(15.9, 0.0), 1);
        assert_eq!(footprint_level(16.0, 0.0), 2);
        assert_eq!(footprint_level(16.0, -1.0), 1);
        assert_eq!(footprint_level(16.0, -2.0), 0);
        assert_eq!(footprint_level(4.0, 1.0), 1);
        assert_eq!(footprint_level(1e30, 0.0), MAX_FOOTPRINT_LEVEL);
        assert_eq!(footprint_level(f32::NAN, 0.0), 0);
    }
}
