//! Where the cache sits in the world: voxel centres (`auto` is `cell` for Blender
//! Mantaflow caches), `volume.transform`, and that lights, shadows, the march and `info`
//! bounds follow them: a moved cache renders like the unmoved one seen by the moved camera.

use crate::common;

use std::path::Path;
use std::process::Command;

use glam::{DMat3, DVec3, IVec3, Vec3};
use pyrolight::eval::relative_rmse;
use pyrolight::render::{render_frame, FrameImage, Silent};
use pyrolight::scene::SceneFile;
use pyrolight::vdb::CacheFile;
use pyrolight::volume::{FrameGrids, GridBinding, GridPlacement, GridRole, VolumeTransform, VoxelCenters};

const H: f32 = 0.05;

fn render(scene: &SceneFile) -> FrameImage {
    render_frame(scene, &Silent).unwrap().image
}

fn load(path: &Path, centers: VoxelCenters) -> FrameGrids {
    let placement = GridPlacement::new(centers, &VolumeTransform::default());
    FrameGrids::load_placed(&CacheFile::new(path), &GridBinding::default(), &GridRole::ALL, &placement).unwrap()
}

#[test]
fn auto_places_mantaflow_caches_at_cell_centres_and_others_at_the_index() {
    let dir = common::scratch("placement_auto");
    let (plain, manta) = (dir.join("plain.vdb"), dir.join("manta.vdb"));
    common::write_small_explosion(&plain);
    common::write_small_explosion_as(&manta, [80, 80, 60]);
    let ijk = IVec3::new(40, 41, 30);
    let at = |g: &FrameGrids| g.density().unwrap().transform().voxel_centre(ijk);
    let index_point = ijk.as_vec3() * H;
    let cell_point = (ijk.as_vec3() + Vec3::splat(0.5)) * H;
    for (path, centers, expect) in [
        (&plain, VoxelCenters::Auto, index_point),
        (&manta, VoxelCenters::Auto, cell_point),
        (&manta, VoxelCenters::Index, index_point),
        (&plain, VoxelCenters::Cell, cell_point),
    ] {
        let g = load(path, centers);
        assert!((at(&g) - expect).length() < 1e-6, "{centers:?} {}: {} vs {expect}", path.display(), at(&g));
        // Every grid of the frame moves together.
        let flame = g.get(GridRole::Flame).unwrap().transform().voxel_centre(ijk);
        assert_eq!(flame, at(&g));
    }
    assert!(load(&manta, VoxelCenters::Auto).placement_reason.contains("Mantaflow metadata"));
    // The real caches, written by Blender's own writer (full and half/Blosc formats).
    let mut caches = vec![common::bundled_frame()];
    if let Some(data) = common::shared_data() {
        caches.push(data.join("mantaflow64/explosion.0012.vdb"));
        caches.push(data.join("variants/explosion_half_blosc.0012.vdb"));
    }
    for c in caches {
        assert_eq!(load(&c, VoxelCenters::Auto).placement.voxel_centers, VoxelCenters::Cell, "{}", c.display());
    }
}

#[test]
fn info_bounds_follow_the_voxel_centres() {
    let frame = common::bundled_frame();
    let bounds = |centers: &str| -> Vec<(String, [f64; 3], [f64; 3], String)> {
        let o = Command::new(env!("CARGO_BIN_EXE_pyrolight"))
            .args(["info", "--json", "--voxel-centers", centers])
            .arg(&frame)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", common::stderr(&o));
        let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let v3 = |v: &serde_json::Value| -> [f64; 3] { std::array::from_fn(|i| v[i].as_f64().unwrap()) };
        rows.as_array()
            .unwrap()
            .iter()
            .map(|r| {
                let name = r["name"].as_str().unwrap().to_string();
                (name, v3(&r["world_min"]), v3(&r["world_max"]), r["voxel_centers"].as_str().unwrap().to_string())
            })
            .collect()
    };
    let (auto, index, cell) = (bounds("auto"), bounds("index"), bounds("cell"));
    let h = 4.0 / 128.0;
    for ((a, i), c) in auto.iter().zip(&index).zip(&cell) {
        assert_eq!((a.3.as_str(), i.3.as_str(), c.3.as_str()), ("cell", "index", "cell"), "{}", a.0);
        for k in 0..3 {
            assert!(
                (a.1[k] - i.1[k] - h / 2.0).abs() < 1e-9 && (a.2[k] - i.2[k] - h / 2.0).abs() < 1e-9,
                "{a:?} {i:?}"
            );
            assert_eq!(a.1[k], c.1[k]);
        }
    }
    // Index placement: voxel i covers [i − ½, i + ½]·h, so the density's lowest corner is (min − ½)·h.
    let d = index.iter().find(|r| r.0 == "density").unwrap();
    assert!(d.1.iter().all(|&x| ((x / h + 0.5).round() - (x / h + 0.5)).abs() < 1e-6), "{d:?}");
}

/// Overrides that move the camera of `common::small_scene` by `f` (a point map) and turn its
/// up vector by `turn`.
fn camera_moved(f: impl Fn(DVec3) -> DVec3, turn: impl Fn(DVec3) -> DVec3) -> Vec<String> {
    let s = SceneFile::load(&common::small_scene(&common::scratch("placement_probe"), ""), &[]).unwrap();
    let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    let list = |p: DVec3| format!("[{}, {}, {}]", p.x, p.y, p.z);
    vec![
        format!("camera.position={}", list(f(v(s.camera.position)))),
        format!("camera.look_at={}", list(f(v(s.camera.look_at)))),
        format!("camera.up={}", list(turn(v(s.camera.up)))),
    ]
}

