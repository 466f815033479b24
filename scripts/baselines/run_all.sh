#!/bin/sh
# Issue 20 item 10: tune the arena baselines for both current budgets, one study after the
# other, each on one worker at low priority (the machine is shared), in the order below (the
# default league's first). Resumable: rerun the same command; a finished study only rewrites
# its outputs. Then: python scripts/baselines/pick_presets.py OUT_DIR
#   sh scripts/baselines/run_all.sh OUT_DIR
# The LQR's rated-budget preset is lqr-rated (lqr_rated.toml, 600 trials), which found a better
# trial than the hardware study's lqr-1kHz (scripts/hardware/lqr_1kHz.toml, 120 trials).
# A study run in the background of a non-interactive shell ignores SIGINT: stop it with SIGTERM
# (the finished trials are kept; the same command resumes it).
set -e
OUT=${1:-tune_baselines}
mkdir -p "$OUT"
for study in skyhook_rated groundhook_rated hybrid_rated skyhook_ideal hybrid_ideal \
             groundhook_ideal lqr_ideal hinf_rated hinf_ideal lqr_rated; do
  case $study in hinf_*)
    if ! python -c "import slycot" 2>/dev/null; then
      echo "$study: slycot not installed (pip install 'suspensionlab[hinf]'); skipped"; continue
    fi;;
  esac
  echo "$(date -u +%H:%M:%S) $study"
  nice -n 10 suspensionlab tune "scripts/baselines/${study}.toml" \
    --out "$OUT/tune_${study}" --workers 1 > "$OUT/${study}.log" 2>&1 \
    || echo "$study: failed (see $OUT/${study}.log)"
done
echo "$(date -u +%H:%M:%S) done"
