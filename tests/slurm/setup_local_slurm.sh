#!/usr/bin/env bash
# A one-node SLURM cluster on this machine (loopback only), for `make test-slurm`:
# munged, mariadb, slurmdbd (accounting: the executor plugin asks `sacct` for job states),
# slurmctld and slurmd, started directly (no systemd). Idempotent: packages are installed
# once, configs rewritten, daemons that already answer are left running. Needs root.
#
#   tests/slurm/setup_local_slurm.sh          # set up / check; prints sinfo
#   tests/slurm/setup_local_slurm.sh stop     # stop the daemons it started
#
# Cluster "flowup", partition "debug" (the only one, default), account "flowup".
# The node: CPUs = nproc, RealMemory = `free -m` total minus MEM_MARGIN_MB (default 2048).
set -euo pipefail

CLUSTER=flowup
PARTITION=debug
ACCOUNT=flowup
MEM_MARGIN_MB=${MEM_MARGIN_MB:-2048}
CONF=/etc/slurm
SPOOL=/var/spool/slurm
LOGDIR=/var/log/slurm
RUN=/run/slurm
DB_PASS=flowup-local          # loopback-only test database, not a secret

[ "$(id -u)" -eq 0 ] || { echo "setup_local_slurm.sh: needs root" >&2; exit 1; }

alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

stop() {
  for d in slurmd slurmctld slurmdbd; do
    if alive "$RUN/$d.pid"; then kill "$(cat "$RUN/$d.pid")"; echo "stopped $d"; fi
  done
  if alive /run/mysqld/mysqld.pid; then kill "$(cat /run/mysqld/mysqld.pid)"; echo "stopped mariadb"; fi
  if alive /run/munge/munged.pid; then kill "$(cat /run/munge/munged.pid)"; echo "stopped munged"; fi
}
if [ "${1:-}" = stop ]; then stop; exit 0; fi

wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...
  local t=$1 what=$2; shift 2
  for _ in $(seq "$t"); do "$@" >/dev/null 2>&1 && return 0; sleep 1; done
  echo "setup_local_slurm.sh: $what did not come up within ${t}s" >&2; return 1
}

# --- packages (Debian's) -------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmdbd >/dev/null \
   || ! command -v munged >/dev/null || ! command -v mariadbd >/dev/null \
   || ! compgen -G '/usr/lib/*/pmix2/lib/libpmix.so' >/dev/null; then  # srun --mpi=pmix
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    slurm-wlm slurmdbd munge mariadb-server libpmix-dev
fi

mkdir -p "$CONF" "$SPOOL/ctld" "$SPOOL/d" "$LOGDIR" "$RUN"

# --- munge ----------------------------------------------------------------------------------
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
fi
chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- /usr/sbin/munged
  wait_for 20 munged sh -c 'munge -n | unmunge'
fi

# --- mariadb + the accounting database ------------------------------------------------------
mkdir -p /run/mysqld && chown mysql:mysql /run/mysqld
if [ ! -d /var/lib/mysql/mysql ]; then
  mariadb-install-db --user=mysql --datadir=/var/lib/mysql >/dev/null
fi
if ! mariadb-admin ping >/dev/null 2>&1; then
  (mariadbd --user=mysql --datadir=/var/lib/mysql --bind-address=127.0.0.1 \
     --pid-file=/run/mysqld/mysqld.pid --socket=/run/mysqld/mysqld.sock \
     >>"$LOGDIR/mariadb.log" 2>&1 &)
  wait_for 60 mariadb mariadb-admin ping
fi
mariadb -u root <<SQL
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
FLUSH PRIVILEGES;
SQL

# --- configuration --------------------------------------------------------------------------
CPUS=$(getconf _NPROCESSORS_ONLN)   # not nproc: it follows OMP_NUM_THREADS
MEM_TOTAL=$(free -m | awk '/^Mem:/ {print $2}')
REAL_MEM=$((MEM_TOTAL - MEM_MARGIN_MB))

cat >"$CONF/slurmdbd.conf" <<EOF
# written by tests/slurm/setup_local_slurm.sh
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
SlurmUser=root
LogFile=$LOGDIR/slurmdbd.log
PidFile=$RUN/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=$DB_PASS
StorageLoc=slurm_acct_db
EOF
chmod 600 "$CONF/slurmdbd.conf"

cat >"$CONF/slurm.conf.new" <<EOF
# written by tests/slurm/setup_local_slurm.sh: one node, loopback only
ClusterName=$CLUSTER
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$SPOOL/ctld
SlurmdSpoolDir=$SPOOL/d
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$LOGDIR/slurmctld.log
SlurmdLogFile=$LOGDIR/slurmd.log
ReturnToService=2
# no cgroups in a container: plain process tracking, CPU binding by affinity
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
MpiDefault=pmix
# CPUs and memory are both consumable: --mem is a reservation the scheduler honours
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# accounting: job states for the executor plugin (sacct), Elapsed/MaxRSS/ReqMem per job,
# and the plugin's --comment (rule and wildcards) in sacct -o Comment
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoreFlags=job_comment
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=task=1
JobCompType=jobcomp/none
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$REAL_MEM State=UNKNOWN
PartitionName=$PARTITION Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
changed=1
if [ -f "$CONF/slurm.conf" ] && cmp -s "$CONF/slurm.conf.new" "$CONF/slurm.conf"; then changed=0; fi
mv "$CONF/slurm.conf.new" "$CONF/slurm.conf"
printf 'ConstrainCores=no\n' >"$CONF/cgroup.conf"

# --- daemons --------------------------------------------------------------------------------
if ! alive "$RUN/slurmdbd.pid"; then
  slurmdbd
  wait_for 60 slurmdbd sacctmgr -n list cluster
fi
if ! sacctmgr -n -P list cluster format=cluster | grep -qx "$CLUSTER"; then
  sacctmgr -i add cluster "$CLUSTER" >/dev/null
fi
if ! sacctmgr -n -P list account format=account | grep -qx "$ACCOUNT"; then
  sacctmgr -i add account "$ACCOUNT" cluster="$CLUSTER" description="flowup tests" \
    organization=flowup >/dev/null
fi
if ! sacctmgr -n -P list user root format=defaultaccount | grep -qx "$ACCOUNT"; then
  sacctmgr -i add user root account="$ACCOUNT" defaultaccount="$ACCOUNT" >/dev/null
fi

stop_daemon() {  # a changed node line needs a restart (scontrol reconfigure refuses it)
  if alive "$RUN/$1.pid"; then
    kill "$(cat "$RUN/$1.pid")"
    for _ in $(seq 30); do alive "$RUN/$1.pid" || break; sleep 1; done
  fi
}
if [ "$changed" -eq 1 ]; then stop_daemon slurmd; stop_daemon slurmctld; fi
if ! alive "$RUN/slurmctld.pid"; then
  slurmctld
  wait_for 60 slurmctld scontrol ping
fi
if ! alive "$RUN/slurmd.pid"; then
  slurmd -N localhost
fi
# idle (or mixed/allocated when jobs already run): the node answers and accepts work
wait_for 90 "node localhost (idle)" sh -c \
  "sinfo -h -n localhost -o %T | grep -Eq '^(idle|mixed|allocated)'"
sinfo -N -o "%N %P %T %c %m"
