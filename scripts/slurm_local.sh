#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the SLURM tests (tests/test_slurm.py) and CI:
# Debian's slurm-wlm and munge from apt, munged / slurmctld / slurmd started without systemd
# (containers have none), no cgroups and no accounting database. Works with Debian 12
# (slurm 22.05) and 13 (slurm 24.11): the config uses only settings both accept.
# Idempotent: a no-op when the node is already up. Where it cannot run (not root, no apt)
# it prints "[slurm] skip: <reason>" and exits 0: the SLURM tests then skip, saying why.
#   scripts/slurm_local.sh          # start (or check) -> "[slurm] up: partition debug ..."
#   scripts/slurm_local.sh stop     # stop the three daemons
set -euo pipefail
PARTITION=${ROBOREEL_SLURM_LOCAL_PARTITION:-debug}
RUN=/run/slurm-local SPOOL=/var/spool/slurm-local LOGS=/var/log/slurm-local
CONF=/etc/slurm/slurm.conf
t0=$(date +%s)

skip() { echo "[slurm] skip: $*"; exit 0; }
# A daemon named by its pid file runs (a zombie does not: a container's pid 1 may never reap it).
alive() { [ -f "$1" ] && ps -o stat= -p "$(cat "$1")" 2>/dev/null | grep -qv '^Z'; }
node_up() { timeout 20 sinfo -h -p "$PARTITION" -o %t 2>/dev/null | grep -qxE '(idle|mix|alloc|comp)'; }

stop() {
  for pid in "$RUN/slurmd.pid" "$RUN/slurmctld.pid" /run/munge/munged.pid; do
    alive "$pid" && kill "$(cat "$pid")" && echo "[slurm] stopped $(basename "$pid" .pid)"
  done
  return 0
}
if [ "${1:-start}" = stop ]; then stop; exit 0; fi

if command -v sinfo >/dev/null && alive /run/munge/munged.pid && alive "$RUN/slurmctld.pid" \
   && alive "$RUN/slurmd.pid" && node_up; then
  echo "[slurm] up: partition $PARTITION (already running)"; exit 0
fi
[ "$(id -u)" -eq 0 ] || skip "not root (the daemons and apt need it)"
command -v apt-get >/dev/null || skip "no apt-get on this machine"

install_packages() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null && return 0
  export DEBIAN_FRONTEND=noninteractive
  local pkgs=(slurm-wlm munge)
  # A stale or empty package list (a fresh image) fails fast: refresh it and try once more.
  apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null 2>&1 \
    || { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null; } \
    || skip "apt-get could not install ${pkgs[*]}"
}

start_munge() {
  mkdir -p /etc/munge /run/munge /var/lib/munge /var/log/munge
  if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then mungekey --create --keyfile=/etc/munge/munge.key --force
    else dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; fi
  fi
  chown munge:munge /etc/munge /etc/munge/munge.key /run/munge /var/lib/munge /var/log/munge
  chmod 0700 /etc/munge; chmod 0400 /etc/munge/munge.key; chmod 0755 /run/munge
  if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    runuser -u munge -- /usr/sbin/munged --force  # --force: past a socket a killed munged left
    for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && return 0; sleep 0.1; done
    skip "munged did not start"
  fi
}

write_conf() {
  # One node: this machine, with the CPUs and memory slurmd itself detects.
  local host node
  host=$(hostname -s)
  node=$(slurmd -C 2>/dev/null | head -1)
  [[ "$node" == NodeName=* ]] || skip "slurmd -C printed no node line"
  mkdir -p /etc/slurm "$RUN" "$SPOOL/ctld" "$SPOOL/d" "$LOGS"
  cat > "$CONF.new" <<EOF
# Written by roboreel scripts/slurm_local.sh: a one-node cluster for tests. Accepted by slurm 22.05 and 24.11.
ClusterName=roboreel
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
KillWait=5
MinJobAge=300
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
StateSaveLocation=$SPOOL/ctld
SlurmdSpoolDir=$SPOOL/d
SlurmctldLogFile=$LOGS/slurmctld.log
SlurmdLogFile=$LOGS/slurmd.log
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  if cmp -s "$CONF.new" "$CONF"; then rm "$CONF.new"; return 1; fi
  mv "$CONF.new" "$CONF"
}

start_slurm() {
  if write_conf; then  # a new config: daemons still running on the old one start over
    for pid in "$RUN/slurmd.pid" "$RUN/slurmctld.pid"; do
      alive "$pid" && { kill "$(cat "$pid")"; while alive "$pid"; do sleep 0.1; done; }
    done
  fi
  alive "$RUN/slurmctld.pid" || slurmctld
  alive "$RUN/slurmd.pid" || slurmd
  local host; host=$(hostname -s)
  for i in $(seq 300); do
    node_up && return 0
    # A node left down or drained by an earlier run of these daemons: put it back once.
    [ "$i" = 50 ] && scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
    sleep 0.1
  done
  tail -5 "$LOGS/slurmctld.log" "$LOGS/slurmd.log" >&2 || true
  skip "the node did not come up within 30 s (logs in $LOGS)"
}

install_packages
t1=$(date +%s)
start_munge
start_slurm
. /etc/os-release
echo "[slurm] up: partition $PARTITION, node $(hostname -s) ($(sinfo -h -o '%c CPUs, %m MB' | head -1)); $(sinfo -V)," \
  "${PRETTY_NAME}; install $((t1 - t0)) s, start $(( $(date +%s) - t1 )) s"
