#!/bin/sh
# Issue 20 item 10: tune every arena baseline for both current budgets, one study after the
# other, each on one worker at low priority (the machine is shared), then pick the presets.
#   sh scripts/baselines/run_all.sh OUT_DIR        (resumable: rerun the same command)
set -e
OUT=${1:-tune_baselines}
mkdir -p "$OUT"
for budget in rated ideal; do
  for c in skyhook groundhook hybrid lqr hinf; do
    if [ "$c" = hinf ] && ! python -c "import slycot" 2>/dev/null; then
      echo "hinf: slycot not installed (pip install 'suspensionlab[hinf]'); skipped"; continue
    fi
    echo "$(date -u +%H:%M:%S) $c $budget"
    nice -n 10 suspensionlab tune "scripts/baselines/${c}_${budget}.toml" \
      --out "$OUT/tune_${c}_${budget}" --workers 1 > "$OUT/${c}_${budget}.log" 2>&1 \
      || echo "$c $budget: failed (see $OUT/${c}_${budget}.log)"
  done
done
echo "$(date -u +%H:%M:%S) done"
