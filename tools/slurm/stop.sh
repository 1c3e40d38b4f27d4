#!/usr/bin/env bash
# Stops the single-node cluster that start.sh started: slurmctld and slurmd (through
# `scontrol shutdown`), slurmdbd, and MariaDB and munged if start.sh started them. Run as root.
set -euo pipefail

DIR=${IODA_SLURM_DIR:-/var/tmp/ioda-slurm}
CONF=/etc/slurm/slurm.conf
if [ ! -e "$CONF" ] || ! grep -qF "# written by ioda tools/slurm/start.sh" "$CONF"; then
  echo "stop.sh: $CONF was not written by start.sh; not stopping a cluster this script did not start" >&2
  exit 2
fi

pid_of() { cat "$1" 2>/dev/null || true; }
running() { ps -o stat= -p "$1" 2>/dev/null | grep -q '^[^Z]'; }  # a zombie has stopped
wait_gone() {  # up to 30 s
  [ -n "$1" ] || return 0
  for _ in $(seq 300); do running "$1" || return 0; sleep 0.1; done
  echo "stop.sh: $2 (process $1) still running after 30 s" >&2
  return 1
}

CTLD=$(pid_of "$DIR/slurmctld.pid")
SLURMD=$(pid_of "$DIR/slurmd.pid")
scontrol shutdown >/dev/null 2>&1 || true
wait_gone "$CTLD" slurmctld
wait_gone "$SLURMD" slurmd
DBD=$(pid_of "$DIR/slurmdbd.pid")
[ -z "$DBD" ] || kill "$DBD" 2>/dev/null || true
wait_gone "$DBD" slurmdbd
if [ -e "$DIR/mariadb.ours" ]; then
  DB=$(pid_of /run/mysqld/ioda.pid)
  [ -z "$DB" ] || kill "$DB" 2>/dev/null || true
  wait_gone "$DB" mariadbd
  rm -f "$DIR/mariadb.ours"
fi
if [ -e "$DIR/munged.ours" ]; then
  MUNGED=$(pid_of /run/munge/munged.pid)
  [ -z "$MUNGED" ] || kill "$MUNGED" 2>/dev/null || true
  wait_gone "$MUNGED" munged
  rm -f "$DIR/munged.ours"
fi
echo "slurm stopped"
