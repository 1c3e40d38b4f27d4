#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, from Debian's slurm-wlm and munge packages:
# one node (this host, with the CPUs and memory `slurmd -C` finds) in one partition, `debug`,
# with accounting (slurmdbd on MariaDB) so that `sacct` answers as on a real cluster.
# Installs the packages if missing, writes /etc/slurm/slurm.conf and slurmdbd.conf, starts
# munged, MariaDB, slurmdbd, slurmctld and slurmd, and waits until `sinfo` shows the node
# idle. Run as root; stop with stop.sh.
#
#   sudo tools/slurm/start.sh
#   .venv/bin/ioda-bench -m hydra/launcher=slurm hydra.launcher.mem_gb=1 condition=rl,stop,ioda
#   sudo tools/slurm/stop.sh
#
# Logs, pid files and spool live in $IODA_SLURM_DIR (default /var/tmp/ioda-slurm).
set -euo pipefail

DIR=${IODA_SLURM_DIR:-/var/tmp/ioda-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by ioda tools/slurm/start.sh"

if [ "$(id -u)" != 0 ]; then
  echo "start.sh: run as root (sudo $0): it installs packages and starts system daemons" >&2
  exit 2
fi
for conf in "$CONF" /etc/slurm/slurmdbd.conf; do
  if [ -e "$conf" ] && ! grep -qF "$MARK" "$conf"; then
    echo "start.sh: $conf exists and was not written by this script; not touching a real cluster's config" >&2
    exit 2
  fi
done

for tool in slurmctld slurmd slurmdbd munged mariadbd; do
  if ! command -v $tool >/dev/null; then
    echo "installing slurm-wlm, slurmdbd, munge and mariadb-server"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends slurm-wlm slurmdbd munge mariadb-server >/dev/null
    break
  fi
done

mkdir -p "$DIR/state" "$DIR/spool" /etc/slurm

# munge: a key, then the daemon (as the munge user, as Debian's service runs it).
if [ ! -s /etc/munge/munge.key ]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- /usr/sbin/munged
  touch "$DIR/munged.ours"   # stop.sh stops only a munged that this script started
  for _ in $(seq 50); do munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi
munge -n </dev/null | unmunge >/dev/null

# Accounting: MariaDB on its Unix socket only (no TCP port), slurmdbd logging in as root
# through that socket (no password to keep).
mkdir -p /run/mysqld
chown mysql:mysql /run/mysqld
if ! mariadb-admin ping --silent >/dev/null 2>&1; then
  setsid mariadbd --user=mysql --skip-networking --pid-file=/run/mysqld/ioda.pid >>"$DIR/mariadb.log" 2>&1 &
  touch "$DIR/mariadb.ours"   # stop.sh stops only a MariaDB that this script started
  for _ in $(seq 100); do mariadb-admin ping --silent >/dev/null 2>&1 && break; sleep 0.2; done
fi
mariadb -e "CREATE DATABASE IF NOT EXISTS slurm_acct_db"
cat > /etc/slurm/slurmdbd.conf.tmp <<CONF
$MARK
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
LogFile=$DIR/slurmdbd.log
PidFile=$DIR/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=root
StorageLoc=slurm_acct_db
CONF
chmod 600 /etc/slurm/slurmdbd.conf.tmp
mv /etc/slurm/slurmdbd.conf.tmp /etc/slurm/slurmdbd.conf

# The node as slurmd sees it (CPUs, sockets, cores, RealMemory), reached on the loopback.
HOST=$(hostname -s)
NODE=$(slurmd -C | head -n 1)
case "$NODE" in NodeName=*) ;; *) echo "start.sh: slurmd -C printed no node line: $NODE" >&2; exit 1 ;; esac
cat > "$CONF.tmp" <<CONF
$MARK: a single-node cluster on $HOST
ClusterName=ioda
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
# No cgroups in a container: track processes by parent id, bind nothing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# One job per CPU (ioda jobs ask for one), memory counted against the node's.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
# Accounting through slurmdbd: sacct reports each job's state, which submitit polls.
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
$NODE NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
mv "$CONF.tmp" "$CONF"

alive() { [ -s "$1" ] && ps -o stat= -p "$(cat "$1")" 2>/dev/null | grep -q '^[^Z]'; }  # not a zombie
if ! alive "$DIR/slurmdbd.pid"; then
  slurmdbd
  for _ in $(seq 100); do sacctmgr -n list cluster >/dev/null 2>&1 && break; sleep 0.2; done
fi
sacctmgr -n list cluster format=cluster | grep -qw ioda || sacctmgr -i add cluster ioda >/dev/null
alive "$DIR/slurmctld.pid" || slurmctld
alive "$DIR/slurmd.pid" || slurmd

for _ in $(seq 60); do
  STATE=$(sinfo -h -N -n "$HOST" -o %T 2>/dev/null || true)
  case "$STATE" in
    idle) break ;;
    down*|drain*) scontrol update nodename="$HOST" state=resume 2>/dev/null || true ;;
  esac
  sleep 1
done
if [ "$STATE" != idle ]; then
  echo "start.sh: node $HOST is '${STATE:-unknown}' after 60 s; see $DIR/slurmctld.log and $DIR/slurmd.log" >&2
  exit 1
fi
sinfo
