#!/usr/bin/env bash
# ioda installed as a dependency, the way a separate project gets it: build the sdist and
# the wheel (python -m build, the wheel built from the sdist), check the wheel holds every
# package file, install it with the pinned torch into a fresh venv, then, from outside the
# checkout, the README's example, the zscore example package against it (its tests and an
# ioda-bench job) and the reacher example package (examples/check_reacher.sh).
#
#   bash tools/check_wheel.sh            # temp dir removed afterwards
#   KEEP=1 bash tools/check_wheel.sh     # keep it (dist/, the venv and the runs' outputs)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
BUILD_PY="${BUILD_PY:-$REPO/.venv/bin/python}"   # has `build` (the dev extra)
TMP="$(mktemp -d "${TMPDIR:-/tmp}/ioda-wheel.XXXXXX")"
if [[ "${KEEP:-0}" != 1 ]]; then
    trap 'rm -rf "$TMP"' EXIT
fi
start=$SECONDS
step() { printf '\n== [%4ds] %s\n' "$((SECONDS - start))" "$*"; }
fail() { echo "check_wheel: $*" >&2; exit 1; }

step "python -m build (sdist, then the wheel from it) in a copy of the checkout"
# A copy of what git would commit, so the build leaves no build/ or egg-info in the tree.
mkdir "$TMP/src"
(cd "$REPO" && git ls-files -z --cached --others --exclude-standard \
    | while IFS= read -r -d '' f; do [[ -f "$f" ]] && printf '%s\0' "$f"; done \
    | xargs -0 cp --parents -t "$TMP/src")
"$BUILD_PY" -m build --outdir "$TMP/dist" "$TMP/src" >"$TMP/build.log" 2>&1 \
    || { tail -40 "$TMP/build.log" >&2; fail "python -m build failed (log above)"; }
grep -i "warn" "$TMP/build.log" | grep -iv "no previously-included\|byte-compiling is disabled" >&2 || true
WHEEL="$(ls "$TMP"/dist/ioda_control-*.whl)"
SDIST="$(ls "$TMP"/dist/ioda_control-*.tar.gz)"
echo "built $(basename "$WHEEL") ($(du -h "$WHEEL" | cut -f1)) and $(basename "$SDIST")"
"$BUILD_PY" "$REPO/tools/wheel_contents.py" "$WHEEL"

step "fresh venv: the wheel, with torch pinned"
"$PYTHON" -m venv "$TMP/venv"
VENV="$TMP/venv"
pip_install() {
    # pip's warnings about configured package indexes that are absent on this machine
    # would bury the log; everything else pip says on stderr is kept.
    "$VENV/bin/python" -m pip install --quiet "$@" 2>&1 >/dev/null \
        | { grep -v "is ignored: it is neither a file nor a directory" || true; } >&2
}
# torch first, pinned: a looser requirement would pull a multi-GB CUDA build.
pip_install torch==2.13.0
pip_install "$WHEEL" pytest torch==2.13.0
where="$(cd "$TMP" && "$VENV/bin/python" -c 'import ioda, pathlib; print(pathlib.Path(ioda.__file__).parent)')"
case "$where" in
    "$VENV"/*) echo "ioda imports from $where" ;;
    *) fail "ioda imports from $where, not from the wheel installed in $VENV" ;;
esac

step "the README's example, as written, from outside the checkout"
"$VENV/bin/python" - "$REPO/README.md" "$TMP/readme_example.py" <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
blocks = [b for info, b in re.findall(r"^```python([^\n]*)\n(.*?)^```", text, re.M | re.S)
          if "Sketch" not in info]
open(sys.argv[2], "w").write(blocks[0])
EOF
(cd "$TMP" && MUJOCO_GL=egl "$VENV/bin/python" readme_example.py) | tee "$TMP/readme_example.out"
grep -q "ioda: " "$TMP/readme_example.out" || fail "the README's example printed no ioda line"

step "the zscore example package, installed against the wheel"
cp -r "$REPO/examples/ioda-zscore" "$TMP/ioda-zscore"
rm -rf "$TMP/ioda-zscore/src/"*.egg-info
pip_install "$TMP/ioda-zscore[test]"
(cd "$TMP" && "$VENV/bin/python" -m pytest -q -p no:cacheprovider "$TMP/ioda-zscore/tests")

step "ioda-bench with detector=zscore"
(cd "$TMP" && MUJOCO_GL=egl "$VENV/bin/ioda-bench" task=nav2d condition=ioda detector=zscore \
    episodes=2 task.history_rollouts=50 progress=false hydra.run.dir="$TMP/run")
test -s "$TMP/run/summary.json" || fail "ioda-bench wrote no summary.json"
grep -q '"detector": "zscore"' "$TMP/run/summary.json" \
    || fail "summary.json does not record detector=zscore"

step "the reacher example package, installed against the wheel"
IODA_VENV="$VENV" bash "$REPO/examples/check_reacher.sh"

step "wheel check passed"
