//! What pyrolight says about odd but readable input: each message names what the user wrote and
//! what was done with it, with no empty lists, no 32-bit float artefacts (`inf`, `-0.00`, a
//! `[0.0, 0.0, 0.0]` for `[0, 0, 1e-300]`) and no quoted empty names.

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use pyrolight::vdb::{write_fixture_with_vectors, CacheFile, FixtureGrid, VectorFixtureGrid};

fn pyrolight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pyrolight")).args(args).output().unwrap()
}

/// `render SCENE` with `--set` for each of `set` (an `-o PATH` pair passes as it is).
fn render(scene: &Path, set: &[&str]) -> Output {
    let mut a = vec!["render", scene.to_str().unwrap(), "--progress", "plain"];
    let mut it = set.iter();
    while let Some(&s) = it.next() {
        match s {
            "-o" => a.extend(["-o", it.next().expect("a path after -o")]),
            s => a.extend(["--set", s]),
        }
    }
    pyrolight(&a)
}

#[test]
fn setting_messages_show_what_was_written() {
    let dir = common::scratch("messages_settings");
    let scene = common::small_scene(&dir, "");
    for (set, says) in
        [(vec!["camera.position=[2, -1, 1e300]"], "beyond"), (vec!["camera.up=[0, 0, 1e-300]"], "read as 0")]
    {
        let o = render(&scene, &set);
        let e = common::stderr(&o);
        assert_eq!(o.status.code(), Some(4), "{set:?}: {e}");
        assert!(e.contains(says) && !e.contains("[0.0, 0.0, inf]"), "{set:?}: {e}");
    }
    let surfaced = common::small_scene(&dir, "\n[[surface]]\nposition = [2, 2, 0]\nnormal = [0, 0, 1e-300]\n");
    let o = render(&surfaced, &[]);
    assert_eq!(o.status.code(), Some(4), "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("read as 0"), "{}", common::stderr(&o));
}

#[test]
fn grid_messages_list_and_name_what_the_file_has() {
    let dir = common::scratch("messages_grids");
    let scene = common::small_scene(&dir, "");
    // A scatter grid the file lacks: the message lists the file's grids.
    let o = render(&scene, &["volume.emission.scatter_grid=scatter", "lighting.scattering=false"]);
    let e = common::stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(e.contains("the file has: density (float)"), "{e}");
    // `scatter_grid = ""` unbinds, as `volume.grids.* = ""` does: the frame renders as without it.
    let unbound = dir.join("unbound.exr");
    let o = render(&scene, &["volume.emission.scatter_grid=\"\"", "-o", unbound.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(!common::stderr(&o).contains("scatter_grid"), "{}", common::stderr(&o));
    // Motion blur with the velocity unbound says so, without quoting an empty name.
    let o = render(&scene, &["motion_blur.enabled=true", "volume.grids.velocity=\"\""]);
    let e = common::stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("volume.grids.velocity = \"\" reads none") && !e.contains("''"), "{e}");
}

#[test]
fn a_huge_velocity_is_reported_finite_and_info_checks_vector_grids() {
    let dir = common::scratch("messages_velocity");
    let cache = dir.join("fast.0001.vdb");
    let voxels: Vec<([i32; 3], f32)> = (0..4).flat_map(|i| (0..4).map(move |j| ([10 + i, 10 + j, 10], 0.5))).collect();
    let flame = vec![([11, 11, 10], 0.9)];
    let grids = [
        FixtureGrid { name: "density".into(), voxel_size: 0.1, voxels, ..Default::default() },
        FixtureGrid { name: "flame".into(), voxel_size: 0.1, voxels: flame, ..Default::default() },
    ];
    let fast = |v: f32| VectorFixtureGrid {
        name: "velocity".into(),
        voxel_size: 0.1,
        voxels: vec![([11, 11, 10], [v, v, v])],
        ..Default::default()
    };
    write_fixture_with_vectors(&CacheFile::new(&cache), &grids, &[fast(3e38)]).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [1.15, -2.0, 1.05]\nlook_at = [1.15, 1.15, 1.05]\nresolution = [16, 12]\n\
         [volume]\npath = \"fast.0001.vdb\"\n[render]\nspp = 1\n[motion_blur]\nenabled = true\n",
    )
    .unwrap();
    let o = render(&scene, &["-o", dir.join("fast.exr").to_str().unwrap()]);
    let e = common::stderr(&o);
    assert!(e.contains("the velocity (up to 5.196e38"), "{e}");
    assert!(!e.contains("up to inf"), "{e}");
    // A one-level fire (one voxel) has no filtered density to build: its time is 0.00, not -0.00.
    assert!(e.contains("filtered density 0.00 s") && !e.contains("-0.00"), "{e}");
    // `info` reads vector grids whole and counts their NaN and infinite voxels.
    let bad = dir.join("nan.0001.vdb");
    write_fixture_with_vectors(&CacheFile::new(&bad), &grids, &[fast(f32::NAN)]).unwrap();
    let o = pyrolight(&["info", bad.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let velocity = rows.as_array().unwrap().iter().find(|r| r["name"] == "velocity").expect("a velocity row");
    assert_eq!(velocity["non_finite"], 1, "{velocity}");
    let o = pyrolight(&["info", bad.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("NaN/inf: 1 voxels"));
}

#[test]
fn bakes_are_the_same_bytes_whatever_the_thread_count() {
    let dir = common::scratch("messages_bake_threads");
    let scene = common::small_scene(&dir, "");
    let s = scene.to_str().unwrap();
    let mut bytes = Vec::new();
    // One target (the scene the bake records names it).
    let out = dir.join("bake.vdb");
    for threads in ["1", "2"] {
        let o = pyrolight(&["bake", s, "-q", "-o", out.to_str().unwrap(), "--threads", threads]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(bytes[0] == bytes[1], "the bakes differ byte-wise between 1 and 2 threads");
}
