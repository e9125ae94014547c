//! Where methods fail: the small synthetic scenes of `pyrolight::eval::failure_cases`
//! at their quick sizes, each against its stated bound (the measured values and their
//! headroom are in the library's docs and the evaluation report).

use pyrolight::eval::{
    camera_inside_fire, dim_far_field_each, dim_far_field_with, extreme_settings, moving_emitter, thin_sheet,
    thin_sheet_with, CaseResult,
};

fn check(c: &CaseResult) {
    eprintln!("{}: {} = {:.4} (bound {}, goal {:?})", c.name, c.what_is_measured, c.value, c.bound, c.goal);
    assert!(c.passed && c.value.is_finite(), "{c:?}");
}

#[test]
fn camera_inside_the_fire_has_no_fireflies() {
    check(&camera_inside_fire(true).unwrap());
}

/// The sheet's goal (at most 1.5× the light) is its bound, met at the defaults by
/// the voxels near the sheet evaluating the coarse levels themselves (`lighting.refine_depth`);
/// without that refinement the coarse lattices let the light through (measured 1.07: 2.07×).
#[test]
fn a_thin_dense_sheet_keeps_its_shadow() {
    let c = thin_sheet(true).unwrap();
    check(&c);
    assert!(c.meets_goal(), "{c:?}");
    let interpolated = thin_sheet_with(true, &["lighting.refine_depth=0"]).unwrap();
    eprintln!("without the refinement: {:.4}", interpolated.value);
    assert!(!interpolated.meets_goal(), "{interpolated:?}");
}

/// The goals of the bright voxel and the dim far field (within 5%) are their bounds,
/// met at the defaults by the top level's finer lattice (`lighting.top_lattice`); on the
/// lattice of its own spacing the two miss them (measured 21% and 16%).
#[test]
fn one_bright_voxel_and_a_dim_far_field() {
    for bright in [true, false] {
        let [c, coarse]: [_; 2] =
            dim_far_field_each(true, bright, &[&[], &["lighting.top_lattice=1"]]).unwrap().try_into().unwrap();
        check(&c);
        assert!(c.meets_goal(), "{c:?}");
        eprintln!("top level on its own spacing: {:.4}", coarse.value);
        assert!(!coarse.meets_goal(), "{coarse:?}");
    }
}

/// The goals of the sheet, the bright voxel and the dim far field (1.5× the light,
/// 5%, 5%) are met with lattices of half the level spacing (`lighting.lattice = 0.5`) and
/// with every level evaluated at every voxel (`lighting.lattice = 0`): where the defaults miss
/// them, it is the coarse lattices' interpolation (see the library's docs), not the hierarchy
/// or its filtered shadows.
#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn finer_lattices_meet_the_goals() {
    for set in [["lighting.lattice=0.5"], ["lighting.lattice=0"]] {
        for c in
            [thin_sheet_with(true, &set), dim_far_field_with(true, true, &set), dim_far_field_with(true, false, &set)]
        {
            let c = c.unwrap();
            eprintln!("{} ({}): {:.4}, goal {:?}", c.name, set[0], c.value, c.goal);
            assert!(c.goal.is_some() && c.meets_goal(), "{}: {c:?}", set[0]);
        }
    }
}

#[test]
#[ignore = "benchmark-sized (minutes): bash benches/slow_tests.sh"]
fn a_moving_emitter_does_not_pop() {
    check(&moving_emitter(true).unwrap());
}

#[test]
fn extreme_settings_are_refused_clamped_or_rendered() {
    for c in extreme_settings(true).unwrap() {
        check(&c);
    }
}

/// The full sizes of the evaluation report (minutes):
/// `cargo test --test it failure_cases::full_sizes -- --ignored`.
#[test]
#[ignore]
fn full_sizes() {
    let cases = pyrolight::eval::failure_cases(false).unwrap();
    for c in &cases {
        eprintln!("| {} | {} | {:.4} | {} | {} |", c.name, c.what_is_measured, c.value, c.bound, c.passed);
    }
    assert!(cases.iter().all(|c| c.passed));
}
