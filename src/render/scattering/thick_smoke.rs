//! The multiple-scattering passes' thick-smoke rules: pure functions of the densest cell's
//! optical depth τ = σt·h on the passes' grid (unitless), the albedo and the tail's ratio r,
//! giving each frame's share of the thin lattice ([`thin_lattice_weight`]), of the energy
//! balance ([`balance_weight`]) and of the diffusion tail ([`diffusion_weight`]), and the
//! warnings where the passes are known to miss light ([`thick_smoke_shortfall`]), run as
//! fitted rather than as the scene asked ([`fitted_passes_in_thick_smoke`]) or start at a
//! coarse level ([`coarse_first_level_in_thick_smoke`]). Fitted to the multiple-scattering
//! sweep (`tests/it/multiple_scattering.rs`: mantaflow64 frame 12 against the path tracer);
//! the measurements are in `benches/RESULTS.md`, "Thick-smoke rules". Owns the rules; knows
//! nothing of lights, caches or how the passes apply them (`MultipleScattering`).

use glam::Vec3;

use crate::grid::SparseGrid;

/// Share (0…1) of the passes evaluated on `lighting.lattice_ms` rather than on twice it, from
/// the densest cell's σt·h `tau`: 1 up to τ 0.5, 0 from τ 1, smoothstep between (the
/// complement of [`balance_weight`]'s rise). Thin smoke follows a level best on a lattice of
/// its own spacing; from a mean free path per cell the balance and the tails were fitted to
/// passes on twice it, so the thick share runs those passes whatever `lighting.lattice_ms`
/// says (`LightingSettings::with_fitted_passes`, [`fitted_passes_in_thick_smoke`]).
pub fn thin_lattice_weight(tau: f32) -> f32 {
    // NaN (no density) takes the thin lattice, as it takes no balance.
    1.0 - smoothstep(0.5, 1.0, tau)
}

/// The warning where a frame's smoke is thick enough (`thin_lattice_weight` below 1) that its
/// passes run as the rules here were fitted (`LightingSettings::with_fitted_passes`, which
/// gives what the scene's keys did there), not with the scene's `replaced` keys (`key =
/// value`; `None` if there are none).
pub fn fitted_passes_in_thick_smoke(tau: f32, replaced: &[String]) -> Option<String> {
    (!replaced.is_empty()).then(|| {
        format!(
            "the smoke is optically thick (σt·h = {tau:.1} across its densest voxel): where it is, the \
             multiple-scattering passes keep the first level, lattice, lights and near shadow their energy \
             balance and tails were fitted to (the defaults' l_min_ms, twice each level's spacing, vertex \
             lights, no near shadow), not {}; on others such smoke gained or lost up to 97% of its light \
             against the path tracer",
            replaced.join(", ")
        )
    })
}

/// The warning where the scene's `keys` (`lighting.l_min`, `lighting.levels`) raise the first
/// level to `first`, above the defaults' `default_first`, in smoke `tau` ≥ 0.5 thick across its
/// densest voxel (where the thick-smoke rules begin); `None` otherwise. Why: a coarse level's
/// lights sit at the centres of cells that stop much of their light, and the passes follow
/// that first level.
pub fn coarse_first_level_in_thick_smoke(
    tau: f32,
    first: usize,
    default_first: usize,
    keys: &[String],
) -> Option<String> {
    (first > default_first && tau >= 0.5).then(|| {
        let who = match keys.len() {
            0 => "the scene's settings raise".to_string(),
            1 => format!("{} raises", keys[0]),
            _ => format!("{} raise", keys.join(", ")),
        };
        format!(
            "{who} the first level to {first} (the defaults': {default_first}) in optically thick smoke (σt·h = \
             {tau:.1} across its densest voxel): a coarse level's lights sit at the centres of cells that stop much \
             of their light (mantaflow64 frame 12 at σt·h 2.5-64, against the path tracer: 13-95% darker than at \
             the defaults' first level, single scattering alone 7-17%)"
        )
    })
}

