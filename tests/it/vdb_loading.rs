//! Loading real caches through the shim (issue: foundation). Needs `../shared/data` for the
//! sequence tests; skips them when it is absent.

use crate::common;

use glam::{IVec3, Vec3};
use pyrolight::grid::SparseGrid;
use pyrolight::vdb::{self, CacheFile, FixtureGrid, VdbError};
use pyrolight::volume::{FrameGrids, GridBinding, GridRole};

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Known active voxel counts from `../shared/data/README.md`.
const KNOWN: &[(&str, u64, u64)] = &[
    ("mantaflow64/explosion.0012.vdb", 7628, 4256),
    ("mantaflow64/explosion.0048.vdb", 54027, 0),
    ("mantaflow128/explosion.0016.vdb", 60447, 39961),
    ("mantaflow128/explosion.0020.vdb", 85899, 8383),
    ("mantaflow256/explosion.0016.vdb", 300216, 232856),
];

#[test]
fn every_mantaflow64_frame_loads_with_metadata_counts() {
    let Some(data) = common::shared_data() else { return };
    let mut files: Vec<_> = std::fs::read_dir(data.join("mantaflow64")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), 48, "the whole shot, frames 1-48");
    for path in files {
        let file = CacheFile::new(&path);
        let metas = vdb::list_grids(&file).unwrap();
        let grids = FrameGrids::load(&file, &GridBinding::default(), &GridRole::ALL).unwrap();
        for role in [GridRole::Density, GridRole::Flame] {
            let g = grids.get(role).unwrap_or_else(|| panic!("{file}: no {role:?}"));
            let meta = metas.iter().find(|m| m.name == g.name()).unwrap();
            assert_eq!(g.active_voxels() as i64, meta.file_voxel_count, "{file} {}", g.name());
        }
        assert!(grids.get(GridRole::Temperature).is_some());
    }
}

#[test]
fn known_counts_match_the_data_readme() {
    let Some(data) = common::shared_data() else { return };
    for &(rel, density, flame) in KNOWN {
        let file = CacheFile::new(data.join(rel));
        let raws = vdb::read_float_grids(&file, &names(&["density", "flame"])).unwrap();
        assert_eq!(raws[0].active_voxel_count, density, "{rel} density");
        assert_eq!(raws[1].active_voxel_count, flame, "{rel} flame");
    }
}

#[test]
fn half_float_blosc_and_uncompressed_variants_load() {
    // Two separate bakes of frame 12: Blender's default (half floats, Blosc) and uncompressed
    // float. Both load completely; the half file says so in its metadata.
    let Some(data) = common::shared_data() else { return };
    for (name, half) in [("explosion_half_blosc.0012.vdb", true), ("explosion_full_nocompression.0012.vdb", false)] {
        let file = CacheFile::new(data.join("variants").join(name));
        let metas = vdb::list_grids(&file).unwrap();
        let grids = FrameGrids::load(&file, &GridBinding::default(), &GridRole::ALL).unwrap();
        for (_, g) in grids.roles() {
            let meta = metas.iter().find(|m| m.name == g.name()).unwrap();
            assert_eq!(meta.saved_as_half, half, "{name} {}", g.name());
            assert_eq!(g.active_voxels() as i64, meta.file_voxel_count, "{name} {}", g.name());
            assert!(g.active_voxels() > 3000);
        }
    }
}

fn bundled_density() -> SparseGrid {
    let file = CacheFile::new(common::bundled_frame());
    FrameGrids::load(&file, &GridBinding::default(), &[GridRole::Density]).unwrap().density().unwrap().clone()
}

#[test]
fn sampling_at_centres_midpoints_and_outside() {
    let g = bundled_density();
    assert_eq!(g.active_voxels(), 60447);
    let t = *g.transform();
    let mut checked_mid = 0;
    let mut count = 0;
    g.for_each_voxel(|ijk, v| {
        count += 1;
        if count % 7 != 0 {
            return;
        }
        let centre = t.voxel_centre(ijk);
        let s = g.sample_world(centre);
        assert!((s - v).abs() <= 1e-6 * v.max(1.0), "centre of {ijk}: {s} vs {v}");
        for axis in [IVec3::X, IVec3::Y, IVec3::Z] {
            let n = ijk + axis;
            let mid = (centre + t.voxel_centre(n)) * 0.5;
            let expect = 0.5 * (v + g.value(n));
            let s = g.sample_world(mid);
            assert!((s - expect).abs() <= 1e-5 * expect.max(1e-3), "mid {ijk}+{axis}: {s} vs {expect}");
            checked_mid += 1;
        }
    });
    assert!(checked_mid > 20000);
    // Outside the active region: the background (0), in every direction.
    let (lo, hi) = g.world_bounds().unwrap();
    for p in [lo - Vec3::splat(0.2), hi + Vec3::splat(0.2), Vec3::new(-5.0, 2.0, 2.0), Vec3::new(2.0, 2.0, 40.0)] {
        assert_eq!(g.sample_world(p), g.background());
    }
    assert_eq!(g.background(), 0.0);
}

