//! [`merge_dim_lights`]: the companion notes' "drop dim lights from the fine levels"
//! (`../shared/design/lgh.md` §7) without losing their power. At a fine level, lights dimmer
//! than a fraction of the level's brightest are not dropped but merged: the dim lights of each
//! cell of the next level's grid become one light with their summed intensity at their
//! luminance-weighted centre. The level's total is unchanged (to rounding), the coarser levels
//! (built from every level-0 light) are untouched, and the level has fewer lights to visit.

use glam::{DVec3, IVec3, Vec3};
use rustc_hash::FxHashMap;

use crate::lights::PointLight;

/// Merges the lights of `lights` whose luminance (weights `lum`) is below `threshold` times the
/// brightest, cell by cell of the grid of spacing `cell` from `origin`. Bright lights keep
/// their order; the merged lights follow in cell order (deterministic).
pub fn merge_dim_lights(lights: &[PointLight], threshold: f32, origin: Vec3, cell: f32, lum: Vec3) -> Vec<PointLight> {
    let max_y = lights.iter().map(|l| lum.dot(l.intensity)).fold(0.0f32, f32::max);
    let cut = threshold * max_y;
    if !(cut > 0.0) {
        return lights.to_vec();
    }
    let mut out = Vec::with_capacity(lights.len());
    // Per cell: Σ I, Σ Y·p, Σ Y, Σ p, count.
    let mut cells: FxHashMap<IVec3, (DVec3, DVec3, f64, DVec3, u32)> = FxHashMap::default();
    for l in lights {
        let y = lum.dot(l.intensity);
        if y >= cut {
            out.push(*l);
            continue;
        }
        let k = ((l.position - origin) / cell).floor().as_ivec3();
        let c = cells.entry(k).or_default();
        let p = l.position.as_dvec3();
        c.0 += l.intensity.as_dvec3();
        c.1 += p * y as f64;
        c.2 += y as f64;
        c.3 += p;
        c.4 += 1;
    }
    let mut merged: Vec<(IVec3, PointLight)> = cells
        .into_iter()
        .map(|(k, (i, yp, y, p, n))| {
            let position = if y > 0.0 { yp / y } else { p / n as f64 };
            (k, PointLight { position: position.as_vec3(), intensity: i.as_vec3() })
        })
        .collect();
    merged.sort_unstable_by_key(|(k, _)| (k.x, k.y, k.z));
    out.extend(merged.into_iter().map(|(_, l)| l));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize) -> Vec<PointLight> {
        (0..n)
            .map(|i| {
                let f = i as f32;
                PointLight {
                    position: Vec3::new((f * 0.37).sin() * 2.0, (f * 0.11).cos() * 2.0, f * 0.0001),
                    // Luminances spread over four decades.
                    intensity: Vec3::splat(10f32.powf(-4.0 * ((f * 0.618).fract()))),
                }
            })
            .collect()
    }

    #[test]
    fn merging_keeps_the_total_and_the_bright_lights() {
        // lgh.md §7: dim lights leave the fine level, their power does not.
        let lights = cloud(20_000);
        let lum = Vec3::new(0.2126, 0.7152, 0.0722);
        let merged = merge_dim_lights(&lights, 0.01, Vec3::ZERO, 0.5, lum);
        assert!(merged.len() * 10 < lights.len() * 6, "{} of {}", merged.len(), lights.len());
        let total = |ls: &[PointLight]| ls.iter().fold(DVec3::ZERO, |s, l| s + l.intensity.as_dvec3());
        let (a, b) = (total(&lights), total(&merged));
        assert!(((a - b).abs() / a).max_element() < 1e-5, "{a} vs {b}");
        let bright = lights.iter().filter(|l| lum.dot(l.intensity) >= 0.01).count();
        assert!(merged[..bright].iter().all(|l| lights.contains(l)));
        // Each merged light stays inside its cell.
        for l in &merged[bright..] {
            let k = (l.position / 0.5).floor();
            assert!(lights.iter().any(|o| (o.position / 0.5).floor() == k));
        }
        assert_eq!(merge_dim_lights(&lights, 0.0, Vec3::ZERO, 0.5, lum), lights);
    }
}
