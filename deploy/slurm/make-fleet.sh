#!/usr/bin/env bash
# Generates a simulated fleet for the Slurm test and benchmark with `poecal simulate`:
# ROBOTS robots × DAYS days of small sessions (POSES dwells, joints at 20 Hz, tracker at
# 10 Hz, like the bundled datasets/fleet and `poecal bench fleet`), laid out as
# ROOT/robot=pa10-RR/date=2026-11-DD/session=a/{simulate.toml,session.toml,joints.csv,tracker.csv,truth*}.
#
#   deploy/slurm/make-fleet.sh ROOT [ROBOTS=4] [DAYS=6] [POSES=40]
#
# Run from the repository root; POECAL_BIN is the poecal binary (default: poecal on PATH).
set -euo pipefail
ROOT="${1:?usage: make-fleet.sh ROOT [ROBOTS] [DAYS] [POSES]}"
ROBOTS="${2:-4}"
DAYS="${3:-6}"
POSES="${4:-40}"
POECAL="${POECAL_BIN:-poecal}"
MODEL="$(realpath datasets/models/pa10.toml)"
TEMPLATE="datasets/fleet/robot=pa10-01/date=2026-12-01/session=a/session.toml"
[ -f "$TEMPLATE" ] || { echo "run from the poecal repository root ($TEMPLATE missing)" >&2; exit 2; }

for r in $(seq 1 "$ROBOTS"); do
  robot=$(printf 'pa10-%02d' "$r")
  for d in $(seq 1 "$DAYS"); do
    date=$(printf '2026-11-%02d' "$d")
    dir="$ROOT/robot=$robot/date=$date/session=a"
    mkdir -p "$dir"
    cat >"$dir/simulate.toml" <<EOF
# Made by deploy/slurm/make-fleet.sh
seed = $((10000 + r * 100 + d))
robot_seed = $r
model = "$MODEL"
n_poses = $POSES
joint_rate_hz = 20.0
tracker_rate_hz = 10.0
dwell_s = [1.0, 2.0]
EOF
    "$POECAL" simulate --config "$dir/simulate.toml" >/dev/null
    sed -e "s|^robot = .*|robot = \"$robot\"|" \
      -e "s|^model = .*|model = \"$MODEL\"|" \
      -e "s|^recorded_at = .*|recorded_at = \"$date\"|" \
      "$TEMPLATE" >"$dir/session.toml"
  done
done
echo "fleet: $ROBOTS robots × $DAYS days = $((ROBOTS * DAYS)) sessions of $POSES dwells in $ROOT"
