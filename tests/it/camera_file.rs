//! A moving camera: `camera.file`, per-frame camera values from a JSON file, over a
//! frame range renders each frame as a single render with that frame's camera would.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use glam::{DMat3, DVec3};
use pyrolight::eval::relative_rmse;

fn pyrolight(args: &[&str], scene: &Path, set: &[String]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pyrolight"));
    c.args(["render", "-q"]).args(args).arg(scene);
    for s in set {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

/// The beauty RGB of an EXR.
fn rgb(path: &Path) -> Vec<[f32; 3]> {
    common::read_exr_rgb(path).2
}

const CAMERA: &str = r#"{ "frames": [
  { "frame": 1, "position": [2.0, -1.0, 1.5], "look_at": [2.0, 2.0, 1.5], "fov": 30 },
  { "frame": 2, "position": [2.3, -0.9, 1.6], "rotation": [88.0, 0.0, 6.0] },
  { "frame": 3, "position": [1.6, -1.1, 1.4], "look_at": [2.05, 2.0, 1.5], "up": [0.1, 0.0, 1.0],
    "focal_length": 60, "aperture": 36 }
] }"#;

#[test]
fn an_animated_camera_renders_like_single_frames_with_its_cameras() {
    let dir = common::scratch("camera_file");
    let scene = common::small_scene(&dir, "");
    for f in 1..=3 {
        std::fs::copy(dir.join("small.0007.vdb"), dir.join(format!("small.{f:04}.vdb"))).unwrap();
    }
    std::fs::write(dir.join("cam.json"), CAMERA).unwrap();
    let shot = [
        "volume.path=small.####.vdb".to_string(),
        "output.path=out/anim.####.exr".into(),
        "output.png=".into(),
        "camera.file=cam.json".into(),
    ];
    let o = pyrolight(&["--frames", "1-3"], &scene, &shot);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // Frame 2's rotation as a look-at camera: Blender's camera looks down its −Z with +Y up.
    let r = DMat3::from_rotation_z(6f64.to_radians()) * DMat3::from_rotation_x(88f64.to_radians());
    let p2 = DVec3::new(2.3, -0.9, 1.6);
    let (l2, u2) = (p2 + r * DVec3::NEG_Z, r * DVec3::Y);
    let v = |d: DVec3| format!("[{}, {}, {}]", d.x as f32, d.y as f32, d.z as f32);
    let singles: [Vec<String>; 3] = [
        vec![
            "camera.position=[2.0, -1.0, 1.5]".into(),
            "camera.look_at=[2.0, 2.0, 1.5]".into(),
            "camera.fov=30".into(),
        ],
        vec![format!("camera.position={}", v(p2)), format!("camera.look_at={}", v(l2)), format!("camera.up={}", v(u2))],
        vec![
            "camera.position=[1.6, -1.1, 1.4]".into(),
            "camera.look_at=[2.05, 2.0, 1.5]".into(),
            "camera.up=[0.1, 0.0, 1.0]".into(),
            "camera.focal_length=60".into(),
            "camera.aperture=36".into(),
        ],
    ];
    let mut images = Vec::new();
    for (i, cam) in singles.iter().enumerate() {
        let f = i + 1;
        let mut set = vec![
            format!("volume.path=small.{f:04}.vdb"),
            format!("output.path=out/single.{f}.exr"),
            "output.png=".into(),
        ];
        set.extend(cam.iter().cloned());
        // The scene's [camera] has fov = 30; a focal length only sets the view without it.
        let text = std::fs::read_to_string(&scene).unwrap().replace("fov = 30.0\n", "");
        let single_scene = dir.join("single.toml");
        std::fs::write(&single_scene, if f == 3 { text } else { std::fs::read_to_string(&scene).unwrap() }).unwrap();
        let o = pyrolight(&[], &single_scene, &set);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let (anim, single) =
            (rgb(&dir.join(format!("out/anim.{f:04}.exr"))), rgb(&dir.join(format!("out/single.{f}.exr"))));
        let e = relative_rmse(&anim, &single);
        eprintln!("frame {f}: animated vs single relative RMSE {e:.2e}");
        if f == 2 {
            // Rotation → look-at, computed here and in pyrolight: measured identical (0).
            assert!(e < 1e-4, "frame {f}: {e}");
        } else {
            assert_eq!(anim, single, "frame {f}");
        }
        images.push(anim);
    }
    // The camera moved: the frames differ.
    assert!(relative_rmse(&images[0], &images[1]) > 0.05 && relative_rmse(&images[0], &images[2]) > 0.05);
}

#[test]
fn camera_file_errors_name_the_file_the_frame_and_the_line() {
    let dir = common::scratch("camera_file_errors");
    let scene = common::small_scene(&dir, "");
    std::fs::write(dir.join("cam.json"), CAMERA).unwrap();
    let set = |extra: &[&str]| -> Vec<String> {
        let mut v = vec!["camera.file=cam.json".to_string(), "output.png=".into()];
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    // A single render picks the frame in the cache's name (7): the file has none.
    let o = pyrolight(&[], &scene, &set(&[]));
    assert_eq!(o.status.code(), Some(4), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("camera.file cam.json: has no frame 7 (it has 3 frames, 1 to 3)"),
        "{}",
        common::stderr(&o)
    );
    // A range beyond the file fails before any frame renders.
    let o =
        pyrolight(&["--frames", "2-4"], &scene, &set(&["volume.path=small.####.vdb", "output.path=out/f.####.exr"]));
    assert_eq!(o.status.code(), Some(4), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("has no frame 4"), "{}", common::stderr(&o));
    assert!(common::listing(&dir.join("out")).is_empty());
    // The shot may be longer than the frames this task renders and the camera file covers.
    std::fs::copy(dir.join("small.0007.vdb"), dir.join("small.0003.vdb")).unwrap();
    std::fs::copy(dir.join("small.0007.vdb"), dir.join("small.0004.vdb")).unwrap();
    let shot = set(&["volume.path=small.####.vdb", "output.path=out/f.####.exr"]);
    let o = pyrolight(&["--frames", "3", "--shot-frames", "3-4"], &scene, &shot);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // A misspelt key: the JSON line; a bad value: the frame and the camera key.
    std::fs::write(
        dir.join("bad.json"),
        "{\"frames\": [\n  {\"frame\": 7, \"position\": [0, 0, 0],\n   \"lookat\": [0, 1, 0]}]}",
    )
    .unwrap();
    let o = pyrolight(&[], &scene, &["camera.file=bad.json".into()]);
    assert!(common::stderr(&o).contains("lookat") && common::stderr(&o).contains("line 3"), "{}", common::stderr(&o));
    std::fs::write(
        dir.join("fov.json"),
        r#"{"frames": [{"frame": 7, "position": [0, 0, 0], "look_at": [0, 1, 0], "fov": 200}]}"#,
    )
    .unwrap();
    let o = pyrolight(&[], &scene, &["camera.file=fov.json".into()]);
    assert_eq!(o.status.code(), Some(4));
    assert!(common::stderr(&o).contains("frame 7: camera.fov"), "{}", common::stderr(&o));
    let o = pyrolight(&[], &scene, &["camera.file=missing.json".into()]);
    assert!(common::stderr(&o).contains("camera.file missing.json: cannot read"), "{}", common::stderr(&o));
}
