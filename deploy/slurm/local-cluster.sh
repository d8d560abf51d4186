#!/usr/bin/env bash
# A single-node Slurm "cluster" on this machine for the test suite and the benchmark:
# munged + slurmctld + slurmd (Debian's slurm-wlm 22.05 and munge 0.5), all state below one
# folder, nothing in /etc touched after install. Runs as root (SlurmUser=root).
#
#   deploy/slurm/local-cluster.sh install   # apt-get install slurmctld slurmd slurm-client munge
#   deploy/slurm/local-cluster.sh start     # start (no-op when already up); prints the SLURM_CONF line
#   deploy/slurm/local-cluster.sh status    # exit 0 when the node answers and is usable
#   deploy/slurm/local-cluster.sh stop      # scontrol shutdown + stop munged
#   deploy/slurm/local-cluster.sh env       # prints export SLURM_CONF=…
#
# Clients (sbatch, squeue, scontrol, ...) need SLURM_CONF=$DIR/slurm.conf.
# Settings (environment): POECAL_SLURM_DIR (state folder, default /tmp/poecal-slurm),
# POECAL_SLURM_CPUS (CPUs the node declares, default 8), POECAL_SLURM_PORT (slurmctld port,
# default 6817; slurmd uses the next one).
#
# Why this configuration: the node declares more CPUs than the machine has
# (SlurmdParameters=config_overrides) so that two 4-task arrays run at once on 2 cores;
# no cgroup plugins (proctrack/linuxproc, task/none: cgroups are not delegated inside the
# sandbox); no accounting daemon; munged on a private socket with its own key.
set -euo pipefail

DIR="${POECAL_SLURM_DIR:-/tmp/poecal-slurm}"
CPUS="${POECAL_SLURM_CPUS:-8}"
PORT="${POECAL_SLURM_PORT:-6817}"
CONF="$DIR/slurm.conf"
SOCK="$DIR/munge/munge.socket"
export SLURM_CONF="$CONF"

have_binaries() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
    command -v sbatch >/dev/null && command -v munged >/dev/null
}

install() {
  if have_binaries; then
    echo "slurm and munge already installed"
    return 0
  fi
  if [ "$(id -u)" != 0 ]; then
    echo "installing slurm needs root" >&2
    return 1
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
    slurmctld slurmd slurm-client munge >/dev/null ||
    { apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y \
        --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null; }
  have_binaries
}

write_conf() {
  local host
  host="$(hostname -s)"
  mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log"
  cat >"$CONF" <<EOF
# Written by deploy/slurm/local-cluster.sh: a single-node cluster on $host.
ClusterName=poecal
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
AuthInfo=socket=$SOCK
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
# No cgroups: plain process tracking, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
MailProg=/bin/true
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
# SIGTERM, then SIGKILL after 2 s (scancel).
KillWait=2
# Declare $CPUS CPUs whatever the hardware has (2 here).
SlurmdParameters=config_overrides
NodeName=$host NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=4000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

node_state() {
  timeout 5 sinfo -h -o %t 2>/dev/null | head -1
}

status() {
  [ -f "$CONF" ] || return 1
  case "$(node_state)" in
    idle* | mix* | alloc* | comp*) return 0 ;;
    *) return 1 ;;
  esac
}

start_munge() {
  if [ -S "$SOCK" ] && munge -S "$SOCK" -n </dev/null 2>/dev/null | unmunge -S "$SOCK" >/dev/null 2>&1; then
    return 0
  fi
  mkdir -p "$DIR/munge" "$DIR/munge-key"
  chmod 755 "$DIR/munge"
  chmod 700 "$DIR/munge-key"
  if [ ! -s "$DIR/munge-key/munge.key" ]; then
    dd if=/dev/urandom of="$DIR/munge-key/munge.key" bs=1024 count=1 status=none
    chmod 600 "$DIR/munge-key/munge.key"
  fi
  # --force: munged refuses to run as root otherwise.
  munged --force --socket="$SOCK" --key-file="$DIR/munge-key/munge.key" \
    --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/munge-key/munged.seed"
}

start() {
  if status; then
    echo "slurm already up ($CONF)"
    echo "export SLURM_CONF=$CONF"
    return 0
  fi
  have_binaries || { echo "slurm is not installed (run: $0 install)" >&2; return 1; }
  [ "$(id -u)" = 0 ] || { echo "the local cluster runs as root" >&2; return 1; }
  write_conf
  # A fresh start: no jobs recovered from an earlier cluster.
  rm -rf "$DIR/state" "$DIR/spool" && mkdir -p "$DIR/state" "$DIR/spool"
  start_munge
  [ -f "$DIR/slurmctld.pid" ] && kill -0 "$(cat "$DIR/slurmctld.pid")" 2>/dev/null ||
    slurmctld -f "$CONF"
  [ -f "$DIR/slurmd.pid" ] && kill -0 "$(cat "$DIR/slurmd.pid")" 2>/dev/null ||
    slurmd -f "$CONF"
  for _ in $(seq 1 60); do
    if status; then
      echo "slurm up: node $(hostname -s), $CPUS CPUs declared ($CONF)"
      echo "export SLURM_CONF=$CONF"
      return 0
    fi
    sleep 0.5
  done
  echo "slurm did not come up; logs in $DIR/log:" >&2
  tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 2>/dev/null || true
  return 1
}

wait_gone() { # pidfile
  local pid
  [ -f "$1" ] || return 0
  pid="$(cat "$1")"
  for _ in $(seq 1 40); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.25
  done
  kill -KILL "$pid" 2>/dev/null || true
}

stop() {
  if [ -f "$CONF" ]; then
    timeout 10 scontrol shutdown >/dev/null 2>&1 || true
    wait_gone "$DIR/slurmctld.pid"
    # slurmd normally exits with the controller's shutdown; make sure.
    if [ -f "$DIR/slurmd.pid" ] && kill -0 "$(cat "$DIR/slurmd.pid")" 2>/dev/null; then
      kill -TERM "$(cat "$DIR/slurmd.pid")" 2>/dev/null || true
      wait_gone "$DIR/slurmd.pid"
    fi
  fi
  if [ -S "$SOCK" ]; then
    munged --stop --socket="$SOCK" >/dev/null 2>&1 || true
  fi
  echo "slurm stopped"
}

case "${1:-}" in
  install) install ;;
  start) start ;;
  stop) stop ;;
  status) if status; then echo "slurm up ($CONF)"; else echo "slurm down"; exit 1; fi ;;
  env) echo "export SLURM_CONF=$CONF" ;;
  *) echo "usage: $0 install|start|stop|status|env" >&2; exit 2 ;;
esac
