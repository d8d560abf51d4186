#!/usr/bin/env bash
# The nightly fleet as a Slurm job array: element K of an array 0-(N-1) processes shard K/N
# of the sessions root into one shared dataset root.
#
#   sbatch --array=0-3 deploy/slurm/nightly.sbatch SESSIONS_ROOT DATASET [poecal run options…]
#
# Submit from the poecal checkout (the job starts in the submission folder; the pipeline is
# pipelines/nightly.toml, or POECAL_PIPELINE). POECAL_BIN: the poecal binary (default: poecal
# on PATH). Extra arguments go to `poecal run` (e.g. --set select.index=O1, --if-locked skip).
#
# Guarantees (each tested in tests/slurm.rs on a local Slurm):
# - the N elements run concurrently on one root and give the tables of one `--jobs 1` run:
#   shards are disjoint (FNV-1a of robot/date/session mod N), each session has its own
#   work folder and partitions, every file is written to a temporary name and renamed;
# - an element killed mid-run (scancel, kill -9, a lost node) and requeued
#   (`scontrol requeue JOB_K`) resumes: finished sessions are skipped as unchanged, the
#   session it was in reruns, temporary files it left are swept;
# - two arrays over one root at once (a night that overran into the next) never process a
#   session together: a per-session flock in DATASET/_runs/…; the later one defers a locked
#   session and waits for it at the end (or leaves it with --if-locked skip), logged;
# - DATASET/sessions/… records per session the shard, job id, task id, restart count, host,
#   pid and start/end times of the element that processed it.
# A requeued element becomes eligible after Slurm's credential lifetime (120 s by default);
# `scontrol update JobId=JOB_K StartTime=now` starts it at once.
#SBATCH --job-name=poecal-nightly
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=poecal-nightly-%A_%a.out
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 SESSIONS_ROOT DATASET [poecal run options…]" >&2
  exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?not an array element: submit with sbatch --array=0-(N-1)}"
ROOT="$1"
OUT="$2"
shift 2
N="${SLURM_ARRAY_TASK_COUNT:?}"
if [ "${SLURM_ARRAY_TASK_MIN}" != 0 ] || [ "${SLURM_ARRAY_TASK_MAX}" != $((N - 1)) ]; then
  echo "the array must be 0-(N-1) without gaps (got ${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX}, $N elements)" >&2
  exit 2
fi
echo "poecal-nightly: array job ${SLURM_ARRAY_JOB_ID} element ${SLURM_ARRAY_TASK_ID}/${N} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname) at $(date -u +%FT%TZ)"
# exec: the element's state is poecal's exit status, and its pid is the job's.
exec "${POECAL_BIN:-poecal}" run "${POECAL_PIPELINE:-pipelines/nightly.toml}" \
  --sessions "$ROOT" --out "$OUT" --shard "${SLURM_ARRAY_TASK_ID}/${N}" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" -q "$@"
