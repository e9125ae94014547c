//! A real farm runtime: the Open Job Description template `jobs/openjd/render_shot.yaml`
//! passes `openjd check` and `openjd run` renders frames 1–6 of mantaflow64 in chunks of 2
//! (three tasks, each with `--shot-frames 1-6 --progress openjd`). Needs the `openjd` CLI
//! (PyPI `openjd-cli`, installed by `.ci/install-deps`) and `../shared/data`; skipped with a
//! message when either is absent (a failure under CI).

use crate::common;

use std::path::Path;
use std::process::Command;

fn openjd() -> Option<Command> {
    match Command::new("openjd").arg("--version").output() {
        Ok(o) if o.status.success() => Some(Command::new("openjd")),
        _ if std::env::var_os("CI").is_some() => panic!("CI is set but `openjd` (pip install openjd-cli) is missing"),
        _ => {
            eprintln!("skipping: `openjd` is not on PATH (pip install openjd-cli)");
            None
        }
    }
}

#[test]
fn openjd_runs_the_shot_template_in_chunks() {
    let Some(data) = common::shared_data() else { return };
    let Some(_) = openjd() else { return };
    let template = Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/openjd/render_shot.yaml");
    let o = openjd().unwrap().arg("check").arg(&template).output().unwrap();
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));

    let dir = common::scratch("openjd_shot");
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let scene = dir.join("shot.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nresolution = [32, 24]\n\n[volume]\npath = \"{}/mantaflow64/explosion.####.vdb\"\n\n\
             [render]\nspp = 1\n\n[output]\npath = \"out/e.####.exr\"\n",
            data.display()
        ),
    )
    .unwrap();
    let o = openjd()
        .unwrap()
        .arg("run")
        .arg(&template)
        .args(["-p", &format!("SceneFile={}", scene.display())])
        .args(["-p", "ShotStart=1", "-p", "ShotEnd=6", "-p", "ChunkSize=2"])
        .args(["-p", &format!("Pyrolight={}", env!("CARGO_BIN_EXE_pyrolight"))])
        .output()
        .unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{log}");
    for chunk in ["Frames(CHUNK[INT]) = 1-2", "Frames(CHUNK[INT]) = 3-4", "Frames(CHUNK[INT]) = 5-6"] {
        assert!(log.contains(chunk), "{chunk}: {log}");
    }
    assert!(log.contains("openjd_progress: 100") && log.contains("openjd_status: frame 6: render"), "{log}");
    // Every task lit with the whole shot's level.
    assert_eq!(log.matches("shot: 6 frames, hierarchy top level").count(), 3, "{log}");
    for f in 1..=6 {
        let exr = dir.join(format!("out/e.{f:04}.exr"));
        assert!(pyrolight::output::check_complete_exr(&exr).is_ok(), "{} missing or partial: {log}", exr.display());
    }
}