/// A cell-placed cache (the Mantaflow-like fixture, `auto`) against the same cache placed at
/// the index and seen by a camera moved by −h/2 on every axis: the same image, with the LGH
/// (its lattices follow the emitting grid) and both lighting placements.
#[test]
fn cell_placement_renders_like_index_placement_from_a_shifted_camera() {
    let dir = common::scratch("placement_cell_render");
    let scene = common::small_scene(&dir, "");
    common::write_small_explosion_as(&dir.join("small.0007.vdb"), [80, 80, 60]);
    for placement in ["cache", "sample"] {
        let p = format!("lighting.placement={placement}");
        let cell = render(&SceneFile::load(&scene, std::slice::from_ref(&p)).unwrap());
        let mut o = camera_moved(|x| x - DVec3::splat(H as f64 / 2.0), |u| u);
        o.extend([p.clone(), "volume.voxel_centers=index".into()]);
        let index = render(&SceneFile::load(&scene, &o).unwrap());
        let unshifted = render(&SceneFile::load(&scene, &[p, "volume.voxel_centers=index".into()]).unwrap());
        let (same, moved) = (relative_rmse(&cell.rgb(), &index.rgb()), relative_rmse(&cell.rgb(), &unshifted.rgb()));
        eprintln!("{placement}: cell vs index from the shifted camera {same:.2e}; vs the unshifted camera {moved:.2e}");
        // Measured: 1.3e-6 (float rounding) against 0.58 for the half-voxel offset.
        assert!(same < 1e-4, "{placement}: {same}");
        assert!(moved > 100.0 * same.max(1e-6), "{placement}: the half voxel must show ({moved})");
    }
}

/// A translated, rotated and uniformly scaled cache against the untransformed cache seen by the
/// correspondingly moved camera. σt and ε are per unit length, so the scaled cache has them
/// divided by the scale (then every optical depth and radiance is the same). The reference
/// method (every light, exact shadows) is equivariant; the LGH's lattices and cube maps are
/// world-axis aligned, so with a rotation it agrees within its own approximation error.
#[test]
fn transformed_cache_renders_like_the_moved_camera() {
    let dir = common::scratch("placement_transform");
    let scene = common::small_scene(&dir, "");
    let (t, r, s) = ([0.7, -1.3, 2.1], [30.0, -20.0, 50.0], 1.5);
    let srt = VolumeTransform { translate: t, rotate: r, scale: pyrolight::volume::Scale::Uniform(s), matrix: None };
    let rot = |v: DVec3| {
        let [rx, ry, rz] = r.map(f64::to_radians);
        DMat3::from_rotation_z(rz) * DMat3::from_rotation_y(ry) * DMat3::from_rotation_x(rx) * v
    };
    let mut moved = camera_moved(|p| srt.apply_point(p), rot);
    moved.extend([
        format!("volume.transform.translate={t:?}"),
        format!("volume.transform.rotate={r:?}"),
        format!("volume.transform.scale={s}"),
        format!("volume.density_scale={}", 4.0 / s),
        format!("volume.emission.intensity={}", 1.0 / s),
    ]);
    // (method, bound). Measured: 2.4e-6 for the reference (float rounding); the LGH with single
    // scattering 6.0e-3 with the rotation alone, 1.5e-6 with translation or scale alone (its
    // lattices follow the grid); with the default multiple scattering 1.2e-2 (its passes' coarser
    // lattices rotate with the world, not the grid).
    for (method, bound) in [("reference", 1e-4), ("lgh single", 1e-2), ("lgh", 2e-2)] {
        let mut m = vec![format!("render.method={}", method.split(' ').next().unwrap())];
        if method.ends_with("single") {
            m.push("lighting.bounces=0".into());
        }
        let base = render(&SceneFile::load(&scene, &m).unwrap());
        let mut o = moved.clone();
        o.extend(m);
        let placed = render(&SceneFile::load(&scene, &o).unwrap());
        let e = relative_rmse(&placed.rgb(), &base.rgb());
        let mean: f32 = base.beauty.iter().map(|p| p[0] + p[1] + p[2]).sum();
        eprintln!("{method}: transformed vs moved camera relative RMSE {e:.2e}");
        assert!(mean > 0.0 && e < bound, "{method}: {e}");
    }
    // (volume.transform.matrix gives the same map: the unit tests of VolumeTransform.)
}

#[test]
fn bad_transforms_are_scene_errors_with_the_key_and_line() {
    let dir = common::scratch("placement_errors");
    let scene = common::small_scene(&dir, "");
    let text = std::fs::read_to_string(&scene).unwrap();
    let bad = text.replace(
        "density_scale = 4.0\n",
        "density_scale = 4.0\ntransform = { matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 2, 3, 1]] }\n",
    );
    let e = SceneFile::parse(&bad, &scene, &[]).unwrap_err().to_string();
    assert!(e.contains("line 10: volume.transform.matrix") && e.contains("[0, 0, 0, 1]"), "{e}");
    let e = SceneFile::parse(&text, &scene, &["volume.transform.scale=[1, 0, 1]".into()]).unwrap_err().to_string();
    assert!(e.contains("volume.transform.scale") && e.contains("(from --set)"), "{e}");
    let e = SceneFile::parse(&text, &scene, &["volume.voxel_centers=middle".into()]).unwrap_err().to_string();
    assert!(e.contains("voxel_centers") && e.contains("middle"), "{e}");
}