#[test]
fn active_tiles_read_back_as_voxels() {
    let dir = common::scratch("tiles");
    let file = CacheFile::new(dir.join("tiles.vdb"));
    let grid = FixtureGrid {
        name: "density".into(),
        background: 0.0,
        voxel_size: 0.1,
        voxels: vec![([3, 4, 5], 0.25), ([-9, 0, 2], 0.5)],
        tiles: vec![([16, 0, 0], 2.0), ([24, 8, -8], 3.0)],
        tile_size: 8,
        ..Default::default()
    };
    let big = FixtureGrid {
        name: "flame".into(),
        voxel_size: 0.1,
        tiles: vec![([128, 0, 0], 1.5)],
        tile_size: 128,
        ..Default::default()
    };
    vdb::write_fixture(&file, &[grid, big]).unwrap();
    let raws = vdb::read_float_grids(&file, &names(&["density", "flame"])).unwrap();
    assert_eq!(raws[0].tiles.len(), 2);
    assert_eq!(raws[0].active_voxel_count, 2 + 2 * 512);
    let g = SparseGrid::from_raw(&raws[0]);
    assert_eq!(g.value(IVec3::new(3, 4, 5)), 0.25);
    assert_eq!(g.value(IVec3::new(16, 0, 0)), 2.0);
    assert_eq!(g.value(IVec3::new(23, 7, 7)), 2.0);
    assert_eq!(g.value(IVec3::new(27, 12, -1)), 3.0);
    assert_eq!(g.value(IVec3::new(24, 7, 0)), 0.0);
    // Trilinear inside a tile is the tile value; at its face, half of it.
    assert!((g.sample_index(pyrolight::grid::IndexPoint(Vec3::new(19.5, 3.5, 3.5))) - 2.0).abs() < 1e-6);
    assert!((g.sample_index(pyrolight::grid::IndexPoint(Vec3::new(15.5, 3.0, 3.0))) - 1.0).abs() < 1e-6);
    assert_eq!(g.block_max(IVec3::new(2, 0, 0)), 2.0);
    let f = SparseGrid::from_raw(&raws[1]);
    assert_eq!(f.active_voxels(), 128 * 128 * 128);
    assert_eq!(f.value(IVec3::new(200, 100, 50)), 1.5);
    assert_eq!(f.value(IVec3::new(127, 100, 50)), 0.0);
    let mut n = 0u64;
    f.for_each_voxel(|_, _| n += 1);
    assert_eq!(n, 128 * 128 * 128);
    // The stored blocks are constant: far less memory than the voxels themselves.
    assert!(f.memory_bytes() < 128 * 128 * 128, "{} bytes", f.memory_bytes());
}

fn is_error_free_of_partial_grids(res: Result<Vec<vdb::RawFloatGrid>, VdbError>) -> VdbError {
    match res {
        Ok(g) => panic!("a cut file loaded {} grids", g.len()),
        Err(e) => e,
    }
}

#[test]
fn every_cut_of_a_real_cache_is_an_error() {
    let src = std::fs::read(common::bundled_frame()).unwrap();
    let dir = common::scratch("cuts");
    let cuts = 128;
    let want = names(&["density", "flame", "temperature"]);
    for n in 0..cuts {
        // Spread over the file, including the first bytes and the last byte.
        let at = if n == cuts - 1 { src.len() - 1 } else { n * src.len() / cuts };
        let path = dir.join(format!("cut_{at}.vdb"));
        std::fs::write(&path, &src[..at]).unwrap();
        let file = CacheFile::new(&path);
        let err = is_error_free_of_partial_grids(vdb::read_float_grids(&file, &want));
        let msg = err.to_string();
        assert!(msg.contains(&format!("cut_{at}.vdb")), "{msg}");
        assert!(matches!(err, VdbError::Truncated { .. } | VdbError::NotVdb { .. }), "cut at {at}: {msg}");
        assert!(vdb::list_grids(&file).is_err(), "list_grids accepted a cut at {at}");
        let _ = std::fs::remove_file(&path);
    }
}