/// The optical depth σt·h (unitless) across the densest voxel of `density` (the grid the
/// passes live on), σt = density × `density_scale`, h the voxel's largest side: what the
/// energy balance ([`balance_weight`]) and the thick-smoke warning ([`thick_smoke_shortfall`])
/// go by.
pub fn densest_cell_depth(density: &SparseGrid, density_scale: f32) -> f32 {
    density.max_value() * density_scale * density.transform().voxel_size().max_element()
}

/// The warning where the passes are known to miss light against the path tracer; `tau` is the
/// densest voxel's σt·h, `albedo` the largest channel's. Albedo ≥ 0.95 from τ 1: light is
/// passed on through hundreds of orders, which the passes and the tails follow only in part.
/// Any albedo > 0 from τ 30: the fire's voxel lights sit at the centres of cells that stop
/// their light, and what each cell's skin sends out is missed. `None` where the
/// multiple-scattering sweep held its few-per-cent bound.
pub fn thick_smoke_shortfall(tau: f32, albedo: f32) -> Option<String> {
    let (missed, measured, bounces) = if albedo >= 0.95 && tau >= 1.0 {
        (
            "multiple scattering misses light passed on between such cells",
            "at albedo 1 the image's mean was 10-15% low at τ 1-2.6 and up to 10% off at τ 13-64; \
             at albedo 0.98-0.99 15-28% low at τ 26-64; at albedo 0.95 3-5% low at τ 1-2.5 and 10% at τ 64",
            ", given render.max_bounces in the thousands (1024 hold 0.45 of the light at τ 64, albedo 1)",
        )
    } else if albedo > 0.0 && tau >= 30.0 {
        (
            "the fire's lights sit at the centres of cells whose own smoke stops their light, and the \
             light their skins send out is missed",
            "the image's mean was 9-10% low at τ 64, albedo 0.5-0.8",
            "",
        )
    } else {
        return None;
    };
    Some(format!(
        "the densest voxels are optically thick (σt·h = {tau:.1}) and scatter up to {albedo:.2} of the light \
         they stop: {missed} ({measured}, against the path tracer); render.method = \"pathtrace\" renders it \
         unbiased{bounces}"
    ))
}

/// Share (0…1) of the energy balance from the densest cell's σt·h `tau` on the passes' grid: 0
/// up to 0.5, 1 from 1 to 3, 0 again from 8, smoothstep between. Thin cells conserve energy
/// already (and the balance's estimate is least sure where little light is stopped); from τ 1
/// the centre-to-centre transport loses light that the balance restores; in cells many mean
/// free paths thick the light is born in each cell's lit skin, which the footprint
/// ([`footprint_spread`](crate::render::scattering::energy_balance::footprint_spread)) does
/// not locate, and the balance overshoots.
pub fn balance_weight(tau: f32) -> f32 {
    // NaN (no density) weighs nothing.
    smoothstep(0.5, 1.0, tau) * (1.0 - smoothstep(3.0, 8.0, tau))
}

/// Share (0…1 per RGB channel) of the tail solved as diffusion (`DiffusionTail`) rather than as
/// the geometric series, from the series' factor `tail` = r/(1 − r) (r the measured ratio of
/// the last two orders, `tail_factor`), the densest cell's σt·h `tau` on the passes' grid and
/// the channel's albedo. The product of three smoothsteps:
/// - a rise with r from 0.75 to 0.85: the orders after the passes outweigh them several times
///   (a property of the smoke, not of its voxels, so a finer cache of the same fire gets the
///   same tail);
/// - a rise with the albedo from 0.9 to 0.97: below, the geometric tail is right;
/// - a fall with `tau` from 8 to 30 (the light is born in a skin much thinner than a voxel),
///   faded out between albedo 0.95 and 0.98, where the geometric tail misses most of the light
///   and the solve keeps it; a quarter of the fall comes back from 0.995 to 1, where the solve
///   alone gains light in the most opaque smoke.
///
/// Smooth in all three, so a frame whose smoke thickens or whitens changes gradually.
pub fn diffusion_weight(tail: Vec3, tau: f32, albedo: Vec3) -> Vec3 {
    let fade = smoothstep(8.0, 30.0, tau);
    let mut w = Vec3::ZERO;
    for c in 0..3 {
        let r = tail[c] / (1.0 + tail[c]);
        let a = albedo[c];
        // Opaque cells keep the solve where it was measured right: from albedo 0.98, three
        // quarters of it at 1.
        let kept = smoothstep(0.95, 0.98, a) * (1.0 - 0.25 * smoothstep(0.995, 1.0, a));
        let opaque = 1.0 - fade * (1.0 - kept);
        w[c] = smoothstep(0.75, 0.85, r) * smoothstep(0.9, 0.97, a) * opaque;
    }
    w
}

