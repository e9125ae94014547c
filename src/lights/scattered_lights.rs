//! The secondary lights of multiple scattering (lgh.md §5): every scattering voxel of the
//! density grid becomes a point light at its centre whose intensity is the light it scatters,
//! re-emitted isotropically — σs · Ls_avg · ΔV with Ls_avg = F/(4π), the in-scattered radiance
//! averaged over directions (F: the fluence reaching the voxel). Knows nothing of where the
//! fluence comes from (an illumination cache, for the hierarchy's passes).

use glam::{IVec3, Vec3};

use super::point_light::PointLight;
use crate::grid::SparseGrid;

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
}
