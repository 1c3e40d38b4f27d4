#!/usr/bin/env bash
# Check that the tutorial's example plugin (examples/ioda-zscore) works as a stranger
# would use it: a fresh venv, ioda installed from this repo, the example installed as a
# separate package, its own tests, then an ioda-bench job that selects it by name.
#
#   bash examples/check_example.sh            # temp dir removed afterwards
#   KEEP=1 bash examples/check_example.sh     # keep it (the venv and the run's outputs)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
TMP="$(mktemp -d "${TMPDIR:-/tmp}/ioda-example.XXXXXX")"
if [[ "${KEEP:-0}" != 1 ]]; then
    trap 'rm -rf "$TMP"' EXIT
fi
start=$SECONDS
step() { printf '\n== [%4ds] %s\n' "$((SECONDS - start))" "$*"; }

step "fresh venv in $TMP/venv"
"$PYTHON" -m venv "$TMP/venv"
pip_install() {
    # pip's warnings about configured package indexes that are absent on this machine
    # would bury the log; everything else pip says on stderr is kept.
    "$TMP/venv/bin/python" -m pip install --quiet "$@" 2>&1 >/dev/null \
        | { grep -v "is ignored: it is neither a file nor a directory" || true; } >&2
}
# torch first, pinned: a looser requirement would pull a multi-GB CUDA build.
pip_install torch==2.13.0
step "pip install -e $REPO"
pip_install -e "$REPO" pytest torch==2.13.0
step "pip install $REPO/examples/ioda-zscore"
# Built from a copy, so the check leaves no build/ folder in the source tree.
cp -r "$REPO/examples/ioda-zscore" "$TMP/ioda-zscore"
pip_install "$TMP/ioda-zscore"

step "the example's own tests"
# Run from the temp dir against the installed package, not the source tree.
(cd "$TMP" && "$TMP/venv/bin/python" -m pytest -q -p no:cacheprovider "$REPO/examples/ioda-zscore/tests")

step "ioda-bench with detector=zscore"
(cd "$TMP" && MUJOCO_GL=egl "$TMP/venv/bin/ioda-bench" task=nav2d condition=ioda detector=zscore \
    episodes=2 task.history_rollouts=50 progress=false hydra.run.dir="$TMP/run")
test -s "$TMP/run/summary.json" || { echo "ioda-bench wrote no summary.json" >&2; exit 1; }
grep -q '"detector": "zscore"' "$TMP/run/summary.json" \
    || { echo "summary.json does not record detector=zscore" >&2; exit 1; }

step "example check passed"

# The task example, in the same venv: examples/check_reacher.sh
IODA_VENV="$TMP/venv" bash "$REPO/examples/check_reacher.sh"
