#!/usr/bin/env bash
# Real-data check: convert every CommonRoad scenario under DIR (one bag per network), evaluate
# the shipped models on each with `yieldpred evaluate`, and print the every-vehicle table
# (moving / standing, signal state known / unknown) against constant velocity, constant
# acceleration and IDM, pooled over the networks (means weighted by prediction counts).
#
#   tools/real_check.sh DIR [OUTDIR]        (OUTDIR default: out/real_check)
#
# Environment: YIELDPRED (the command; default .venv/bin/yieldpred of this checkout, else
# `yieldpred` on PATH), MODELS (default config/models), CONVERT_ARGS (extra arguments for
# `yieldpred convert`, e.g. --estimate-stop-bars), PARAMS (a trajectory-node params file for
# `yieldpred evaluate --params`, e.g. config/noisy_tracker.yaml).
# Exit status: 0 when every network was converted and evaluated, 1 otherwise (the table shows
# what did evaluate).
set -euo pipefail

usage() { echo "usage: tools/real_check.sh DIR [OUTDIR]" >&2; exit 2; }
[[ $# -ge 1 && $# -le 2 ]] || usage
dir=$1
[[ -d $dir ]] || { echo "real_check: $dir is not a directory" >&2; exit 1; }
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${2:-$root/out/real_check}
models=${MODELS:-$root/config/models}
if [[ -n ${YIELDPRED:-} ]]; then
  yp=$YIELDPRED
elif [[ -x $root/.venv/bin/yieldpred ]]; then
  yp=$root/.venv/bin/yieldpred
else
  yp=yieldpred
fi
py=$(dirname "$(command -v "$yp")")/python
[[ -x $py ]] || py=python3

mkdir -p "$out/bags" "$out/reports" "$out/logs"
rm -f "$out"/reports/*.json

# network key (from each file's benchmarkID) -> its files, one line per network
mapfile -t groups < <("$py" - "$dir" <<'PY'
import sys
from collections import defaultdict
from pathlib import Path

from yieldpred_ros.core.errors import YieldpredError
from yieldpred_ros.data.commonroad import network_of

files = sorted(p for p in Path(sys.argv[1]).rglob("*.xml") if p.is_file())
groups = defaultdict(list)
for p in files:
    try:
        groups[network_of(p)].append(str(p))
    except Exception:  # not XML: let convert name it
        groups[p.stem].append(str(p))
for key, paths in sorted(groups.items()):
    print("\t".join([key, *paths]))
PY
)
if [[ ${#groups[@]} -eq 0 ]]; then
  echo "real_check: no .xml file under $dir" >&2
  exit 1
fi

status=0
t0=$(date +%s.%N)
for line in "${groups[@]}"; do
  IFS=$'\t' read -r -a parts <<<"$line"
  net=${parts[0]}
  files=("${parts[@]:1}")
  bag=$out/bags/$net
  echo "== $net: ${#files[@]} file(s)"
  # shellcheck disable=SC2086  # CONVERT_ARGS is a list of words on purpose
  if ! "$yp" convert --commonroad "${files[@]}" --out "$bag" --force --no-progress ${CONVERT_ARGS:-} \
      >"$out/logs/$net.convert.log" 2>&1; then
    echo "   convert failed: $(tail -n 1 "$out/logs/$net.convert.log")"
    status=1
    continue
  fi
  grep -E "^  (vehicles|map|SPaT) " "$out/logs/$net.convert.log" | sed 's/^/ /'
done
t1=$(date +%s.%N)
echo "converted in $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }') s"

for line in "${groups[@]}"; do
  net=${line%%$'\t'*}
  bag=$out/bags/$net
  [[ -d $bag ]] || continue
  if ! "$yp" evaluate --bag "$bag" --models "$models" --report "$out/reports/$net.json" --quiet \
      ${PARAMS:+--params "$PARAMS"} >"$out/logs/$net.evaluate.log" 2>&1; then
    echo "== $net: evaluate failed: $(tail -n 1 "$out/logs/$net.evaluate.log")"
    status=1
  fi
done

[[ -n ${PARAMS:-} ]] && echo "trajectory-node parameters: $PARAMS"
"$py" "$root/tools/real_check_table.py" "$out/reports" || status=1
exit $status
