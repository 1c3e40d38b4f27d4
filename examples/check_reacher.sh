#!/usr/bin/env bash
# Check that the example task package (examples/ioda-reacher) works as a stranger would use
# it: a fresh venv, ioda installed from this repo, the task installed as a separate package,
# its own tests, an ioda-bench job of task=reacher, then a sweep over every registered task
# (reacher included) and ioda-report on it.
#
#   bash examples/check_reacher.sh            # temp dir removed afterwards
#   KEEP=1 bash examples/check_reacher.sh     # keep it (the venv and the runs' outputs)
#   IODA_VENV=/path/to/venv bash examples/check_reacher.sh   # reuse a venv with ioda installed
#                                             # (examples/check_example.sh does, after zscore)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
TMP="$(mktemp -d "${TMPDIR:-/tmp}/ioda-reacher.XXXXXX")"
if [[ "${KEEP:-0}" != 1 ]]; then
    trap 'rm -rf "$TMP"' EXIT
fi
start=$SECONDS
step() { printf '\n== [%4ds] %s\n' "$((SECONDS - start))" "$*"; }
fail() { echo "check_reacher: $*" >&2; exit 1; }

VENV="${IODA_VENV:-$TMP/venv}"
pip_install() {
    # pip's warnings about configured package indexes that are absent on this machine
    # would bury the log; everything else pip says on stderr is kept.
    "$VENV/bin/python" -m pip install --quiet "$@" 2>&1 >/dev/null \
        | { grep -v "is ignored: it is neither a file nor a directory" || true; } >&2
}
if [[ -z "${IODA_VENV:-}" ]]; then
    step "fresh venv in $VENV"
    "$PYTHON" -m venv "$VENV"
    # torch first, pinned: a looser requirement would pull a multi-GB CUDA build.
    pip_install torch==2.13.0
    step "pip install -e $REPO"
    pip_install -e "$REPO" pytest torch==2.13.0
fi
# The example depends on the distribution "ioda-control": it must be the repo just
# installed, never something pip would fetch from an index under that name.
"$VENV/bin/python" -m pip show ioda-control >/dev/null 2>&1 \
    || fail "the repo's distribution is not named ioda-control (see $REPO/pyproject.toml); the example depends on it"

step "pip install $REPO/examples/ioda-reacher"
# Built from a copy, so the check leaves no build/ or egg-info folder in the source tree.
cp -r "$REPO/examples/ioda-reacher" "$TMP/ioda-reacher"
rm -rf "$TMP/ioda-reacher/src/"*.egg-info
pip_install "$TMP/ioda-reacher"

step "the example's own tests"
# Run from the temp dir against the installed package, not the source tree.
(cd "$TMP" && "$VENV/bin/python" -m pytest -q -p no:cacheprovider "$REPO/examples/ioda-reacher/tests")

step "ioda-bench task=reacher condition=ioda"
(cd "$TMP" && "$VENV/bin/ioda-bench" task=reacher condition=ioda episodes=2 progress=false \
    hydra.run.dir="$TMP/run")
test -s "$TMP/run/summary.json" || fail "ioda-bench wrote no summary.json"
"$VENV/bin/python" - "$TMP/run/summary.json" <<'EOF' || fail "summary.json is not a 2-trial reacher summary"
import json, math, sys
summary = json.load(open(sys.argv[1]))["summary"]
assert summary["task"] == "reacher" and summary["trials"] == 2, summary
assert math.isfinite(summary["final_distance"]), summary
EOF

step "ioda-bench -m 'task=glob(*)' condition=rl (every registered task)"
# Every task's job must succeed: a failed job makes the sweep exit 1.
(cd "$TMP" && MUJOCO_GL=egl "$VENV/bin/ioda-bench" -m 'task=glob(*)' condition=rl episodes=1 \
    task.max_steps=40 progress=false hydra.sweep.dir="$TMP/sweep") \
    || fail "a job of the task=glob(*) sweep failed"
grep -l '"task": "reacher"' "$TMP"/sweep/*/summary.json >/dev/null 2>&1 \
    || fail "the sweep's reacher job wrote no summary.json"

step "ioda-report on the sweep"
"$VENV/bin/ioda-report" "$TMP/sweep"
grep -q '^## reacher' "$TMP/sweep/report/report.md" || fail "the report has no reacher section"
test -s "$TMP/sweep/report/reacher_distances.png" || fail "the report lacks the reacher's figure"

step "reacher check passed"
