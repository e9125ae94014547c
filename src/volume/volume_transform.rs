//! [`VolumeTransform`]: where the cache sits in the shot's world (`volume.transform`), as the
//! host application's object transform: translate, rotate (Euler degrees, X then Y then Z about
//! the world axes: Blender's `XYZ` rotation mode and Houdini's default `Rx Ry Rz` order) and
//! scale, composed world = T · Rz · Ry · Rx · S · local; or a 4×4 `matrix` written row by row for
//! column vectors (translation in the last column, as Blender's `matrix_world` prints; Houdini's
//! row-vector matrices are its transpose). Applied after the file's own index → world transform.

use glam::{DAffine3, DMat3, DMat4, DVec3, DVec4};
use serde::{Deserialize, Serialize};

/// A uniform or per-axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f64),
    Axes([f64; 3]),
}

impl Default for Scale {
    fn default() -> Self {
        Scale::Uniform(1.0)
    }
}

impl Scale {
    fn vector(self) -> DVec3 {
        match self {
            Scale::Uniform(s) => DVec3::splat(s),
            Scale::Axes(v) => DVec3::from(v),
        }
    }
}

/// `[volume.transform]`: local (the file's world) → shot world.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VolumeTransform {
    /// World units. Default (0, 0, 0).
    pub translate: [f64; 3],
    /// Degrees about world X, then Y, then Z. Default (0, 0, 0).
    pub rotate: [f64; 3],
    /// A number or one per axis; not 0. Default 1.
    pub scale: Scale,
    /// Instead of the three above: 4 rows of 4, last row (0, 0, 0, 1).
    pub matrix: Option<[[f64; 4]; 4]>,
}

impl VolumeTransform {
    /// Checks what serde cannot: `Err((key, why))` with the key within `volume.transform`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if let Some(m) = &self.matrix {
            let srt = self.translate != [0.0; 3] || self.rotate != [0.0; 3] || self.scale != Scale::default();
            if srt {
                return Err(("matrix".into(), "give either matrix or translate / rotate / scale, not both".into()));
            }
            if !m.iter().all(|r| finite(r)) {
                return Err(("matrix".into(), format!("{m:?} must be finite")));
            }
            if m[3] != [0.0, 0.0, 0.0, 1.0] {
                return Err((
                    "matrix".into(),
                    format!(
                        "the last row is {:?}, it must be [0, 0, 0, 1] (rows for column vectors, translation in \
                         the last column; transpose a Houdini matrix)",
                        m[3]
                    ),
                ));
            }
        }
        if !finite(&self.translate) {
            return Err(("translate".into(), format!("{:?} must be finite (world units)", self.translate)));
        }
        if !finite(&self.rotate) {
            return Err(("rotate".into(), format!("{:?} must be finite (degrees)", self.rotate)));
        }
        let s = self.scale.vector();
        if !(s.is_finite() && s.min_element().abs() > 0.0 && s.abs().min_element() > 0.0) {
            return Err(("scale".into(), format!("{:?} must be finite and not 0", self.scale)));
        }
        let det = self.world_from_local().matrix3.determinant();
        if !(det.abs() > 1e-12) {
            // Without a matrix the determinant is the scale's product: name the key given.
            return Err(match self.matrix {
                Some(_) => ("matrix".into(), format!("is singular (determinant {det:e})")),
                None => (
                    "scale".into(),
                    format!(
                        "{} shrinks the volume to nothing (the transform's determinant is {det:.1e}; it must be above 1e-12)",
                        match self.scale {
                            Scale::Uniform(x) => x.to_string(),
                            Scale::Axes(a) => format!("{a:?}"),
                        }
                    ),
                ),
            });
        }
        Ok(())
    }

    /// The affine map local → world.
    pub fn world_from_local(&self) -> DAffine3 {
        if let Some(m) = &self.matrix {
            let rows = DMat4::from_cols_array_2d(m); // columns of this are the rows written
            return DAffine3::from_mat4(rows.transpose());
        }
        let [rx, ry, rz] = self.rotate.map(f64::to_radians);
        let rotation = DMat3::from_rotation_z(rz) * DMat3::from_rotation_y(ry) * DMat3::from_rotation_x(rx);
        DAffine3::from_mat3_translation(rotation * DMat3::from_diagonal(self.scale.vector()), self.translate.into())
    }

    /// Whether it moves nothing.
    pub fn is_identity(&self) -> bool {
        self.world_from_local() == DAffine3::IDENTITY
    }

    /// A point of the file's world in the shot's world.
    pub fn apply_point(&self, p: DVec3) -> DVec3 {
        self.world_from_local().transform_point3(p)
    }

    /// A direction of the file's world in the shot's world (not normalised).
    pub fn apply_vector(&self, v: DVec3) -> DVec3 {
        self.world_from_local().transform_vector3(v)
    }
}

