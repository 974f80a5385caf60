#!/usr/bin/env bash
# What each optional model costs on the paper slope (issue 7, item 3; docs/performance.md): the
# first DURATION prototype seconds of the shaking (the input ramping up, /history every 6 steps)
# from a consolidated paper slope, once per variant, THREADS threads, and the wall time of the
# time loop as shake-couple reports it. Run on an otherwise idle machine.
#
#   bench/paper-model-costs.sh BIN_DIR CONSOLIDATED.h5 [CASE.toml] [DURATION] [THREADS]
#     defaults: pipelines/mh25.toml, 3 s prototype (1870 steps at paper scale), 2 threads
# Prints a markdown table: variant, options, loop wall time, change against the case file's run.
set -euo pipefail
if [[ $# -lt 2 || "$1" == "-h" || "$1" == "--help" ]]; then
  sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
  [[ $# -ge 1 ]] && exit 0 || exit 2
fi
BIN=$1; IN=$2; CONFIG=${3:-pipelines/mh25.toml}; DURATION=${4:-3}; THREADS=${5:-2}
[[ -x "$BIN/shake-couple" ]] || { echo "paper-model-costs.sh: no $BIN/shake-couple; build first" >&2; exit 2; }
[[ -f "$IN" ]] || { echo "paper-model-costs.sh: no $IN; run the paper pipeline's consolidate first" >&2; exit 2; }
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
variants=(
  "case file (fluid, drag, Magnus, rolling, bonds; ledger off)|"
  "Magnus off|--no-magnus"
  "rolling resistance off|--rolling_width_ratio 0"
  "energy ledger on|--energy-ledger"
  "frames every 0.5 s (6 frames)|--frame_times 0.5,1,1.5,2,2.5,3"
  "fluid off (static buoyancy)|--fluid off"
)
base=""
echo "| variant | options | loop wall time, s | against the case file |"
echo "| --- | --- | --- | --- |"
for v in "${variants[@]}"; do
  name=${v%%|*}; opts=${v#*|}
  # shellcheck disable=SC2086
  "$BIN/shake-couple" --config "$CONFIG" --in "$IN" --out "$WORK/run.h5" --duration "$DURATION" --threads "$THREADS" \
    --checkpoint_minutes 0 $opts > "$WORK/log" 2>&1 || { echo "| $name | \`$opts\` | failed: $(tail -n 1 "$WORK/log") | |"; continue; }
  wall=$(sed -n 's/.*wall time \([0-9.]*\) s.*/\1/p' "$WORK/log" | tail -n 1)
  [[ -z "$base" ]] && base=$wall
  rel=$(awk -v w="$wall" -v b="$base" 'BEGIN { printf "%+.0f %%", 100 * (w - b) / b }')
  echo "| $name | \`${opts:--}\` | $wall | $rel |"
  rm -f "$WORK"/run.*
done
