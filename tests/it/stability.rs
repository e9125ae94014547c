//! Temporal stability (lgh.md §8): over consecutive frames of a smooth simulation, the LGH
//! image must change as the reference image changes — no flicker or popping of its own.
//! Needs `../shared/data` (mantaflow64 frames 11–13).

use crate::common;

use pyrolight::batch::shot_levels;
use pyrolight::render::{render_frame, FrameImage, Silent};
use pyrolight::scene::SceneFile;

fn difference(a: &FrameImage, b: &FrameImage) -> Vec<[f32; 4]> {
    a.beauty.iter().zip(&b.beauty).map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2], 0.0]).collect()
}

fn norm(v: &[[f32; 4]]) -> f64 {
    v.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) as f64).sum::<f64>().sqrt()
}

#[test]
fn lgh_changes_between_frames_as_the_reference_does() {
    let Some(data) = common::shared_data() else { return };
    let dir = common::scratch("stability");
    let path = dir.join("shot.toml");
    let text = common::dense_m64_text(&data, "{frame:04}") + "\n[output]\npath = \"f.####.exr\"\n";
    std::fs::write(&path, text).unwrap();
    let frames = [11i64, 12, 13];
    let mut base = SceneFile::load(&path, &[]).unwrap();
    let levels = shot_levels(&base, &frames, 0, &pyrolight::render::Silent).unwrap();
    (base.lighting.top_level, base.lighting.shot_fire_level) = (Some(levels.top), Some(levels.fire));
    // Single scattering (the scene's `bounces = 0`), as the reference; the reference images are
    // shared with the other tests of this look.
    let render = |f: i64, merge_dim: f32| {
        let mut s = base.for_frame(f).unwrap();
        s.lighting.merge_dim = merge_dim;
        render_frame(&s, &Silent).unwrap().image
    };
    let reference: Vec<_> = frames.iter().map(|&f| common::dense_m64_reference(&data, f)).collect();
    // Frame-to-frame error of the defaults and with merged dim lights (lgh.md §7: merging must
    // not raise it above 1.1× the defaults'). Measured: merge_dim 0.1 raises the worst pair
    // from 1.04% to 1.07% (1.03×); 0.2 to 1.24% (1.2×, too much: merged lights jump between
    // cells as they cross the threshold).
    let mut worst = [0.0f64; 2];
    for (v, merge_dim) in [0.0, 0.1].into_iter().enumerate() {
        let lgh: Vec<FrameImage> = frames.iter().map(|&f| render(f, merge_dim)).collect();
        for k in 0..frames.len() - 1 {
            let d_lgh = difference(&lgh[k + 1], &lgh[k]);
            let d_ref = difference(&reference[k + 1], &reference[k]);
            let flicker: Vec<[f32; 4]> =
                d_lgh.iter().zip(&d_ref).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2], 0.0]).collect();
            let ratio = norm(&flicker) / norm(&d_ref);
            let change = norm(&d_ref) / norm(&reference[k].beauty);
            eprintln!(
                "merge_dim {merge_dim}: frames {}→{}: reference change {change:.3}, LGH change off by {ratio:.4} of it",
                frames[k],
                frames[k + 1]
            );
            assert!(change > 0.02, "the shot must move between frames");
            // Measured at the defaults (lattice 1): 0.78% (11→12) and 1.04% (12→13); 0.6% and
            // 1.0% before the lattices. Bound 3%.
            assert!(
                ratio < 0.03,
                "merge_dim {merge_dim}: frames {}→{}: LGH frame-to-frame change differs by {ratio} of the reference's",
                frames[k],
                frames[k + 1]
            );
            worst[v] = worst[v].max(ratio);
        }
    }
    assert!(worst[1] <= 1.1 * worst[0], "merged dim lights: {} against {} at the defaults", worst[1], worst[0]);
}
