//! Emission: temperature → Kelvin ([`KelvinMapping`]), Kelvin → linear RGB ([`Blackbody`],
//! tabulated so the hot path never integrates; `cycles` from Cycles' colour measured in Blender,
//! [`CyclesColour`]), and the emission coefficient ε at a point or
//! voxel ([`EmissionModel`]); the RGB working spaces ([`ColorSpace`]). Pure optics of the fire: knows nothing of lights or hierarchy.

mod blackbody;
mod color_space;
mod cycles_blackbody;
// Generated with 8 significant digits (its generator writes %.7e), more than f32 holds.
#[allow(clippy::excessive_precision)]
mod cycles_blackbody_table;
mod emission_model;
mod kelvin_mapping;

pub use blackbody::{
    cie_xyz_bar, planck_radiance, planck_xyz, planckian_locus_xy, Blackbody, BlackbodyMode, CYCLES_SCALE,
    STEFAN_BOLTZMANN, T_MIN_KELVIN,
};
pub use color_space::{xyz_to_linear, ColorSpace};
pub use cycles_blackbody::CyclesColour;
pub use emission_model::{EmissionModel, EmissionSettings, MAX_INTENSITY};
pub use kelvin_mapping::{GridRoleName, KelvinMapping};
