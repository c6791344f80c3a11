#!/usr/bin/env bash
# Tracker-noise check (issue 12): the same two 30-minute corridors as `make paper` (seed 1 to
# train, seed 2 to test), but what a tracker with NGSIM-like noise would report
# (`simulate --tracker-noise PROFILE`, default ngsim). Train on the noisy seed 1, evaluate on the
# noisy seed 2 with `--truth` (trajectories scored against the clean positions the simulator
# also writes), and print the tables beside `make paper`'s clean ones when OUT_CLEAN has them.
#   tools/noise_check.sh [OUT] [PROFILE]        (default out/noise, ngsim)
# PARAMS=FILE.yaml: evaluate with that params file's trajectory-node parameters (`evaluate
# --params`, e.g. ca_blend 0 for this tracker); REPORT: the report's name (default report.json).
# Steps whose output exists are skipped (the simulations, the conversions, the models).
set -euo pipefail
out="${1:-out/noise}"
profile="${2:-ngsim}"
yp() { .venv/bin/python -m yieldpred_ros.cli "$@"; }
mkdir -p "$out"
for seed in 1 2; do
  sim="$out/sim$seed"
  if [ ! -f "$out/bag$seed/metadata.yaml" ]; then
    yp simulate --out "$sim" --minutes 30 --seed "$seed" --tracker-noise "$profile" --force
    yp convert --trajectories "$sim/trajectories.csv" --signals "$sim/signals.csv" --map "$sim/map.yaml" \
      --out "$out/bag$seed" --force
  fi
  if [ ! -f "$out/truth$seed/metadata.yaml" ]; then
    yp convert --trajectories "$sim/trajectories_truth.csv" --signals "$sim/signals.csv" --map "$sim/map.yaml" \
      --out "$out/truth$seed" --force
  fi
done
[ -f "$out/models/manifest.json" ] || yp train --bag "$out/bag1" --out "$out/models" --force
report="${REPORT:-report.json}"
yp evaluate --bag "$out/bag2" --models "$out/models" --truth "$out/truth2" --report "$out/$report" \
  ${PARAMS:+--params "$PARAMS"}
[ "$report" = report.json ] && .venv/bin/python tools/paper_table.py "$out" | tee "$out/tables.md"
echo "figures: $out/$report${PARAMS:+ (with $PARAMS)}, tables in $out/tables.md"
