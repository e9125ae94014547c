//! The secondary lights of multiple scattering (lgh.md §5): every scattering voxel of the
//! density grid becomes a point light at its centre whose intensity is the light it scatters,
//! re-emitted isotropically — σs · Ls_avg · ΔV with Ls_avg = F/(4π), the in-scattered radiance
//! averaged over directions (F: the fluence reaching the voxel). Knows nothing of where the
//! fluence comes from (an illumination cache, for the hierarchy's passes). The companion
//! notes' form places them at the vertices of a coarser level instead, from the filtered
//! density there ([`scattered_vertex_lights`]).

use glam::{IVec3, Vec3};

use super::point_light::PointLight;
use crate::grid::{local_coord, SparseGrid, BLOCK_VOXELS};

/// Intensity of a voxel re-emitting what it scatters (lgh.md §5): I = σs · F/(4π) · ΔV
/// (W/sr per channel; σs per world unit, fluence F per channel, ΔV world units³).
#[inline]
pub fn scattered_intensity(sigma_s: Vec3, fluence: Vec3, voxel_volume: f32) -> Vec3 {
    sigma_s * fluence * (voxel_volume / (4.0 * std::f32::consts::PI))
}

/// One light per voxel of `density` whose σs = density × `sigma_s_per_density` and whose
/// `fluence(ijk)` are both non-zero, in the grid's block order (deterministic).
pub fn scattered_lights(
    density: &SparseGrid,
    sigma_s_per_density: Vec3,
    fluence: impl Fn(IVec3) -> Vec3,
) -> Vec<PointLight> {
    let t = *density.transform();
    let dv = t.voxel_volume();
    let mut lights = Vec::new();
    density.for_each_voxel(|ijk, rho| {
        if !(rho > 0.0) {
            return;
        }
        let i = scattered_intensity(sigma_s_per_density * rho, fluence(ijk), dv);
        if i.max_element() > 0.0 {
            lights.push(PointLight { position: t.voxel_centre(ijk), intensity: i });
        }
    });
    lights
}

/// One light per vertex of the lattice of spacing 2^`level` voxels of `density` (vertex j at
/// voxel 2^`level`·j, within the density's blocks), from the density filtered to that level
/// (`filtered`, a grid in world space) and the fluence at the vertex's voxel: σs = ρ_ℓ(vertex) ×
/// `sigma_s_per_density`, ΔV = the level's cell, (2^`level`·h)³. In block order.
pub fn scattered_vertex_lights(
    density: &SparseGrid,
    filtered: &SparseGrid,
    level: u32,
    sigma_s_per_density: Vec3,
    fluence: impl Fn(IVec3) -> Vec3,
) -> Vec<PointLight> {
    let t = *density.transform();
    let s = 1i32 << level;
    // In f32: the cube of a coarse level's 2^ℓ overflows i32 from level 11 (exact either way,
    // a power of two).
    let dv = t.voxel_volume() * (s as f32 * s as f32 * s as f32);
    let mut lights = Vec::new();
    density.for_each_block(|origin, _| {
        for k in 0..BLOCK_VOXELS {
            let ijk = origin + local_coord(k);
            if (ijk & IVec3::splat(s - 1)) != IVec3::ZERO {
                continue;
            }
            let x = t.voxel_centre(ijk);
            let rho = filtered.sample_world(x);
            if !(rho > 0.0) {
                continue;
            }
            let i = scattered_intensity(sigma_s_per_density * rho, fluence(ijk), dv);
            if i.max_element() > 0.0 {
                lights.push(PointLight { position: x, intensity: i });
            }
        }
    });
    lights
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridTransform;

    /// lgh.md §5: a voxel in a uniform fluence F scatters σs·F per unit volume, spread over
    /// 4π sr: I·4π = σs·F·ΔV. Voxels without density or without light give no light.
    #[test]
    fn intensity_is_what_the_voxel_scatters_over_the_sphere() {
        let i = scattered_intensity(Vec3::new(2.0, 1.0, 0.0), Vec3::splat(3.0), 0.5);
        let total = i * 4.0 * std::f32::consts::PI;
        assert!((total - Vec3::new(3.0, 1.5, 0.0)).abs().max_element() < 1e-6, "{total}");
        let mut v = vec![0.0f32; 512];
        v[0] = 1.0;
        v[9] = 0.5;
        let g = SparseGrid::from_blocks("density", 0.0, GridTransform::uniform(0.1), vec![(IVec3::ZERO, v)]);
        let lit = |ijk: IVec3| if ijk.x == 0 && ijk.y == 0 { Vec3::ONE } else { Vec3::ZERO };
        let lights = scattered_lights(&g, Vec3::splat(4.0), lit);
        assert_eq!(lights.len(), 1, "the voxel at (0, 1, 1) holds density but receives no light");
        assert_eq!(lights[0].position, Vec3::ZERO);
        assert!((lights[0].intensity.x - scattered_intensity(Vec3::splat(4.0), Vec3::ONE, 1e-3).x).abs() < 1e-9);
    }

    /// Uniform density and fluence: the vertex lights of level 1 are one per 2³ voxels, each
    /// carrying its cell's light, so interior totals agree with the voxel lights'.
    #[test]
    fn vertex_lights_carry_their_cells_light() {
        let t = GridTransform::uniform(0.1);
        let g = SparseGrid::from_blocks("density", 0.0, t, vec![(IVec3::ZERO, vec![1.5; 512])]);
        let lit = |_: IVec3| Vec3::splat(2.0);
        let voxels = scattered_lights(&g, Vec3::ONE, lit);
        let vertices = scattered_vertex_lights(&g, &g, 1, Vec3::ONE, lit);
        assert_eq!((voxels.len(), vertices.len()), (512, 64));
        assert!(vertices.iter().all(|l| (l.position / 0.1).round().as_ivec3() % 2 == IVec3::ZERO));
        let total = |ls: &[PointLight]| ls.iter().map(|l| l.intensity.x as f64).sum::<f64>();
        assert!((total(&vertices) / total(&voxels) - 1.0).abs() < 1e-5);
    }
}
