//! `pyrolight info`, `lights` and `compare`: table and JSON output, exit codes.

use crate::common;

use std::process::Command;

fn pyrolight() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pyrolight"))
}

#[test]
fn info_json_lists_every_grid_with_stats() {
    let out = pyrolight().args(["info", "--json"]).arg(common::bundled_frame()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["density", "flame", "shadow", "temperature", "velocity"]);
    let flame = &rows[1];
    assert_eq!(flame["active_voxels"], 39961);
    assert_eq!(flame["frame"], 16);
    assert!(flame["max"].as_f64().unwrap() > 0.5 && flame["min"].as_f64().unwrap() > 0.0);
    assert!(rows[4]["mean"].is_null(), "no statistics for vector grids");
}

#[test]
fn info_exit_codes() {
    let out = pyrolight().args(["info", "/no/such/file.0001.vdb"]).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/no/such/file.0001.vdb (frame 1)") && err.contains("not found"), "{err}");
    let out = pyrolight().args(["info", "--bogus"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = pyrolight().args(["info"]).arg(common::bundled_frame()).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("temperature") && text.contains("60443"), "{text}");
}

#[test]
fn lights_json_reports_every_level() {
    let out = pyrolight().args(["lights", "--json", "--alpha", "1.5"]).arg(common::bundled_frame()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let levels = r["levels"].as_array().unwrap();
    assert!(levels.len() >= 4);
    let t0 = levels[0]["total_intensity"][0].as_f64().unwrap();
    for (l, lv) in levels.iter().enumerate() {
        assert_eq!(lv["level"], l);
        let h = lv["spacing"].as_f64().unwrap();
        assert!((lv["radius"].as_f64().unwrap() - 1.5 * h).abs() < 1e-6);
        assert!((lv["total_intensity"][0].as_f64().unwrap() / t0 - 1.0).abs() < 1e-5);
        assert!(lv["memory_bytes"].as_u64().unwrap() > 0);
    }
    let out = pyrolight().args(["lights", "--blackbody", "nope"]).arg(common::bundled_frame()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // Binding the emission to another grid by name: a missing one is an input error naming it.
    let out = pyrolight().args(["lights", "--grid", "flame=fire"]).arg(common::bundled_frame()).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("'fire'"));
    let out = pyrolight()
        .args(["lights", "--json", "--grid", "flame=density"])
        .arg(common::bundled_frame())
        .output()
        .unwrap();
    assert!(out.status.success());
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["levels"][0]["lights"].as_u64().unwrap() > 39961, "density has more voxels above 0.01 than flame");
}

#[test]
fn info_counts_non_finite_voxels() {
    use pyrolight::vdb::{write_fixture, CacheFile, FixtureGrid};
    let dir = common::scratch("info-nan");
    let file = dir.join("dirty.0005.vdb");
    let voxels = vec![([0, 0, 0], 0.5), ([1, 0, 0], f32::NAN), ([2, 0, 0], 2.0), ([3, 0, 0], f32::INFINITY)];
    let grids = [
        FixtureGrid { name: "flame".into(), voxel_size: 0.1, voxels, ..Default::default() },
        FixtureGrid { name: "density".into(), voxel_size: 0.1, voxels: vec![([0, 0, 0], 1.0)], ..Default::default() },
    ];
    write_fixture(&CacheFile::new(&file), &grids).unwrap();
    let out = pyrolight().args(["info", "--json"]).arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let flame = rows.as_array().unwrap().iter().find(|r| r["name"] == "flame").unwrap();
    assert_eq!(flame["non_finite"], 2);
    assert_eq!(flame["active_voxels"], 4);
    assert_eq!((flame["min"].as_f64(), flame["max"].as_f64()), (Some(0.5), Some(2.0)));
    let density = rows.as_array().unwrap().iter().find(|r| r["name"] == "density").unwrap();
    assert_eq!(density["non_finite"], 0);

    let out = pyrolight().arg("info").arg(&file).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    let row = lines.iter().position(|l| l.trim_start().starts_with("flame")).expect(&text);
    assert!(lines[row + 1].contains("NaN/inf: 2 voxels"), "{text}");
    assert_eq!(text.matches("NaN/inf").count(), 1, "only the dirty grid is flagged: {text}");
}

#[test]
fn info_says_when_a_file_has_no_grids() {
    use pyrolight::vdb::{write_fixture, CacheFile};
    let dir = common::scratch("info-empty");
    let file = dir.join("nothing.0002.vdb");
    write_fixture(&CacheFile::new(&file), &[]).unwrap();
    let out = pyrolight().arg("info").arg(&file).arg(common::bundled_frame()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let first = text.lines().next().unwrap_or_default();
    assert!(
        first.contains("nothing.0002.vdb") && first.contains("(frame 2)") && first.contains("(no grids)"),
        "{text}"
    );
    assert!(text.contains("explosion.0016.vdb") && text.contains("temperature"), "the next file still prints: {text}");
    let out = pyrolight().args(["info", "--json"]).arg(&file).output().unwrap();
    assert!(out.status.success());
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rows, serde_json::json!([]));
}

/// Writes a float RGBA EXR of `w`×`h` pixels whose pixel (x, y) is `f(x, y)` (grey).
fn write_grey_exr(path: &std::path::Path, w: usize, h: usize, f: impl Fn(usize, usize) -> f32 + Sync) {
    exr::prelude::write_rgba_file(path, w, h, |x, y| {
        let v = f(x, y);
        (v, v, v, 1.0f32)
    })
    .unwrap();
}

#[test]
fn compare_measures_against_a_reference_box_averaged_to_the_image_and_names_bad_inputs() {
    let dir = common::scratch("compare");
    let (reference, image, odd) = (dir.join("ref.exr"), dir.join("img.exr"), dir.join("odd.exr"));
    // Reference 4×2: each 2×2 block averages to 1 (left) and 3 (right); the image 2×1 is (1, 4).
    write_grey_exr(&reference, 4, 2, |x, y| if x < 2 { [0.5, 1.5][(x + y) % 2] } else { [2.0, 4.0][(x + y) % 2] });
    write_grey_exr(&image, 2, 1, |x, _| [1.0, 4.0][x]);
    write_grey_exr(&odd, 3, 1, |_, _| 1.0);
    let out = pyrolight().args(["compare", "--json"]).arg(&reference).arg(&image).output().unwrap();
    assert!(out.status.success(), "{}", common::stderr(&out));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = &rows[0];
    assert_eq!(row["size"], serde_json::json!([2, 1]));
    // metrics.md: RMSE sqrt((0² + 1²)/2) over the reference's mean 2; grey, so luminance alike.
    let expected = (0.5f64).sqrt() / 2.0;
    for key in ["rel_rmse_lum", "rel_rmse_rgb"] {
        assert!((row[key].as_f64().unwrap() - expected).abs() < 1e-6, "{key}: {row}");
    }
    assert!((row["mean_lum_ratio"].as_f64().unwrap() - 1.25).abs() < 1e-6);
    // The table names the image.
    let out = pyrolight().arg("compare").arg(&reference).arg(&image).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("img.exr"));
    // Sizes with no integer factor, and a missing file: input errors naming the file.
    let out = pyrolight().arg("compare").arg(&reference).arg(&odd).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(
        common::stderr(&out).contains("odd.exr") && common::stderr(&out).contains("3×1"),
        "{}",
        common::stderr(&out)
    );
    let out = pyrolight().arg("compare").arg(&reference).arg(dir.join("missing.exr")).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(common::stderr(&out).contains("missing.exr"));
    // NaN or infinite pixels, in the image or the reference, and a black reference
    // are input errors naming the file, not NaN % or 1e298 % with exit 0.
    let (nan, inf, black) = (dir.join("nan.exr"), dir.join("inf.exr"), dir.join("black.exr"));
    write_grey_exr(&nan, 2, 1, |x, _| [1.0, f32::NAN][x]);
    write_grey_exr(&inf, 2, 1, |x, _| [f32::INFINITY, 1.0][x]);
    write_grey_exr(&black, 4, 2, |_, _| 0.0);
    for (r, i, named, why) in [
        (&reference, &nan, "nan.exr", "1 of 2 pixels are NaN or infinite"),
        (&reference, &inf, "inf.exr", "1 of 2 pixels are NaN or infinite"),
        (&nan, &image, "nan.exr", "NaN or infinite"),
        (&black, &image, "black.exr", "the reference is black"),
    ] {
        for json in [false, true] {
            let mut c = pyrolight();
            c.arg("compare");
            if json {
                c.arg("--json");
            }
            let out = c.arg(r).arg(i).output().unwrap();
            assert_eq!(out.status.code(), Some(3), "{}", common::stderr(&out));
            let e = common::stderr(&out);
            assert!(e.contains(named) && e.contains(why), "{e}");
            assert!(out.stdout.is_empty(), "no partial table");
        }
    }
}
