#!/usr/bin/env bash
# A one-node Slurm cluster on 127.0.0.1 for the tests (munged, slurmctld, slurmd from
# Debian's packages), with no systemd. Everything lives under $TRIAX_SLURM_DIR
# (default /tmp/triax-slurm): slurm.conf, state, spool, logs, pid files. Clients find the
# cluster through SLURM_CONF=$TRIAX_SLURM_DIR/slurm.conf (`env` prints the line to export).
#
# Usage: deploy/slurm/test-cluster.sh start|stop|status|env
#   start: writes the conf, starts the daemons, waits until sinfo shows the node idle;
#          exits 1 with the daemons' logs when that does not happen within 60 s.
#   stop:  SIGTERM to the daemons this script started (their saved pids), then SIGKILL.
# Must run as root (slurmd runs jobs as their users; munged and slurmctld drop to their
# users with setpriv / SlurmUser).
set -euo pipefail

DIR="${TRIAX_SLURM_DIR:-/tmp/triax-slurm}"
CONF="$DIR/slurm.conf"
NODE="$(hostname -s)"
CPUS="${TRIAX_SLURM_CPUS:-$(nproc)}"
CTLD_PORT="${TRIAX_SLURM_CTLD_PORT:-6817}"
SLURMD_PORT="${TRIAX_SLURM_SLURMD_PORT:-6818}"

log() { echo "test-cluster: $*" >&2; }
die() {
  log "ERROR: $*"
  for f in "$DIR"/log/*.log; do
    [ -f "$f" ] && { echo "---- $f (last 30 lines)" >&2; tail -n 30 "$f" >&2; }
  done
  exit 1
}

write_conf() {
  mkdir -p "$DIR"/{state,spool,log,run}
  chown slurm:slurm "$DIR/state"
  chmod 755 "$DIR" "$DIR/log" "$DIR/run"
  touch "$DIR/log/slurmctld.log"
  chown slurm:slurm "$DIR/log/slurmctld.log"
  cat >"$CONF" <<CONF_EOF
# Written by deploy/slurm/test-cluster.sh: a one-node test cluster on 127.0.0.1.
ClusterName=triaxtest
SlurmctldHost=${NODE}(127.0.0.1)
SlurmctldPort=${CTLD_PORT}
SlurmdPort=${SLURMD_PORT}
AuthType=auth/munge
SlurmUser=slurm
SlurmdUser=root
StateSaveLocation=${DIR}/state
SlurmdSpoolDir=${DIR}/spool
SlurmctldPidFile=${DIR}/run/slurmctld.pid
SlurmdPidFile=${DIR}/run/slurmd.pid
SlurmctldLogFile=${DIR}/log/slurmctld.log
SlurmdLogFile=${DIR}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
# Keep ended jobs visible to squeue for 10 minutes (triaxd reads their final state).
MinJobAge=600
# Seconds between SIGTERM and SIGKILL at scancel / time limit: room for a last checkpoint.
KillWait=10
SchedulerParameters=sched_min_interval=0
NodeName=${NODE} NodeAddr=127.0.0.1 CPUs=${CPUS} RealMemory=2000 State=UNKNOWN
PartitionName=debug Nodes=${NODE} Default=YES MaxTime=INFINITE State=UP
CONF_EOF
}

munge_ok() { munge -n 2>/dev/null | unmunge >/dev/null 2>&1; }

alive() { [ -f "$DIR/run/$1.pid" ] && kill -0 "$(cat "$DIR/run/$1.pid")" 2>/dev/null; }

start() {
  [ "$(id -u)" -eq 0 ] || die "must run as root"
  for b in munged slurmctld slurmd sinfo; do
    command -v "$b" >/dev/null || [ -x "/usr/sbin/$b" ] ||
      die "$b is not installed (deploy/install-deps.sh installs slurmctld slurmd slurm-client munge)"
  done
  write_conf
  export SLURM_CONF="$CONF"
  if ! munge_ok; then
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    [ -f /etc/munge/munge.key ] || /usr/sbin/mungekey --create
    setpriv --reuid=munge --regid=munge --init-groups /usr/sbin/munged -F \
      >"$DIR/log/munged.log" 2>&1 &
    echo $! >"$DIR/run/munged.pid"
    for _ in $(seq 50); do munge_ok && break; sleep 0.1; done
    munge_ok || die "munged did not start"
  fi
  if ! alive slurmctld; then
    /usr/sbin/slurmctld -D -f "$CONF" >>"$DIR/log/slurmctld.out" 2>&1 &
    echo $! >"$DIR/run/slurmctld.pid.sh"
  fi
  if ! alive slurmd; then
    /usr/sbin/slurmd -D -f "$CONF" -N "$NODE" >>"$DIR/log/slurmd.out" 2>&1 &
    echo $! >"$DIR/run/slurmd.pid.sh"
  fi
  for _ in $(seq 600); do
    state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null || true)
    case "$state" in
      idle | mixed | allocated) log "node $NODE is $state (SLURM_CONF=$CONF)"; return 0 ;;
      *down* | *drain*) scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 || true ;;
    esac
    sleep 0.1
  done
  die "the node did not become idle within 60 s (sinfo: '${state:-no answer}')"
}

stop() {
  for d in slurmd slurmctld munged; do
    for f in "$DIR/run/$d.pid.sh" "$DIR/run/$d.pid"; do
      [ -f "$f" ] || continue
      pid=$(cat "$f")
      if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
      fi
      rm -f "$f"
    done
  done
  log "stopped"
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF="$CONF" sinfo ;;
  env) echo "export SLURM_CONF=$CONF" ;;
  *) echo "usage: $0 start|stop|status|env" >&2; exit 2 ;;
esac