/// `world_from_index` (column-major 4×4) placed in the shot: world · file · (index + offset).
pub fn placed_world_from_index(world_from_index: &[f64; 16], offset: f64, world: &DAffine3) -> [f64; 16] {
    let file = DMat4::from_cols_array(world_from_index);
    let shift = DMat4::from_translation(DVec3::splat(offset));
    let mut m = DMat4::from(*world) * file * shift;
    m.w_axis.w = 1.0;
    m.x_axis.w = 0.0;
    m.y_axis.w = 0.0;
    m.z_axis.w = 0.0;
    debug_assert!(m.row(3) == DVec4::new(0.0, 0.0, 0.0, 1.0));
    m.to_cols_array()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DVec3, b: DVec3) -> bool {
        (a - b).length() < 1e-9
    }

    #[test]
    fn euler_order_is_x_then_y_then_z_and_matrix_rows_are_column_vector() {
        let t = VolumeTransform { rotate: [90.0, 0.0, 90.0], ..Default::default() };
        // X by 90°: +Y → +Z; then Z by 90° leaves +Z. And +X: X leaves it, Z turns it to +Y.
        assert!(close(t.apply_vector(DVec3::Y), DVec3::Z));
        assert!(close(t.apply_vector(DVec3::X), DVec3::Y));
        let srt = VolumeTransform {
            translate: [1.0, 2.0, 3.0],
            rotate: [10.0, -20.0, 30.0],
            scale: Scale::Axes([2.0, 1.0, 0.5]),
            matrix: None,
        };
        let p = DVec3::new(0.3, -0.7, 1.1);
        let expect = DVec3::new(1.0, 2.0, 3.0)
            + DMat3::from_rotation_z(30f64.to_radians())
                * (DMat3::from_rotation_y(-20f64.to_radians())
                    * (DMat3::from_rotation_x(10f64.to_radians()) * (p * DVec3::new(2.0, 1.0, 0.5))));
        assert!(close(srt.apply_point(p), expect));
        // The same transform as a matrix, rows as written.
        let m = DMat4::from(srt.world_from_local());
        let rows = [m.row(0).to_array(), m.row(1).to_array(), m.row(2).to_array(), m.row(3).to_array()];
        let mt = VolumeTransform { matrix: Some(rows), ..Default::default() };
        assert_eq!(mt.validate(), Ok(()));
        assert!(close(mt.apply_point(p), expect));
        assert!(VolumeTransform::default().is_identity() && !srt.is_identity());
    }

    #[test]
    fn bad_transforms_name_their_key() {
        let key = |t: VolumeTransform| t.validate().unwrap_err().0;
        let mut m = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
        assert_eq!(VolumeTransform { matrix: Some(m), ..Default::default() }.validate(), Ok(()));
        m[3] = [5.0, 0.0, 0.0, 1.0];
        let e = VolumeTransform { matrix: Some(m), ..Default::default() }.validate().unwrap_err();
        assert!(e.0 == "matrix" && e.1.contains("transpose"), "{e:?}");
        m[3] = [0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            key(VolumeTransform { matrix: Some(m), translate: [1.0, 0.0, 0.0], ..Default::default() }),
            "matrix"
        );
        m[0] = [0.0; 4];
        assert_eq!(key(VolumeTransform { matrix: Some(m), ..Default::default() }), "matrix");
        assert_eq!(key(VolumeTransform { scale: Scale::Uniform(0.0), ..Default::default() }), "scale");
        assert_eq!(key(VolumeTransform { scale: Scale::Uniform(1e-30), ..Default::default() }), "scale");
        assert_eq!(key(VolumeTransform { scale: Scale::Axes([1.0, f64::NAN, 1.0]), ..Default::default() }), "scale");
        assert_eq!(key(VolumeTransform { rotate: [f64::INFINITY, 0.0, 0.0], ..Default::default() }), "rotate");
        assert_eq!(key(VolumeTransform { translate: [f64::NAN, 0.0, 0.0], ..Default::default() }), "translate");
    }

    #[test]
    fn placement_shifts_in_index_space_then_moves_the_file_world() {
        let file = DMat4::from_scale(DVec3::splat(0.25)).to_cols_array();
        let world = VolumeTransform { translate: [10.0, 0.0, 0.0], ..Default::default() }.world_from_local();
        let m = DMat4::from_cols_array(&placed_world_from_index(&file, 0.5, &world));
        // Voxel (2, 0, 0) at index (2.5, 0.5, 0.5) · 0.25, then + (10, 0, 0).
        assert!(close(m.transform_point3(DVec3::new(2.0, 0.0, 0.0)), DVec3::new(10.625, 0.125, 0.125)));
    }
}
