//! Rendering a frame: the camera, the ray marcher with emission and single scattering, the
//! unbiased path tracer (any number of scattering orders), many-light Monte Carlo, the two
//! placements of lighting (per march sample, or the per-voxel illumination cache of lgh.md §9),
//! motion blur (a shutter time per camera sample, the medium read advected by the velocity),
//! the footprint pyramid of what the march integrates (for pixels larger than voxels),
//! the image buffers and the pipeline that turns a scene file into an image with per-stage
//! timings. Consumes the hierarchy, shadows and medium; writes no files (that is `output`).

mod camera;
mod deep_pixels;
mod diffusion_tail;
mod energy_balance;
mod film;
mod footprint_pyramid;
mod frame_cost;
mod frame_image;
mod frame_inputs;
mod illumination_cache;
mod integrator;
mod lattice_plan;
mod light_source;
mod many_light;
mod multiple_scattering;
mod observer;
mod opaque_steps;
mod path_tracer;
mod pipeline;
mod pixel_samples;
mod scatter_field;
mod shutter_camera;
mod shutter_energy;
mod surface_lighting;
mod thick_smoke;

pub use camera::Camera;
pub use deep_pixels::{flatten, DeepPixel};
pub use film::{render_deep, render_image, shadow_catcher, CameraRay, CameraSample};
pub use footprint_pyramid::{footprint_level, footprint_levels_needed, FootprintPyramid, MAX_FOOTPRINT_LEVEL};
pub use frame_cost::{
    available_memory_bytes, default_memory_limit, emissive_voxel_bound, estimate_frame_cost, estimate_reference_cost,
    format_bytes, format_seconds, lights_memory_bytes, peak_memory_bytes, shadow_map_bytes, FrameCost, Limits,
};
pub use frame_image::{FrameImage, SurfacePlanes};
pub use frame_inputs::{advection, frame_emission, frame_medium, hierarchy_settings, velocity_units, FrameInputs};
pub use illumination_cache::IlluminationCache;
pub use integrator::{Integrator, Lighting, MarchStep, RaySample};
pub use lattice_plan::{lattice_spacing, LatticeFractions, LatticeGroup, LatticePlan, Refinement, MAX_LATTICE_SPACING};
pub use light_source::{LightSource, SurfaceQuery};
pub use many_light::ManyLight;
pub use multiple_scattering::{MultipleScattering, MultipleScatteringSettings, ScatteringPass};
pub use observer::{Observer, Progress, Silent};
pub use path_tracer::{PathTracer, EMISSION_SAMPLES_PER_VOXEL};
pub use pipeline::{bake_frame, check_bake_method, lattice_plan, render_frame, FrameBake, FrameRender, StageTimings};
pub use pixel_samples::PixelSamples;
pub use scatter_field::{scattered_emission, ScatterField};
pub use shutter_camera::ShutterCamera;
pub use shutter_energy::ShutterEnergy;
pub use surface_lighting::SurfaceLighting;
pub use thick_smoke::thick_smoke_shortfall;
