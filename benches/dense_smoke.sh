#!/usr/bin/env bash
# The path-tracer comparisons of dense smoke and the moving emitter's popping check: the
# integration tests too large for CI (minutes each), run here with their assertions.
#   bash benches/dense_smoke.sh            # writes target/dense_smoke.txt
# Needs ../shared/data (the tests skip without it). Exit status: the tests'.
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/dense_smoke.txt
mkdir -p target
tests=(
  multiple_scattering::passes_lose_energy_and_match_the_path_tracer_at_any_thickness
  multiple_scattering::opaque_nearly_white_smoke_keeps_its_light
  multiple_scattering::thick_smoke_keeps_the_passes_its_rules_were_fitted_to
  multiple_scattering::the_diffusion_tail_applies_to_thick_white_smoke_only
  failure_cases::a_moving_emitter_does_not_pop
)
status=0
: > "$out"
for t in "${tests[@]}"; do
  start=$(date +%s)
  if cargo test --locked --test it -- --ignored --exact "$t" --nocapture >> "$out" 2>&1; then r=ok; else r=FAILED; status=1; fi
  echo "$t: $r in $(( $(date +%s) - start )) s" | tee -a "$out"
done
exit $status
