//! Shot planning: [`plan_frames`] turns the frames a run asks for ([`ShotRequest`]) and the
//! scene into one scene per frame ([`ShotPlan`]), with the shot's levels fixed for every chunk
//! of it (lgh.md §2); [`run_inputs`] lists every file such a run reads.

use std::path::PathBuf;

use super::{shot_levels, BatchObserver, FrameSpec};
use crate::error::Error;
use crate::scene::{expand_frame_pattern, SceneFile};

/// The frames a run asks for, as the farm flags give them (`--frames`, `--shot-frames`,
/// `--frame-offset`, `--skip-existing`; messages name those flags).
#[derive(Debug, Clone, Copy, Default)]
pub struct ShotRequest<'a> {
    /// The frames this task runs (a spec, [`FrameSpec`]); `None`: one frame, no pattern.
    pub frames: Option<&'a str>,
    /// The whole shot the frames belong to (a spec); default the frames themselves.
    pub shot_frames: Option<&'a str>,
    /// Cache frame = shot frame + this.
    pub frame_offset: Option<i64>,
    /// Whether complete outputs are skipped (only in a batch).
    pub skip_existing: bool,
}

/// The frames of a run and the inputs its planning read.
pub struct ShotPlan {
    /// One scene per frame, in order (a single frame without `--frames`).
    pub scenes: Vec<SceneFile>,
    /// The caches the shot's levels were read from: inputs too, though this task may run none.
    pub shot_caches: Vec<PathBuf>,
}

/// The frames `request` asks of `base` (whose output keys, `outputs`, must carry a frame
/// pattern in a batch and none in a single run). In a shot of more than one frame the levels
/// are read from every cache of the shot and fixed in `base` and each frame's scene; `note`
/// hears the line that says so.
pub fn plan_frames(
    request: ShotRequest<'_>,
    base: &mut SceneFile,
    outputs: &[(&str, Option<String>)],
    pool: &rayon::ThreadPool,
    observer: &dyn BatchObserver,
    note: &mut dyn FnMut(&str),
) -> Result<ShotPlan, Error> {
    for (flag, given) in [
        ("--shot-frames", request.shot_frames.is_some()),
        ("--frame-offset", request.frame_offset.is_some()),
        ("--skip-existing", request.skip_existing),
    ] {
        if given && request.frames.is_none() {
            return Err(Error::Usage(format!("{flag} needs --frames (the frames this task runs)")));
        }
    }
    let offset = request.frame_offset.unwrap_or(0);
    let Some(spec) = request.frames else {
        return single_frame(base, outputs);
    };
    let frames = FrameSpec::parse("--frames", spec).map_err(Error::Usage)?;
    let shot = match request.shot_frames {
        Some(s) => FrameSpec::parse("--shot-frames", s).map_err(Error::Usage)?,
        None => frames.clone(),
    };
    let in_shot: rustc_hash::FxHashSet<i64> = shot.frames().iter().copied().collect();
    if let Some(f) = frames.frames().iter().find(|f| !in_shot.contains(f)) {
        return Err(Error::Usage(format!(
            "--frames '{spec}': frame {f} is not in --shot-frames '{}'",
            request.shot_frames.unwrap_or_default()
        )));
    }
    let mut shot_caches = Vec::new();
    if shot.frames().len() > 1 || request.shot_frames.is_some() {
        let mut levels = pool.install(|| shot_levels(base, shot.frames(), offset, observer))?;
        shot_caches = std::mem::take(&mut levels.caches);
        let (fire, unreadable) = (levels.fire, &levels.unreadable);
        // The scene's `top_level` wins over the shot's own.
        let top = base.lighting.top_level.unwrap_or(levels.top);
        let left_out = if unreadable.is_empty() {
            String::new()
        } else {
            format!(" (unreadable, left out: {})", join(unreadable))
        };
        note(&format!(
            "shot: {} frames, hierarchy top level {top} and fire level {fire} for all of them{left_out}",
            shot.frames().len()
        ));
        base.lighting.top_level = Some(top);
        base.lighting.shot_fire_level = Some(fire);
        base.lighting.shot_fire_depth = Some(levels.fire_depth);
    }
    let scenes = frames.frames().iter().map(|&f| base.for_shot_frame(f, offset)).collect::<Result<_, _>>()?;
    Ok(ShotPlan { scenes, shot_caches })
}

/// A run without `--frames`: one frame, so neither the cache nor an output may have a frame
/// pattern.
fn single_frame(base: &SceneFile, outputs: &[(&str, Option<String>)]) -> Result<ShotPlan, Error> {
    if expand_frame_pattern(&base.volume.path, 0).is_some() {
        return Err(Error::Usage(format!(
            "volume.path '{}' has a frame pattern: say which frames to run with --frames (e.g. --frames 16 or --frames 1-48)",
            base.volume.path
        )));
    }
    // An output named with a frame pattern would be written literally, `o.{frame:04}.exr`.
    if let Some((key, path)) =
        outputs.iter().find_map(|(k, p)| p.as_ref().filter(|p| expand_frame_pattern(p, 0).is_some()).map(|p| (k, p)))
    {
        return Err(Error::Usage(format!(
            "{key} '{path}' has a frame pattern: say which frames to run with --frames (e.g. --frames 16)"
        )));
    }
    Ok(ShotPlan { scenes: vec![base.for_single_frame()?], shot_caches: Vec::new() })
}

