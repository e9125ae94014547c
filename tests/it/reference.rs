//! The `reference` method's shortcut: it evaluates its exact lighting (every voxel light, exact
//! shadows) only at the voxels whose cache the camera march reads. The image must be the one a
//! cache of every voxel gives, bit for bit, and behind an opaque front fewer voxels are
//! evaluated.

use crate::common;

use glam::Vec3;
use pyrolight::emission::EmissionModel;
use pyrolight::lights::emissive_lights;
use pyrolight::medium::Medium;
use pyrolight::render::{
    render_frame, render_image, Camera, IlluminationCache, Integrator, LatticePlan, LightSource, Lighting, Silent,
};
use pyrolight::scene::SceneFile;
use pyrolight::shadow::ExactShadowedTwin;
use pyrolight::vdb::CacheFile;
use pyrolight::volume::FrameGrids;

#[test]
fn the_reference_evaluates_only_the_voxels_the_camera_reads_and_renders_the_image_of_every_voxel() {
    let dir = common::scratch("reference_reads");
    let path = common::small_scene(&dir, "");
    // Dense enough that the march stops inside the ball (σt·h ≈ 16 per voxel at the centre).
    let overrides: Vec<String> =
        ["render.method=reference", "volume.density_scale=400", "camera.resolution=[24, 16]", "render.spp=3"]
            .map(String::from)
            .to_vec();
    let scene = SceneFile::load(&path, &overrides).unwrap();
    let frame = render_frame(&scene, &Silent).unwrap();

    // The same frame with the twin evaluated at every voxel the march could reach.
    let grids = FrameGrids::load_placed(
        &CacheFile::new(dir.join("small.0007.vdb")),
        &scene.volume.grids,
        &scene.volume.roles(),
        &scene.volume.placement(),
    )
    .unwrap();
    let ms = scene.volume.medium();
    let medium = Medium::new(grids.density(), ms);
    let model = EmissionModel::new(&scene.volume.emission, &grids, ms.sigma_a_per_density());
    let lights = emissive_lights(&model);
    let twin = ExactShadowedTwin::new(&lights, &medium, model.voxel_size().unwrap());
    let density = grids.density().unwrap();
    let full = IlluminationCache::build(
        density,
        &LightSource::Reference(&twin),
        &LatticePlan::per_voxel(0..=0),
        false,
        None,
        &|_, _| {},
    );
    let step = scene.render.step * medium.voxel_size();
    // The march the pipeline builds: its step grows to the pixel footprint (`render.footprint`).
    let integrator = Integrator::new(medium, &model, Lighting::Cache(&full), step, Vec3::from(scene.render.background))
        .with_footprint(
            scene.render.footprint * Camera::new(&scene.camera).pixel_footprint(),
            Vec3::from(scene.camera.position),
        );
    let image = render_image(
        &pyrolight::render::film_plan(&scene),
        &|r, _| integrator.trace(r.origin, r.dir, r.jitter, r.time),
        &Silent,
    );

    assert!(
        frame.image.beauty.iter().flatten().zip(image.beauty.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()),
        "the camera-read cache changed the image"
    );
    assert!(frame.image.scattering.iter().flatten().any(|&v| v > 0.0), "nothing scattered: the test shows nothing");
    // The far side of the ball and the voxels outside the frame are not evaluated.
    assert!(
        frame.cache_voxels > 0 && (frame.cache_voxels as f64) < 0.8 * full.voxels() as f64,
        "{} of {} voxels evaluated",
        frame.cache_voxels,
        full.voxels()
    );
}
