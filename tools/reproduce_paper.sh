#!/usr/bin/env bash
# The README's headline figures, from nothing: simulate two 30-minute corridors (seed 1 to train,
# seed 2 to test), convert them to replay bags, train both stages on seed 1 and evaluate on
# seed 2. Everything lands in OUT (default out/paper); takes ~10 minutes on 2 cores.
#   tools/reproduce_paper.sh [OUT] [--all-episodes]
set -euo pipefail
out="${1:-out/paper}"
yp() { .venv/bin/python -m yieldpred_ros.cli "$@"; }
mkdir -p "$out"
for seed in 1 2; do
  if [ ! -f "$out/bag$seed/metadata.yaml" ]; then
    yp simulate --out "$out/sim$seed" --minutes 30 --seed "$seed" --overwrite
    yp convert --trajectories "$out/sim$seed/trajectories.csv" --signals "$out/sim$seed/signals.csv" \
      --map "$out/sim$seed/map.yaml" --out "$out/bag$seed" --force
  fi
done
yp train --bag "$out/bag1" --out "$out/models"
yp evaluate --bag "$out/bag2" --models "$out/models" --report "$out/report.json" --plots "$out/plots"
if [ "${2:-}" = "--all-episodes" ]; then
  yp evaluate --bag "$out/bag2" --models "$out/models" --report "$out/report_all.json" --all-episodes
fi
echo "figures: $out/report.json, plots in $out/plots"
