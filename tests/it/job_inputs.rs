//! Every job (`render`, `bake`, `lights --usd`) checks its outputs against one list of inputs —
//! the scene file, its camera file (`camera.file`) and the caches — so that none writes over a
//! file it reads: each refusal is exit 5 before any work, the input untouched.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

fn pyrolight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pyrolight")).args(args).output().unwrap()
}

/// A camera file covering frame 7 of the small explosion, named `name` in `dir`.
fn camera_file(dir: &Path, name: &str) -> Vec<u8> {
    let text = br#"{ "frames": [ { "frame": 7, "position": [2.0, -1.0, 1.5], "look_at": [2.0, 2.0, 1.5] } ] }"#;
    std::fs::write(dir.join(name), text).unwrap();
    text.to_vec()
}

#[test]
fn no_job_writes_over_the_scenes_camera_file() {
    let dir = common::scratch("job_inputs");
    let scene = common::small_scene(&dir, "");
    let scene = scene.to_str().unwrap();
    let at = |name: &str| dir.join(name).display().to_string();
    // (camera file name, the job's arguments)
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("cam.vdb", vec!["bake".into(), scene.into(), "-o".into(), at("cam.vdb")]),
        ("cam.exr", vec!["render".into(), scene.into(), "-o".into(), at("cam.exr")]),
        (
            "cam.0007.vdb",
            vec![
                "bake".into(),
                scene.into(),
                "--frames".into(),
                "7".into(),
                "--set".into(),
                "volume.path=small.####.vdb".into(),
                "-o".into(),
                at("cam.####.vdb"),
            ],
        ),
        ("cam.jsonl", vec!["bake".into(), scene.into(), "-o".into(), at("b.vdb"), "--stats".into(), at("cam.jsonl")]),
        ("rig.json", vec!["lights".into(), scene.into(), "--usd".into(), at("rig.usda")]),
        ("cam.usda", vec!["lights".into(), scene.into(), "--usd".into(), at("cam.usda")]),
    ];
    for (camera, args) in &cases {
        let text = camera_file(&dir, camera);
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        let set = format!("camera.file={camera}");
        if a[0] != "lights" {
            a.extend(["-q", "--set", &set]);
        }
        // `lights` reads the scene file as it is: give it one naming the camera file.
        let lights_scene = dir.join("lights.toml");
        if a[0] == "lights" {
            let mut s = std::fs::read_to_string(scene).unwrap();
            s = s.replacen("[camera]\n", &format!("[camera]\nfile = \"{camera}\"\n"), 1);
            std::fs::write(&lights_scene, s).unwrap();
            a[1] = lights_scene.to_str().unwrap();
        }
        let o = pyrolight(&a);
        let e = common::stderr(&o);
        assert_eq!(o.status.code(), Some(5), "{args:?}: {e}");
        assert!(e.contains("never writes over its inputs") && e.contains(camera), "{args:?}: {e}");
        assert_eq!(std::fs::read(dir.join(camera)).unwrap(), text, "{camera} is untouched");
        let _ = std::fs::remove_file(&lights_scene);
    }
}
