#!/usr/bin/env bash
# The render.spp default's measurement: the bundled frame (mantaflow128 frame 16) at WxH, default
# look (density 1, albedo 0.5) and dense look (density 8, albedo 0.8), single scattering
# (lighting.bounces 0) and the default passes (2), each rung against pyrolight at 256 spp with
# another seed (the error of the pixel sampling; the lighting's own bias, 0.2% on this frame
# against the `reference`, is the same at every rung). Prints one line per rung: CPU and wall
# seconds, luminance relative RMSE (metrics.md) and mean luminance ratio.
#   bash benches/spp_ladder.sh [WxH] [pyrolight binary]
set -euo pipefail
res=${1:-320x240}
bin=${2:-target/release/pyrolight}
here=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$here/scenes/explosion.0016.vdb" "$work/"
for look in default dense; do
    case $look in
        default) extra="" ;;
        dense) extra=$'density_scale = 8.0\nalbedo = [0.8, 0.8, 0.8]' ;;
    esac
    printf '[camera]\nposition = [2.0, -3.5, 1.5]\nlook_at = [2.0, 2.0, 1.5]\nfov = 40.0\n[volume]\npath = "explosion.0016.vdb"\n%s\n[output]\npath = "o.exr"\npng = ""\n' "$extra" >"$work/$look.toml"
    for b in 0 2; do
        "$bin" render "$work/$look.toml" -q --res "$res" --spp 256 --set render.seed=99 \
            --set lighting.bounces=$b -o "$work/target.exr" 2>/dev/null
        for spp in 1 2 4 8 16 32 64; do
            /usr/bin/time -f "%U %S %e" -o "$work/time" "$bin" render "$work/$look.toml" -q --res "$res" \
                --spp $spp --set lighting.bounces=$b -o "$work/r.exr" >/dev/null 2>&1
            read -r user sys wall <"$work/time"
            err=$("$bin" compare "$work/target.exr" "$work/r.exr" --json | python3 -c \
                "import json,sys; d=json.load(sys.stdin)[0]; print('%.3f%% %.4f' % (100*d['rel_rmse_lum'], d['mean_lum_ratio']))")
            echo "$res $look bounces $b spp $spp cpu $(python3 -c "print(round($user + $sys, 2))") s wall $wall s lum $err"
        done
    done
done
