#!/usr/bin/env bash
# Red-light-running warnings on enough events (issue 15): simulate a 30-minute corridor to train
# on (seed 21) and a 150-minute one to test on (seed 22; expected ~75 red-light entries at the
# corridor's ~1.9 per approach-hour), convert both, train every model on the first, and score the
# warnings on the second with `evaluate --red-light-only` (the stages run only for vehicles facing
# yellow or red), then print the table and the warnings by the simulator's hidden driver group
# (tools/red_light_threshold.py --drivers; its threshold choice is not used here). Modelling
# choices were made on development runs, never here.
# Steps whose output exists are skipped, so a killed run resumes.
#   tools/red_light_study.sh OUTDIR [TEST_MINUTES]
set -euo pipefail
out="${1:?usage: tools/red_light_study.sh OUTDIR [TEST_MINUTES]}"
minutes="${2:-150}"
yp() { nice .venv/bin/python -m yieldpred_ros.cli "$@" --quiet; }
mkdir -p "$out"
start=$(date +%s)
bag() {  # seed minutes name
  if [ ! -f "$out/$3/metadata.yaml" ]; then
    yp simulate --out "$out/sim-$3" --minutes "$2" --seed "$1" --force
    yp convert --trajectories "$out/sim-$3/trajectories.csv" --signals "$out/sim-$3/signals.csv" \
      --map "$out/sim-$3/map.yaml" --out "$out/$3" --force
  fi
}
bag 21 30 train
[ -f "$out/models/manifest.json" ] || yp train --bag "$out/train" --out "$out/models" --force
bag 22 "$minutes" test
yp evaluate --bag "$out/test" --models "$out/models" --report "$out/report.json" --plots "$out/plots" \
  --red-light-only
.venv/bin/python - "$out/report.json" <<'PY'
import json, sys
from yieldpred_ros.report import format_table
r = json.load(open(sys.argv[1]))
print(format_table(r))
rl = r["red_light_running"]
print(f"events per approach-hour {rl['rates']['events_per_approach_hour']:.2f}, per 1000 vehicles facing "
      f"yellow/red {rl['rates']['events_per_1000_facing']:.2f}; lead time median {rl['lead_time_s']['median']:.2f} s")
PY
# who the warnings and false alarms are, by what the simulator hid from every tracker (its
# drivers.csv; runs simulated before simulate wrote it have none)
if [ -f "$out/sim-test/drivers.csv" ]; then
  nice .venv/bin/python tools/red_light_threshold.py --models "$out/models" --bag "$out/test" \
    --drivers "$out/sim-test/drivers.csv" --out "$out/hidden_groups.json" 2>/dev/null \
    | sed -n '/hidden driver group/,$p'
fi
echo "study wall time: $(( $(date +%s) - start )) s; report $out/report.json, figure $out/plots/red_light_pr_curve.png"
