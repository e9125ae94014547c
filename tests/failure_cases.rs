//! Where methods fail (issue 9): the small synthetic scenes of `pyrolight::eval::failure_cases`
//! at their quick sizes, each against its stated bound (the measured values and their
//! headroom are in the library's docs and the evaluation report).

use pyrolight::eval::{camera_inside_fire, dim_far_field, extreme_settings, moving_emitter, thin_sheet, CaseResult};

fn check(c: &CaseResult) {
    eprintln!("{}: {} = {:.4} (bound {})", c.name, c.what_is_measured, c.value, c.bound);
    assert!(c.passed && c.value.is_finite(), "{c:?}");
}

#[test]
fn camera_inside_the_fire_has_no_fireflies() {
    check(&camera_inside_fire(true).unwrap());
}

#[test]
fn a_thin_dense_sheet_leaks_no_more_than_measured() {
    check(&thin_sheet(true).unwrap());
}

#[test]
fn one_bright_voxel_and_a_dim_far_field() {
    check(&dim_far_field(true, true).unwrap());
    check(&dim_far_field(true, false).unwrap());
}

#[test]
fn a_moving_emitter_does_not_pop() {
    check(&moving_emitter(true).unwrap());
}

#[test]
fn extreme_settings_are_refused_clamped_or_rendered() {
    for c in extreme_settings(true).unwrap() {
        check(&c);
    }
}

/// The full sizes of the evaluation report (minutes): `cargo test --test failure_cases -- --ignored`.
#[test]
#[ignore]
fn full_sizes() {
    let cases = pyrolight::eval::failure_cases(false).unwrap();
    for c in &cases {
        eprintln!("| {} | {} | {:.4} | {} | {} |", c.name, c.what_is_measured, c.value, c.bound, c.passed);
    }
    assert!(cases.iter().all(|c| c.passed));
}
