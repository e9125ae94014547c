//! Scene values that would render wrong images are refused by `pyrolight render` before any
//! cache is read: exit code 4, the key named with its line in the file or `(from --set)`.

use crate::common;

use std::path::Path;
use std::process::Command;

/// Runs `pyrolight render -q SCENE ARGS…` on a scene with `body` and returns (exit code, stderr).
fn render(dir: &Path, body: &str, args: &[&str]) -> (Option<i32>, String) {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, format!("[volume]\npath = \"nowhere.0001.vdb\"\n{body}")).unwrap();
    let o =
        Command::new(env!("CARGO_BIN_EXE_pyrolight")).args(["render", "-q"]).arg(&scene).args(args).output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn bad_values_name_the_key_and_its_line() {
    let dir = common::scratch("scene-validation-lines");
    // (scene body after the two [volume] lines, expected "line N: key" and a phrase of the reason)
    let cases = [
        ("[render]\nbackground = [0.1, -0.5, 0]\n", "line 4: render.background", "≥ 0"),
        ("[output]\nexposure = nan\n", "line 4: output.exposure", "finite"),
        ("[output]\nexposure = -inf\n", "line 4: output.exposure", "finite"),
        ("emission.kelvin = { mode = \"linear\", scale = -5 }\n", "line 3: volume.emission.kelvin.scale", "≥ 0"),
        ("emission.kelvin = { mode = \"linear\", offset = inf }\n", "line 3: volume.emission.kelvin.offset", "finite"),
        (
            "[volume.emission.kelvin]\nmode = \"blender_flame\"\nignition = 2\nmax = 1\n",
            "line 6: volume.emission.kelvin.max",
            "ignition",
        ),
        (
            "[volume.emission.kelvin]\nmode = \"blender_flame\"\nthreshold = -0.1\n",
            "line 5: volume.emission.kelvin.threshold",
            "≥ 0",
        ),
        (
            "[volume.emission]\nintensity_grid = \"bogus\"\n",
            "line 4: volume.emission.intensity_grid",
            "flame, temperature, density",
        ),
        ("[volume.emission]\nintensity = 1e30\n", "line 4: volume.emission.intensity", "1e12"),
        ("[lighting]\ntop_level = 64\n", "line 4: lighting.top_level", "64 is above the limit of 30"),
        ("[lighting]\nl_min = 6\ntop_level = 4\n", "line 4: lighting.l_min", "6 is above lighting.top_level (4)"),
        ("[lighting]\nlattice = -1\n", "line 4: lighting.lattice", "must be ≥ 0"),
        ("[lighting]\nmerge_dim = 1.5\n", "line 4: lighting.merge_dim", "must be ≥ 0 and < 1"),
        ("[lighting]\nlattice_ms = -2\n", "line 4: lighting.lattice_ms", "must be ≥ 0"),
        ("[camera]\nfocal_length = 0\n", "line 4: camera.focal_length", "must be > 0 (mm)"),
        ("[camera]\nfocal_length = 50\naperture = -36\n", "line 5: camera.aperture", "must be > 0 (mm)"),
        ("[camera]\npixel_aspect = 0\n", "line 4: camera.pixel_aspect", "must be > 0"),
        ("\n\n[render]\nspp = 0\n", "line 6: render.spp", "≥ 1"),
        // The key written (not a matrix the scene does not set), and a number
        // beyond a 32-bit float named as such (not "inf must be ≥ 0").
        ("[volume.transform]\nscale = 1e-30\n", "line 4: volume.transform.scale", "shrinks the volume to nothing"),
        ("[render]\nmemory_limit = 1e300\n", "line 4: render.memory_limit", "a number beyond ±3.4e38 (read as inf)"),
        ("[render]\ntime_limit = 1e39\n", "line 4: render.time_limit", "a number beyond ±3.4e38"),
        ("[volume.emission]\nintensity = 1e300\n", "line 4: volume.emission.intensity", "a number beyond ±3.4e38"),
        (
            "emission.kelvin = { mode = \"blender_flame\", threshold = 1e300 }\n",
            "line 3: volume.emission.kelvin.threshold",
            "a number beyond ±3.4e38",
        ),
        ("g = -1e300\n", "line 3: volume.g", "a number beyond ±3.4e38 (read as -inf)"),
    ];
    for (body, located, why) in cases {
        let (code, err) = render(&dir, body, &[]);
        assert_eq!(code, Some(4), "{body}: {err}");
        assert!(err.contains(located) && err.contains(why), "{body}: expected '{located}' … '{why}' in: {err}");
        assert!(!err.contains("nowhere"), "validated before the cache is read: {err}");
    }
}

#[test]
fn bad_overrides_say_from_set() {
    let dir = common::scratch("scene-validation-set");
    let (code, err) = render(&dir, "[render]\nspp = 2\n", &["--set", "render.spp=0"]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("render.spp") && err.contains("(from --set)") && !err.contains("line"), "{err}");
    let (code, err) = render(&dir, "", &["--set", "volume.emission.intensity_grid=bogus"]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("volume.emission.intensity_grid: 'bogus'") && err.contains("(from --set)"), "{err}");
    // A typed flag wins over a `--set` of its key and is named as the flag.
    let (code, err) = render(&dir, "", &["--set", "render.spp=3", "--spp", "0"]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("render.spp: 0") && err.contains("(from --spp)") && !err.contains("--set"), "{err}");
    // A bad file value stays located at its line when the overrides set other keys.
    let (code, err) = render(&dir, "[lighting]\ntop_level = 99\n", &["--set", "lighting.alpha=3"]);
    assert_eq!(code, Some(4), "{err}");
    assert!(err.contains("line 4: lighting.top_level: 99"), "{err}");
}