/// 0 below `lo`, 1 above `hi`, 3x² − 2x³ between (0 for NaN).
fn smoothstep(lo: f32, hi: f32, v: f32) -> f32 {
    let x = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    if x.is_nan() {
        0.0
    } else {
        x * x * (3.0 - 2.0 * x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coarse first level is warned only above the defaults' and in thick smoke.
    #[test]
    fn a_raised_first_level_is_warned_in_thick_smoke_only() {
        let keys = ["lighting.levels = 4".to_string()];
        let w = coarse_first_level_in_thick_smoke(2.5, 2, 0, &keys).unwrap();
        assert!(w.contains("lighting.levels = 4 raises the first level to 2") && w.contains("σt·h = 2.5"), "{w}");
        assert_eq!(coarse_first_level_in_thick_smoke(0.4, 2, 0, &keys), None);
        assert_eq!(coarse_first_level_in_thick_smoke(2.5, 1, 1, &[]), None);
    }

    /// The warning names the frame's σt·h and every key the passes did not follow; none
    /// without keys.
    #[test]
    fn the_fitted_passes_warning_names_the_keys() {
        assert_eq!(fitted_passes_in_thick_smoke(2.5, &[]), None);
        let keys = ["lighting.lattice_ms = 0".to_string(), "lighting.near_shadow_ms = true".to_string()];
        let w = fitted_passes_in_thick_smoke(2.5, &keys).unwrap();
        assert!(
            w.contains("σt·h = 2.5") && w.contains("not lighting.lattice_ms = 0, lighting.near_shadow_ms = true"),
            "{w}"
        );
    }

    /// The rule follows the sweep's measurements: the thick, near-white looks that missed the
    /// bound warn; the looks that held it (the bundled dense frame: τ ≈ 0.25, albedo 0.8;
    /// mantaflow64 ×40 at albedo 0.8: τ 2.5) do not.
    #[test]
    fn thick_near_white_smoke_is_warned_where_the_sweep_missed() {
        for (tau, albedo) in [(1.0, 1.0), (2.5, 1.0), (64.0, 1.0), (64.0, 0.8), (64.0, 0.5)] {
            let m = thick_smoke_shortfall(tau, albedo);
            assert!(m.as_deref().is_some_and(|m| m.contains("pathtrace")), "τ {tau}, albedo {albedo}: {m:?}");
        }
        for (tau, albedo) in [(0.25, 0.8), (2.5, 0.8), (16.0, 0.5), (0.4, 1.0), (64.0, 0.0)] {
            assert_eq!(thick_smoke_shortfall(tau, albedo), None, "τ {tau}, albedo {albedo}");
        }
    }

    /// The thin lattice's share: all up to τ 0.5, none from 1, the balance's complement between.
    #[test]
    fn the_thin_lattice_gives_way_where_the_balance_begins() {
        assert_eq!([0.0, 0.1, 0.5].map(thin_lattice_weight), [1.0; 3]);
        assert_eq!([1.0, 2.5, 64.0].map(thin_lattice_weight), [0.0; 3]);
        assert_eq!(thin_lattice_weight(f32::NAN), 1.0);
        let w = thin_lattice_weight(0.75);
        assert!((w - 0.5).abs() < 1e-6, "{w}");
        // Where one lattice leaves off the other (with the balance) takes over.
        for tau in [0.6f32, 0.75, 0.9] {
            assert!((thin_lattice_weight(tau) + balance_weight(tau) - 1.0).abs() < 1e-6);
        }
    }

    /// The balance's weight: none in thin cells (up to τ 0.5) and in cells many mean free paths
    /// thick (from τ 8), all from 1 to 3; continuous and within [0, 1] everywhere (a frame whose
    /// densest cell thickens from one frame to the next changes its lighting smoothly).
    #[test]
    fn balance_weight_is_one_between_thin_and_opaque_cells() {
        for tau in [0.0, 0.25, 0.5, 8.0, 64.0, f32::INFINITY] {
            assert_eq!(balance_weight(tau), 0.0, "τ {tau}");
        }
        for tau in [1.0, 2.0, 3.0] {
            assert_eq!(balance_weight(tau), 1.0, "τ {tau}");
        }
        let mut prev = 0.0;
        for i in 1..=1000 {
            let w = balance_weight(i as f32 * 0.01);
            assert!((0.0..=1.0).contains(&w) && (w - prev).abs() < 0.04, "τ {}: {w} after {prev}", i as f32 * 0.01);
            prev = w;
        }
        assert_eq!(balance_weight(f32::NAN), 0.0);
    }

    /// The diffusion tail's share: none below albedo 0.9, where the orders after the passes
    /// are few (r ≤ 0.75, r/(1 − r) = 3) or in cells opaque within a voxel (τ ≥ 30) below
    /// albedo 0.95; all of it from albedo 0.97 and r 0.85 up to τ 8, and in opaque cells from
    /// albedo 0.98 (three quarters at 1); per channel; continuous in each.
    #[test]
    fn the_diffusion_tail_takes_over_in_thick_white_smoke_only() {
        let long = Vec3::splat(9.0); // r 0.9
        for (tail, tau, a) in [
            (long, 2.0, 0.9),
            (long, 2.0, 0.5),
            (Vec3::splat(3.0), 0.5, 1.0),
            (Vec3::splat(0.2), 0.06, 1.0),
            (long, 30.0, 0.95),
            (Vec3::ZERO, 2.0, 1.0),
            (long, 2.0, f32::NAN),
            (Vec3::splat(f32::NAN), 2.0, 1.0),
        ] {
            assert_eq!(diffusion_weight(tail, tau, Vec3::splat(a)), Vec3::ZERO, "{tail} τ {tau}, albedo {a}");
        }
        for tau in [0.0, 0.5, 2.5, 8.0] {
            let w = diffusion_weight(long, tau, Vec3::new(1.0, 0.97, 0.8));
            assert_eq!(w, Vec3::new(1.0, 1.0, 0.0), "τ {tau}");
        }
        // Opaque cells (τ 64) keep the solve from albedo 0.98, three quarters of it at 1,
        // continuously.
        let opaque = |a: f32| diffusion_weight(long, 64.0, Vec3::splat(a)).x;
        let kept = (opaque(0.95), opaque(0.98), opaque(0.99), opaque(0.995), opaque(1.0));
        assert_eq!(kept, (0.0, 1.0, 1.0, 1.0, 0.75));
        for i in 0..10000 {
            let a = 0.9 + 0.1 * i as f32 / 10000.0;
            assert!((opaque(a + 1e-5) - opaque(a)).abs() < 0.01, "albedo {a}");
        }
        let (mut prev_tau, mut prev_r, mut prev_a) = (1.0, 0.0, 0.0);
        for i in 0..=4000 {
            let x = i as f32 / 4000.0;
            let w_tau = diffusion_weight(long, 40.0 * x, Vec3::ONE).x;
            let w_r = diffusion_weight(Vec3::splat(x / (1.0 - x).max(1e-6)), 2.0, Vec3::ONE).x;
            let w_a = diffusion_weight(long, 2.0, Vec3::splat(x)).x;
            for (w, prev, rising) in [(w_tau, prev_tau, false), (w_r, prev_r, true), (w_a, prev_a, true)] {
                assert!((0.0..=1.0).contains(&w) && (w - prev).abs() < 0.01, "{x}: {w} after {prev}");
                assert!(if rising { w >= prev } else { w <= prev }, "{x}: {w} after {prev}");
            }
            (prev_tau, prev_r, prev_a) = (w_tau, w_r, w_a);
        }
    }
}
