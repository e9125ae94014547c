//! Index↔world affine transforms. Index space has voxel (i, j, k)'s centre at the integer point
//! (i, j, k); voxel i covers [i − ½, i + ½].

use glam::{Affine3A, DAffine3, DMat4, IVec3, Vec3};

/// A point in a grid's continuous index space (voxel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IndexPoint(pub Vec3);

impl IndexPoint {
    /// The voxel containing this point.
    pub fn voxel(self) -> IVec3 {
        super::index_math::floor_ivec3(self.0 + Vec3::splat(0.5))
    }
}

/// An affine transform between a grid's index space and world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridTransform {
    world_from_index: Affine3A,
    index_from_world: Affine3A,
    voxel_size: Vec3,
}

impl GridTransform {
    /// From a column-major 4×4 matrix (last row 0 0 0 1; callers check linearity).
    pub fn from_cols_array(m: &[f64; 16]) -> Self {
        let world_from_index = DAffine3::from_mat4(DMat4::from_cols_array(m));
        Self::from_daffine(world_from_index)
    }

    /// A uniform scale with voxel size `h` and no translation (Mantaflow's convention).
    pub fn uniform(h: f64) -> Self {
        Self::from_daffine(DAffine3::from_scale(glam::DVec3::splat(h)))
    }

    fn from_daffine(world_from_index: DAffine3) -> Self {
        let index_from_world = world_from_index.inverse();
        let m = world_from_index.matrix3;
        let voxel_size = glam::DVec3::new(m.x_axis.length(), m.y_axis.length(), m.z_axis.length());
        GridTransform {
            world_from_index: Affine3A::from_mat3_translation(m.as_mat3(), world_from_index.translation.as_vec3()),
            index_from_world: Affine3A::from_mat3_translation(
                index_from_world.matrix3.as_mat3(),
                index_from_world.translation.as_vec3(),
            ),
            voxel_size: voxel_size.as_vec3(),
        }
    }

    /// The transform of a grid whose voxel j sits at this grid's index `factor · j`.
    pub fn coarsened(&self, factor: f32) -> Self {
        let m = self.world_from_index;
        let world_from_index = DAffine3::from_mat3_translation(
            (m.matrix3 * glam::Mat3A::from_diagonal(Vec3::splat(factor))).as_dmat3(),
            Vec3::from(m.translation).as_dvec3(),
        );
        Self::from_daffine(world_from_index)
    }

    pub fn world_from_index(&self, p: IndexPoint) -> Vec3 {
        self.world_from_index.transform_point3(p.0)
    }

    pub fn index_from_world(&self, p: Vec3) -> IndexPoint {
        IndexPoint(self.index_from_world.transform_point3(p))
    }

    /// A world direction (or displacement) in index units.
    #[inline]
    pub fn index_direction(&self, d: Vec3) -> Vec3 {
        self.index_from_world.transform_vector3(d)
    }

    /// Half extents, in index units along each axis, of the box that holds every world point
    /// within `reach` world units of a point.
    #[inline]
    pub fn index_reach(&self, reach: f32) -> Vec3 {
        self.index_direction(Vec3::X * reach).abs()
            + self.index_direction(Vec3::Y * reach).abs()
            + self.index_direction(Vec3::Z * reach).abs()
    }

    /// An index-space direction (or displacement) in world units.
    #[inline]
    pub fn world_direction(&self, d: Vec3) -> Vec3 {
        self.world_from_index.transform_vector3(d)
    }

    /// World-space centre of voxel `ijk`.
    pub fn voxel_centre(&self, ijk: IVec3) -> Vec3 {
        self.world_from_index(IndexPoint(ijk.as_vec3()))
    }

    /// Edge lengths of a voxel along the index axes (world units).
    pub fn voxel_size(&self) -> Vec3 {
        self.voxel_size
    }

    /// Volume of one voxel (world units³).
    pub fn voxel_volume(&self) -> f32 {
        self.world_from_index.matrix3.determinant().abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_voxel_centres() {
        let mut m = DMat4::from_scale(glam::DVec3::new(0.5, 0.5, 0.5));
        m.w_axis = glam::DVec4::new(1.0, 2.0, 3.0, 1.0);
        let t = GridTransform::from_cols_array(&m.to_cols_array());
        assert_eq!(t.voxel_centre(IVec3::new(2, 0, 0)), Vec3::new(2.0, 2.0, 3.0));
        let p = Vec3::new(1.3, 2.7, 3.9);
        assert!((t.world_from_index(t.index_from_world(p)) - p).length() < 1e-6);
        assert!((t.voxel_volume() - 0.125).abs() < 1e-7);
        assert_eq!(t.index_from_world(Vec3::new(1.24, 2.0, 3.0)).voxel(), IVec3::ZERO);
        assert_eq!(t.index_from_world(Vec3::new(1.26, 2.0, 3.0)).voxel(), IVec3::new(1, 0, 0));
    }
}
