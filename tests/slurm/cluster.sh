# shellcheck shell=bash
# A throwaway single-node Slurm cluster (Debian's slurm-wlm and munge) for the tests in this
# directory. Source it, then:
#   cluster_start DIR   config, state, logs and sockets in DIR; exports SLURM_CONF; returns 77
#                       with a message on stderr when Slurm cannot start here
#   cluster_stop        stops the daemons cluster_start started, by their recorded PIDs
# The caller sets `trap cluster_stop EXIT INT TERM` (or calls it from its own trap) before
# cluster_start. Nothing is ever stopped by name: only the PIDs recorded here.
# Binaries: $MUNGED, $SLURMCTLD, $SLURMD (default: found on PATH, /usr/sbin).

cluster_pids=()  # munged, slurmctld, slurmd
cluster_ctld_pid=

# Whether process $1 runs (a child that exited but was not waited for is a zombie: no).
cluster_alive() {
  [ -r "/proc/$1/stat" ] && ! grep -q '^[0-9]* (.*) Z' "/proc/$1/stat" 2>/dev/null
}

cluster_skip() {
  echo "SKIP: Slurm cannot start here: $*" >&2
  return 77
}

# A TCP port nothing listens on now.
cluster_free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])'
}

cluster_start() {
  local dir="$1" host port_ctld port_d b pid _
  local PATH="$PATH:/usr/sbin:/sbin"
  MUNGED=${MUNGED:-$(command -v munged || true)}
  SLURMCTLD=${SLURMCTLD:-$(command -v slurmctld || true)}
  SLURMD=${SLURMD:-$(command -v slurmd || true)}
  for b in "munged:$MUNGED" "slurmctld:$SLURMCTLD" "slurmd:$SLURMD" \
           sbatch:"$(command -v sbatch)" scontrol:"$(command -v scontrol)" \
           squeue:"$(command -v squeue)" scancel:"$(command -v scancel)" \
           sinfo:"$(command -v sinfo)"; do
    if [ ! -x "${b#*:}" ]; then
      cluster_skip "no ${b%%:*} (${b#*:}) (Debian: apt-get install slurm-wlm munge)"
      return
    fi
  done
  [ "$(id -u)" -eq 0 ] || { cluster_skip "the daemons must run as root (uid $(id -u))"; return; }
  mkdir -p "$dir"/{state,spool,munge}
  chmod 700 "$dir/munge"
  host=$(hostname -s)
  port_ctld=$(cluster_free_port)
  port_d=$(cluster_free_port)
  dd if=/dev/urandom of="$dir/munge/key" bs=1024 count=1 status=none
  chmod 400 "$dir/munge/key"
  cat >"$dir/slurm.conf" <<CONF
ClusterName=tbetest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port_ctld
SlurmdPort=$port_d
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/socket,cred_expire=5
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=1,sched_interval=1
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmdParameters=config_overrides
MinJobAge=300
KillWait=5
OverTimeLimit=0
InactiveLimit=0
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$dir/slurm.conf"

  "$MUNGED" -F --force --socket="$dir/munge/socket" --key-file="$dir/munge/key" \
    --pid-file="$dir/munge/pid" --log-file="$dir/munge/log" --seed-file="$dir/munge/seed" \
    </dev/null >"$dir/munged.out" 2>&1 &
  cluster_pids+=($!)
  for _ in $(seq 50); do [ -S "$dir/munge/socket" ] && break; sleep 0.1; done
  if [ ! -S "$dir/munge/socket" ]; then
    cat "$dir/munged.out" "$dir/munge/log" >&2 2>/dev/null
    cluster_skip "munged did not start (its log above)"
    return
  fi

  "$SLURMCTLD" -D -i -f "$SLURM_CONF" </dev/null >"$dir/slurmctld.out" 2>&1 &
  cluster_ctld_pid=$!
  cluster_pids+=($!)
  "$SLURMD" -D -N "$host" -f "$SLURM_CONF" </dev/null >"$dir/slurmd.out" 2>&1 &
  cluster_pids+=($!)
  # Up when the node takes jobs.
  for _ in $(seq 100); do
    if sinfo -h -n "$host" -o %t 2>/dev/null | grep -qx idle; then
      return 0
    fi
    for pid in "${cluster_pids[@]}"; do cluster_alive "$pid" || break 2; done
    sleep 0.2
  done
  tail -n 20 "$dir"/slurmctld.{out,log} "$dir"/slurmd.{out,log} >&2 2>/dev/null
  cluster_skip "slurmctld or slurmd stopped, or the node was not up within 20 s (logs above)"
}

cluster_stop() {
  local pid alive _
  [ ${#cluster_pids[@]} -gt 0 ] || return 0
  # Jobs first: their processes hang off slurmstepd, which is not a child of ours.
  if [ -n "$cluster_ctld_pid" ] && cluster_alive "$cluster_ctld_pid" &&
     [ -n "$(squeue -h -o %A 2>/dev/null)" ]; then
    scancel --quiet --full --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 50); do
      [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  for pid in "${cluster_pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 100); do
    alive=0
    for pid in "${cluster_pids[@]}"; do cluster_alive "$pid" && alive=1; done
    [ $alive -eq 0 ] && break
    sleep 0.1
  done
  for pid in "${cluster_pids[@]}"; do
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  cluster_pids=()
  cluster_ctld_pid=
}
