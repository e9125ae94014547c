#!/usr/bin/env bash
# The integration tests too large for CI (minutes each), run here with their assertions: dense
# smoke's multiple scattering against the path tracer, the moving emitter's popping, the
# lattices' accuracy goals, the capped levels on a fine simulation, and three twin comparisons on
# the real frames (every illumination lever, the shadows at 200 points, the ground's lighting),
# each of which CI checks on a smaller case.
#   bash benches/slow_tests.sh            # writes target/slow_tests.txt
# Needs ../shared/data (the tests skip without it). Exit status: the tests'.
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/slow_tests.txt
mkdir -p target
tests=(
  multiple_scattering::passes_lose_energy_and_match_the_path_tracer_at_any_thickness
  multiple_scattering::opaque_nearly_white_smoke_keeps_its_light
  multiple_scattering::thick_smoke_keeps_the_passes_its_rules_were_fitted_to
  multiple_scattering::the_diffusion_tail_applies_to_thick_white_smoke_only
  failure_cases::a_moving_emitter_does_not_pop
  failure_cases::finer_lattices_meet_the_goals
  illumination::capped_levels_light_a_fine_simulation_as_the_default_resolution_does
  illumination::every_lever_stays_close_to_the_reference_on_a_real_frame
  shadows::shadowed_lgh_matches_the_exact_twin_on_a_real_frame
  surface::a_ground_under_a_real_frame_is_lit_as_its_twin_lights_it
)
status=0
: > "$out"
for t in "${tests[@]}"; do
  start=$(date +%s)
  if cargo test --locked --test it -- --ignored --exact "$t" --nocapture >> "$out" 2>&1; then r=ok; else r=FAILED; status=1; fi
  echo "$t: $r in $(( $(date +%s) - start )) s" | tee -a "$out"
done
exit $status