/// Every file a run reads, which no output may replace: each frame's scene file, camera file
/// and cache ([`SceneFile::input_files`]), and the shot's caches read only for its levels.
pub fn run_inputs(scenes: &[SceneFile], shot_caches: &[PathBuf]) -> Vec<PathBuf> {
    let mut inputs: Vec<PathBuf> = scenes.iter().flat_map(SceneFile::input_files).collect();
    inputs.extend(shot_caches.iter().cloned());
    inputs
}

/// Frames as a spec (`1-3, 7`): consecutive runs as ranges, at most [`MAX_LISTED_RUNS`] of
/// them and then how many frames are left unnamed.
fn join(frames: &[i64]) -> String {
    let mut runs: Vec<(i64, i64)> = Vec::new();
    for &f in frames {
        match runs.last_mut() {
            Some((_, last)) if last.checked_add(1) == Some(f) => *last = f,
            _ => runs.push((f, f)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(MAX_LISTED_RUNS)
        .map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") })
        .collect();
    if runs.len() > MAX_LISTED_RUNS {
        let named: u64 = runs[..MAX_LISTED_RUNS].iter().map(|(a, b)| b.abs_diff(*a) + 1).sum();
        parts.push(format!("and {} more frames", frames.len() as u64 - named));
    }
    parts.join(", ")
}

const MAX_LISTED_RUNS: usize = 12;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Observer;
    use std::path::Path;

    struct Quiet;
    impl Observer for Quiet {
        fn progress(&self, _: &str, _: usize, _: usize) {}
    }
    impl BatchObserver for Quiet {
        fn begin_frame(&self, _: usize, _: usize, _: Option<i64>) {}
        fn end_frame(&self, _: &str) {}
    }

    fn plan(request: ShotRequest<'_>, volume: &str, outputs: &[(&str, Option<String>)]) -> Result<ShotPlan, Error> {
        let mut base = SceneFile::parse(&format!("[volume]\npath = \"{volume}\"\n"), Path::new("s.toml"), &[])?;
        if request.frames.is_some() {
            base.output.path = "o.####.exr".into();
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        plan_frames(request, &mut base, outputs, &pool, &Quiet, &mut |l| panic!("no shot here: {l}"))
    }

    /// The farm flags' usage errors, a single run without patterns, one frame of a batch.
    #[test]
    fn runs_are_planned_from_the_request() {
        let skip = ShotRequest { skip_existing: true, ..Default::default() };
        let e = plan(skip, "x.vdb", &[]).err().unwrap().to_string();
        assert_eq!(e, "--skip-existing needs --frames (the frames this task runs)");
        let e = plan(ShotRequest::default(), "x.####.vdb", &[]).err().unwrap().to_string();
        assert!(e.starts_with("volume.path 'x.####.vdb' has a frame pattern"), "{e}");
        let outputs = [("-o", Some("o.####.vdb".to_string()))];
        let e = plan(ShotRequest::default(), "x.vdb", &outputs).err().unwrap().to_string();
        assert!(e.starts_with("-o 'o.####.vdb' has a frame pattern"), "{e}");
        let single = plan(ShotRequest::default(), "x.vdb", &[]).unwrap();
        assert_eq!((single.scenes.len(), single.shot_caches.len()), (1, 0));
        let one = ShotRequest { frames: Some("16"), frame_offset: Some(2), ..Default::default() };
        let p = plan(one, "x.####.vdb", &[]).unwrap();
        assert_eq!(p.scenes.len(), 1);
        assert_eq!(p.scenes[0].frame, Some(16));
        assert!(p.scenes[0].volume.path.ends_with("x.0018.vdb"), "{}", p.scenes[0].volume.path);
        let outside = ShotRequest { frames: Some("3"), shot_frames: Some("1-2"), ..Default::default() };
        let e = plan(outside, "x.####.vdb", &[]).err().unwrap().to_string();
        assert_eq!(e, "--frames '3': frame 3 is not in --shot-frames '1-2'");
    }

    #[test]
    fn frame_lists_read_as_ranges() {
        assert_eq!(super::join(&[1, 2, 3, 7, 9, 10]), "1-3, 7, 9-10");
        assert_eq!(
            super::join(&[i64::MAX - 1, i64::MAX, i64::MIN]),
            format!("{}-{}, {}", i64::MAX - 1, i64::MAX, i64::MIN)
        );
        let sparse: Vec<i64> = (0..100).map(|i| i * 2).collect();
        assert_eq!(super::join(&sparse), "0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, and 88 more frames");
    }
}
