//! [`FrameGrids`]: the bound grids of one frame, loaded (only those bound) and validated, and
//! its velocity when motion blur asks for it.

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::grid::{SparseGrid, VelocityGrid};
use crate::vdb::{self, CacheFile, RawFloatGrid, VdbError};

use super::grid_binding::{GridBinding, GridRole};
use super::velocity_binding::VelocitySource;
use super::GridPlacement;

/// The loaded grids of one frame, by role.
#[derive(Debug, Clone)]
pub struct FrameGrids {
    pub file: CacheFile,
    /// Where the grids were placed (`auto` resolved to `index` or `cell`), and why.
    pub placement: GridPlacement,
    pub placement_reason: &'static str,
    grids: BTreeMap<GridRole, SparseGrid>,
    /// The velocity, placed as the other grids (loaded only on request: motion blur).
    velocity: Option<VelocityGrid>,
    /// A vec3 emission grid's components (`volume.emission.scatter_grid`), placed as the
    /// other grids.
    emission_vector: Option<[SparseGrid; 3]>,
}

/// Rejects values a grid of `role` must not hold (named `name` in messages): a non-finite
/// background or value; for density and flame, a background other than 0 or a negative value.
fn check_values(file: &CacheFile, role: GridRole, name: &str, raw: &RawFloatGrid) -> Result<(), VdbError> {
    let bad = |detail: String| VdbError::BadValues { file: file.clone(), grid: name.to_string(), detail };
    if !raw.background.is_finite() {
        return Err(bad(format!("the background value is {}; it must be finite", raw.background)));
    }
    if matches!(role, GridRole::Density | GridRole::Flame) && raw.background != 0.0 {
        // Outside its active voxels a grid holds its background; density or flame there would
        // fill all of space, which no renderer (nor the empty-space skipping) models.
        return Err(bad(format!("{} background is {}; it must be 0", role.as_str(), raw.background)));
    }
    if raw.non_finite_count > 0 {
        return Err(bad(format!("{} active voxels are NaN or infinite", raw.non_finite_count)));
    }
    if matches!(role, GridRole::Density | GridRole::Flame) && raw.value_min < 0.0 {
        return Err(bad(format!("{} values must not be negative (minimum {})", role.as_str(), raw.value_min)));
    }
    Ok(())
}

impl FrameGrids {
    /// Loads the grids bound to `roles` where the file puts them ([`GridPlacement::FILE`]).
    pub fn load(file: &CacheFile, binding: &GridBinding, roles: &[GridRole]) -> Result<Self, VdbError> {
        Self::load_placed(file, binding, roles, &GridPlacement::FILE)
    }

    /// Loads the grids bound to `roles` (unbound roles are skipped; nothing else is read), each
    /// placed in the world by `placement` (`auto` voxel centres decided from the file's grids).
    /// Rejects non-finite values (active voxels and the background) in any grid and negative
    /// values in density and flame grids.
    pub fn load_placed(
        file: &CacheFile,
        binding: &GridBinding,
        roles: &[GridRole],
        placement: &GridPlacement,
    ) -> Result<Self, VdbError> {
        let metas = vdb::list_grids(file)?;
        let (placement, placement_reason) = placement.resolve(&metas);
        let mut bound: Vec<(GridRole, String)> = Vec::new();
        for &role in roles {
            if let Some(name) = binding.resolve(file, &metas, role)? {
                bound.push((role, name));
            }
        }
        // The grids decompress side by side; the first failure in role order is reported, as
        // one read of them all would.
        let names: Vec<String> = bound.iter().map(|(_, n)| n.clone()).collect();
        let raws = vdb::read_float_grids_side_by_side(file, &names)?;
        // Each grid is checked and converted on its own thread; the first failure in role order
        // is reported, as a serial loop would.
        let converted: Vec<Result<(GridRole, SparseGrid), VdbError>> = bound
            .into_par_iter()
            .zip(raws)
            .map(|((role, name), mut raw)| {
                raw.world_from_index = placement.world_from_index(&raw.world_from_index);
                check_values(file, role, &name, &raw)?;
                Ok((role, SparseGrid::from_raw(&raw)))
            })
            .collect();
        let grids = converted.into_iter().collect::<Result<BTreeMap<_, _>, _>>()?;
        Ok(FrameGrids { file: file.clone(), placement, placement_reason, grids, velocity: None, emission_vector: None })
    }

