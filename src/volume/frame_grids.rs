//! [`FrameGrids`]: the bound grids of one frame, loaded (only those bound) and validated.

use std::collections::BTreeMap;

use crate::grid::SparseGrid;
use crate::vdb::{self, CacheFile, VdbError};

use super::grid_binding::{GridBinding, GridRole};
use super::GridPlacement;

/// The loaded grids of one frame, by role.
#[derive(Debug, Clone)]
pub struct FrameGrids {
    pub file: CacheFile,
    /// Where the grids were placed (`auto` resolved to `index` or `cell`), and why.
    pub placement: GridPlacement,
    pub placement_reason: &'static str,
    grids: BTreeMap<GridRole, SparseGrid>,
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
        let names: Vec<String> = bound.iter().map(|(_, n)| n.clone()).collect();
        let raws = vdb::read_float_grids(file, &names)?;
        let mut grids = BTreeMap::new();
        for ((role, name), mut raw) in bound.into_iter().zip(raws) {
            raw.world_from_index = placement.world_from_index(&raw.world_from_index);
            if !raw.background.is_finite() {
                return Err(VdbError::BadValues {
                    file: file.clone(),
                    grid: name,
                    detail: format!("the background value is {}; it must be finite", raw.background),
                });
            }
            if matches!(role, GridRole::Density | GridRole::Flame) && raw.background != 0.0 {
                // Outside its active voxels a grid holds its background; density or flame there
                // would fill all of space, which no renderer (nor the empty-space skipping) models.
                return Err(VdbError::BadValues {
                    file: file.clone(),
                    grid: name,
                    detail: format!("{} background is {}; it must be 0", role.as_str(), raw.background),
                });
            }
            if raw.non_finite_count > 0 {
                return Err(VdbError::BadValues {
                    file: file.clone(),
                    grid: name,
                    detail: format!("{} active voxels are NaN or infinite", raw.non_finite_count),
                });
            }
            if matches!(role, GridRole::Density | GridRole::Flame) && raw.value_min < 0.0 {
                return Err(VdbError::BadValues {
                    file: file.clone(),
                    grid: name,
                    detail: format!("{} values must not be negative (minimum {})", role.as_str(), raw.value_min),
                });
            }
            grids.insert(role, SparseGrid::from_raw(&raw));
        }
        Ok(FrameGrids { file: file.clone(), placement, placement_reason, grids })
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
