#!/usr/bin/env bash
# Timings of the nightly fleet on this machine: one process with --jobs 1, 2 and 4
# against a 4-element Slurm job array (deploy/slurm/nightly.sbatch, one CPU per element)
# on the local cluster (deploy/slurm/local-cluster.sh; started and stopped here if down).
# --jobs 4 is the control for the array: as many workers, in one process.
# Each configuration writes a fresh dataset; times are wall clock, from just before the
# command (or sbatch) to the end of the run (or until squeue no longer lists the array),
# so the array's figure includes Slurm's scheduling (about 1 s here to start the elements).
#
#   deploy/slurm/bench.sh [ROBOTS=3] [DAYS=20] [POSES=40] [REPEATS=3]
#
# Run from the repository root after `cargo build --release` (POECAL_BIN overrides
# target/release/poecal). The default fleet is `poecal bench fleet`'s: 60 sessions of 40 dwells.
set -euo pipefail
ROBOTS="${1:-3}"
DAYS="${2:-20}"
POSES="${3:-40}"
REPEATS="${4:-3}"
export POECAL_BIN="${POECAL_BIN:-$(realpath target/release/poecal)}"
DIR="$(mktemp -d /tmp/poecal-slurm-bench.XXXXXX)"
CLUSTER=deploy/slurm/local-cluster.sh
started=0
cleanup() {
  rm -rf "$DIR"
  if [ "$started" = 1 ]; then "$CLUSTER" stop >/dev/null; fi
}
trap cleanup EXIT
if ! "$CLUSTER" status >/dev/null 2>&1; then
  "$CLUSTER" start >/dev/null
  started=1
fi
eval "$("$CLUSTER" env)"

deploy/slurm/make-fleet.sh "$DIR/sessions" "$ROBOTS" "$DAYS" "$POSES"
n=$((ROBOTS * DAYS))
now() { date +%s.%N; }
report() { # label seconds
  awk -v l="$1" -v t="$2" -v n="$n" 'BEGIN { printf "  %-28s %6.2f s  (%4.0f sessions/min)\n", l, t, n / t * 60 }'
}

echo "nightly fleet, $n sessions, $(nproc) cores, $REPEATS repeats (each on a fresh dataset); load average $(cut -d" " -f1-3 /proc/loadavg):"
for rep in $(seq 1 "$REPEATS"); do
  for jobs in 1 2 4; do
    out="$DIR/out-jobs$jobs-$rep"
    t0=$(now)
    "$POECAL_BIN" run pipelines/nightly.toml --sessions "$DIR/sessions" --out "$out" --jobs "$jobs" -q >/dev/null
    report "one process, --jobs $jobs" "$(echo "$(now) - $t0" | bc)"
  done
  out="$DIR/out-array-$rep"
  t0=$(now)
  job=$(sbatch --parsable --array=0-3 --output="$DIR/array-$rep-%a.out" \
    deploy/slurm/nightly.sbatch "$DIR/sessions" "$out")
  # Polled every 0.1 s (`sbatch --wait` polls at growing intervals of seconds).
  while [ -n "$(squeue -h -j "$job" 2>/dev/null)" ]; do sleep 0.1; done
  report "slurm array of 4 (1 CPU each)" "$(echo "$(now) - $t0" | bc)"
  if scontrol show job -o "$job" | grep -v -q "JobState=COMPLETED"; then
    echo "array $job: an element did not complete" >&2
    exit 1
  fi
  # What each element's poecal reported (its own time, without scheduling).
  grep -h "^nightly" "$DIR"/array-"$rep"-*.out | sed 's/^/      /'
done
echo "load average at the end: $(cut -d" " -f1-3 /proc/loadavg)"