    /// Loads the frame's velocity ([`VelocitySource`]: `explicit`, else the aliases), placed as
    /// the other grids; a vector grid of OpenVDB's `staggered` class is read as a MAC grid.
    /// `Ok(false)`: the file has none. Rejects non-finite values. The velocity is carried
    /// `layers(max_length, voxel)` voxels beyond the voxels that hold it
    /// ([`VelocityGrid::extended`]), from the largest length a value may have (the grid's units)
    /// and the largest voxel edge (world units).
    pub fn load_velocity(
        &mut self,
        explicit: Option<&str>,
        layers: &dyn Fn(f32, f32) -> u32,
    ) -> Result<bool, VdbError> {
        let metas = vdb::list_grids(&self.file)?;
        let Some(source) = VelocitySource::resolve(&self.file, &metas, explicit)? else {
            return Ok(false);
        };
        let (raws, staggered): ([RawFloatGrid; 3], bool) = match &source {
            VelocitySource::Vector(name) => {
                let staggered = metas.iter().any(|m| &m.name == name && m.grid_class == "staggered");
                (vdb::read_vector_grid(&self.file, name)?, staggered)
            }
            VelocitySource::Split(names) => {
                let mut it = vdb::read_float_grids(&self.file, names)?.into_iter();
                let mut next = || it.next().expect("one grid per name");
                ([next(), next(), next()], false)
            }
        };
        if raws.iter().any(|r| r.world_from_index != raws[0].world_from_index) {
            return Err(VdbError::BadValues {
                file: self.file.clone(),
                grid: raws[1..].iter().find(|r| r.world_from_index != raws[0].world_from_index).unwrap().name.clone(),
                detail: format!("the velocity's components must share one transform (that of '{}')", raws[0].name),
            });
        }
        let components = raws.map(|mut raw| {
            raw.world_from_index = self.placement.world_from_index(&raw.world_from_index);
            raw
        });
        for raw in &components {
            let bad = |detail: String| VdbError::BadValues { file: self.file.clone(), grid: raw.name.clone(), detail };
            if !raw.background.is_finite() {
                return Err(bad(format!("the velocity background is {}; it must be finite", raw.background)));
            }
            if raw.non_finite_count > 0 {
                return Err(bad(format!("{} active velocity values are NaN or infinite", raw.non_finite_count)));
            }
        }
        let max_abs = components.each_ref().map(|r| r.value_min.abs().max(r.value_max.abs()).max(r.background.abs()));
        let transform = crate::grid::GridTransform::from_cols_array(&components[0].world_from_index);
        let layers = layers(glam::Vec3::from_array(max_abs).length(), transform.voxel_size().max_element());
        self.velocity =
            Some(VelocityGrid::extended(components.each_ref().map(SparseGrid::from_raw), staggered, layers));
        Ok(true)
    }

    /// Loads the vec3 grid `name` as an emission in linear RGB (a baked `scatter` grid),
    /// placed as the other grids. Rejects negative and non-finite values.
    pub fn load_emission_vector(&mut self, name: &str) -> Result<(), VdbError> {
        let raws = vdb::read_vector_grid(&self.file, name)?;
        let components = raws.map(|mut raw| {
            raw.world_from_index = self.placement.world_from_index(&raw.world_from_index);
            raw
        });
        for raw in &components {
            let bad = |detail: String| VdbError::BadValues { file: self.file.clone(), grid: name.to_string(), detail };
            if raw.non_finite_count > 0 || !raw.background.is_finite() {
                return Err(bad(format!("{} active values are NaN or infinite", raw.non_finite_count)));
            }
            if raw.value_min < 0.0 || raw.background < 0.0 {
                return Err(bad(format!(
                    "an emission must not be negative (component {} down to {})",
                    raw.name, raw.value_min
                )));
            }
        }
        self.emission_vector = Some(components.each_ref().map(SparseGrid::from_raw));
        Ok(())
    }

    /// The vec3 emission grid's components (R, G, B), if loaded.
    pub fn emission_vector(&self) -> Option<&[SparseGrid; 3]> {
        self.emission_vector.as_ref()
    }

    pub fn velocity(&self) -> Option<&VelocityGrid> {
        self.velocity.as_ref()
    }

    pub fn get(&self, role: GridRole) -> Option<&SparseGrid> {
        self.grids.get(&role)
    }

    pub fn density(&self) -> Option<&SparseGrid> {
        self.get(GridRole::Density)
    }

    pub fn roles(&self) -> impl Iterator<Item = (GridRole, &SparseGrid)> {
        self.grids.iter().map(|(r, g)| (*r, g))
    }
}
