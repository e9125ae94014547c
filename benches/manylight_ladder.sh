#!/usr/bin/env bash
# The many-light method's sample ladder: the bundled example (scenes/example.toml) at WxH with
# render.method = "manylight" at 1, 4, 16 and 64 spp. The method is unbiased, so its error
# against the reference is estimated from two seeds: RMSE(a − b)/√2 (metrics.md's relative
# RMSE of the luminance and of RGB). Prints one line per rung with the wall seconds of the
# first seed's render (2 threads) and the seconds per spp.
#   bash benches/manylight_ladder.sh [WxH] [pyrolight binary]
set -euo pipefail
res=${1:-64x48}
bin=${2:-target/release/pyrolight}
here=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for spp in 1 4 16 64; do
    for seed in 1 2; do
        /usr/bin/time -f "%e" -o "$work/time.$seed" "$bin" render "$here/scenes/example.toml" -q --res "$res" \
            --spp $spp --threads 2 --method manylight --set render.seed=$seed --set output.half=false \
            --set 'output.png=""' -o "$work/s$seed.exr" >/dev/null 2>&1
    done
    wall=$(cat "$work/time.1")
    "$bin" compare "$work/s1.exr" "$work/s2.exr" --json | python3 -c "
import json, math, sys
d = json.load(sys.stdin)[0]
print('$res $spp spp: luminance relative RMSE %.4f, RGB %.4f (two seeds / sqrt 2); %.2f s (%.3f s per spp, 2 threads)'
      % (d['rel_rmse_lum'] / math.sqrt(2), d['rel_rmse_rgb'] / math.sqrt(2), $wall, $wall / $spp))"
done