#[test]
fn bad_files_and_bad_requests_are_clear_errors() {
    let dir = common::scratch("bad");
    let want = names(&["density"]);
    let empty = CacheFile::new(dir.join("empty.0003.vdb"));
    std::fs::write(&empty.path, b"").unwrap();
    let e = vdb::read_float_grids(&empty, &want).unwrap_err();
    assert!(matches!(e, VdbError::NotVdb { .. }), "{e}");
    assert!(e.to_string().contains("empty.0003.vdb (frame 3)"), "{e}");

    let text = CacheFile::new(dir.join("notes.vdb"));
    std::fs::write(&text.path, "this is not a volume\n".repeat(20)).unwrap();
    assert!(matches!(vdb::read_float_grids(&text, &want).unwrap_err(), VdbError::NotVdb { .. }));

    let missing = CacheFile::new(dir.join("nowhere.vdb"));
    assert!(matches!(vdb::list_grids(&missing).unwrap_err(), VdbError::Missing { .. }));

    let vector = CacheFile::new(dir.join("vector.vdb"));
    vdb::write_vector_fixture(&vector, "velocity").unwrap();
    let e = vdb::read_float_grids(&vector, &names(&["velocity"])).unwrap_err();
    assert!(matches!(&e, VdbError::NotFloat { grid, .. } if grid == "velocity"), "{e}");
    assert!(e.to_string().contains("vec3s"), "{e}");

    let frustum = CacheFile::new(dir.join("frustum.vdb"));
    let g = FixtureGrid {
        name: "density".into(),
        voxel_size: 0.1,
        frustum: true,
        voxels: vec![([1, 1, 1], 1.0)],
        ..Default::default()
    };
    vdb::write_fixture(&frustum, &[g]).unwrap();
    let e = vdb::read_float_grids(&frustum, &want).unwrap_err();
    assert!(matches!(&e, VdbError::NonLinear { grid, .. } if grid == "density"), "{e}");

    let real = CacheFile::new(common::bundled_frame());
    let e = vdb::read_float_grids(&real, &names(&["smoke"])).unwrap_err();
    assert!(matches!(&e, VdbError::GridMissing { grid, .. } if grid == "smoke"), "{e}");
    assert!(e.to_string().contains("density (float)"), "lists what exists: {e}");
    // A vector grid of a real file asked for as float.
    let e = vdb::read_float_grids(&real, &names(&["velocity"])).unwrap_err();
    assert!(matches!(e, VdbError::NotFloat { .. }), "{e}");
}

#[test]
fn nan_and_negative_values_are_rejected_by_name() {
    let dir = common::scratch("values");
    let nan = CacheFile::new(dir.join("nan.0007.vdb"));
    let g = FixtureGrid {
        name: "density".into(),
        voxel_size: 0.1,
        voxels: vec![([0, 0, 0], f32::NAN), ([1, 0, 0], 1.0)],
        ..Default::default()
    };
    vdb::write_fixture(&nan, &[g]).unwrap();
    let e = FrameGrids::load(&nan, &GridBinding::default(), &[GridRole::Density]).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, VdbError::BadValues { .. }) && msg.contains("'density'") && msg.contains("frame 7"), "{msg}");

    let neg = CacheFile::new(dir.join("neg.vdb"));
    let g =
        FixtureGrid { name: "flame".into(), voxel_size: 0.1, voxels: vec![([0, 0, 0], -0.5)], ..Default::default() };
    vdb::write_fixture(&neg, &[g]).unwrap();
    let e = FrameGrids::load(&neg, &GridBinding::default(), &[GridRole::Flame]).unwrap_err();
    assert!(e.to_string().contains("negative"), "{e}");
}

#[test]
fn only_bound_grids_are_loaded() {
    let file = CacheFile::new(common::bundled_frame());
    let binding = GridBinding { temperature: Some(String::new()), ..Default::default() };
    let grids = FrameGrids::load(&file, &binding, &GridRole::ALL).unwrap();
    let loaded: Vec<_> = grids.roles().map(|(_, g)| g.name().to_string()).collect();
    assert_eq!(loaded, vec!["density", "flame"]);
}
