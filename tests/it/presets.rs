//! Host presets: `volume.preset` gives the grid names and Kelvin mapping of the
//! simulation tool a cache comes from, under whatever the scene says. Synthetic caches with
//! each tool's grid names and value ranges.

use crate::common;

use std::path::Path;

use glam::IVec3;
use pyrolight::emission::{Blackbody, BlackbodyMode, ColorSpace, EmissionModel};
use pyrolight::render::{render_frame, Silent};
use pyrolight::scene::SceneFile;
use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};
use pyrolight::volume::{FrameGrids, GridRole};

/// A Houdini Pyro-like cache, voxel 0.05 around (2, 2, 1.5): `density` 0…1, `temperature`
/// 0…2 (ambient 0, Houdini's range), and the fire as `heat` 0…1 (older Pyro's name; Sparse Pyro
/// calls it `flame`).
fn write_houdini_like(path: &Path, flame_name: &str) {
    let (mut density, mut temperature, mut flame) = (Vec::new(), Vec::new(), Vec::new());
    for i in -8..=8 {
        for j in -8..=8 {
            for k in -8..=8 {
                let r = ((i * i + j * j + k * k) as f32).sqrt();
                let c = [i + 40, j + 40, k + 30];
                if r <= 8.0 {
                    density.push((c, 0.6 * (1.0 - r / 9.0)));
                    temperature.push((c, 2.0 * (1.0 - r / 8.0)));
                }
                if r <= 4.0 {
                    flame.push((c, 1.0 - r / 5.0));
                }
            }
        }
    }
    let grid = |name: &str, voxels| FixtureGrid { name: name.into(), voxel_size: 0.05, voxels, ..Default::default() };
    write_fixture(
        &CacheFile::new(path),
        &[grid("density", density), grid("temperature", temperature), grid(flame_name, flame)],
    )
    .unwrap();
}

fn scene(dir: &Path, extra: &str) -> SceneFile {
    let text = format!(
        "[camera]\nposition = [2.0, -1.0, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 30.0\nresolution = [32, 24]\n\n\
         [volume]\npath = \"pyro.0001.vdb\"\n{extra}\n[render]\nspp = 1\n"
    );
    SceneFile::parse(&text, &dir.join("scene.toml"), &[]).unwrap()
}

#[test]
fn houdini_pyro_binds_its_fields_and_maps_temperature_to_kelvin() {
    let dir = common::scratch("preset_houdini");
    write_houdini_like(&dir.join("pyro.0001.vdb"), "heat");
    let s = scene(&dir, "preset = \"houdini_pyro\"\n");
    let grids = FrameGrids::load(&s.cache_file(), &s.volume.grids, &GridRole::ALL).unwrap();
    // `heat` is Houdini's fire, not a temperature.
    assert_eq!(grids.get(GridRole::Flame).unwrap().name(), "heat");
    assert_eq!(grids.get(GridRole::Temperature).unwrap().name(), "temperature");
    let model = EmissionModel::new(&s.volume.emission, &grids, s.volume.medium().sigma_a_per_density());
    let bb = Blackbody::new(BlackbodyMode::Cycles, ColorSpace::Rec709);
    let t = grids.get(GridRole::Temperature).unwrap();
    for ijk in [IVec3::new(40, 40, 30), IVec3::new(43, 40, 30), IVec3::new(40, 46, 31)] {
        let value = t.sample_index(pyrolight::grid::IndexPoint(ijk.as_vec3()));
        let expect = bb.radiance(400.0 + 1300.0 * value);
        let got = model.voxel_emission(ijk, value);
        assert!((got - expect).length() <= 1e-5 * expect.length().max(1e-12), "{ijk}: {got} vs {expect}");
    }
    // The centre (temperature 2) is at 3000 K: it emits; the edge (≈ 0) is at 400 K: it does not.
    assert!(model.voxel_emission(IVec3::new(40, 40, 30), 2.0).max_element() > 1.0);
    assert_eq!(model.voxel_emission(IVec3::new(48, 40, 30), 0.0), glam::Vec3::ZERO);
    let image = render_frame(&s, &Silent).unwrap().image;
    assert!(image.emission.iter().any(|p| p[0] > 0.0));

    // The Blender preset on the same cache reads `heat` as a temperature and finds no flame.
    let blender = scene(&dir, "");
    let grids = FrameGrids::load(&blender.cache_file(), &blender.volume.grids, &GridRole::ALL).unwrap();
    assert!(grids.get(GridRole::Flame).is_none());
    assert_eq!(grids.get(GridRole::Temperature).unwrap().name(), "temperature");
}

#[test]
fn the_scene_wins_over_the_preset() {
    let dir = common::scratch("preset_override");
    write_houdini_like(&dir.join("pyro.0001.vdb"), "flame");
    let own = scene(
        &dir,
        "preset = \"houdini_pyro\"\nemission.kelvin = { mode = \"linear\", grid = \"flame\", scale = 2000, offset = 500 }\n",
    );
    assert_eq!(own.volume.emission.kelvin.kelvin(1.0), Some(2500.0));
    assert_eq!(own.volume.emission.kelvin.source(), GridRole::Flame);
    let preset = scene(&dir, "preset = \"houdini_pyro\"\n");
    assert_eq!(preset.volume.emission.kelvin.kelvin(1.0), Some(1700.0));
    // An explicit grid name is used whatever the preset's names.
    let named = scene(&dir, "preset = \"houdini_pyro\"\ngrids = { flame = \"density\" }\n");
    let grids = FrameGrids::load(&named.cache_file(), &named.volume.grids, &[GridRole::Flame]).unwrap();
    assert_eq!(grids.get(GridRole::Flame).unwrap().name(), "density");
    // --set picks a preset too, and an unknown one is an error naming the key.
    let s =
        SceneFile::parse("[volume]\npath = \"x.vdb\"\n", &dir.join("s.toml"), &["volume.preset=houdini_pyro".into()]);
    assert_eq!(s.unwrap().volume.emission.kelvin.kelvin(0.0), Some(400.0));
    let e =
        SceneFile::parse("[volume]\npath = \"x.vdb\"\npreset = \"embergen2\"\n", &dir.join("s.toml"), &[]).unwrap_err();
    assert!(e.to_string().contains("embergen2") && e.to_string().contains("line 3"), "{e}");
}

#[test]
fn blender_mantaflow_is_the_default_preset() {
    let Some(data) = common::shared_data() else { return };
    let text = format!("[volume]\npath = \"{}\"\n", data.join("mantaflow64/explosion.0012.vdb").display());
    let (default, explicit) = (
        SceneFile::parse(&text, Path::new("s.toml"), &[]).unwrap(),
        SceneFile::parse(&text, Path::new("s.toml"), &["volume.preset=blender_mantaflow".into()]).unwrap(),
    );
    assert_eq!(default.volume.emission, explicit.volume.emission);
    let grids = FrameGrids::load(&default.cache_file(), &default.volume.grids, &GridRole::ALL).unwrap();
    assert_eq!(grids.get(GridRole::Flame).unwrap().name(), "flame");
    // Blender's flame mapping: flame 1 is 3000 K.
    assert_eq!(default.volume.emission.kelvin.kelvin(1.0), Some(3000.0));
}
