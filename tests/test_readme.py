"""The README and the docs' Python blocks: the ones that claim to run, run as written.

A ```` ```python ```` block on a page is one of three kinds: an include of a file
(``--8<--``; the example packages' own tests run those files), a sketch, whose fence says
so where the reader sees it (``title="Sketch (not run: ...)"``), or code that runs. A
page's runnable blocks run in order as one script, in a fresh interpreter in an empty
folder (``make check-code-blocks``, in CI); the fast tests check that they compile and
that every block is one of the three.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)
SKETCH = 'title="Sketch (not run'
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _blocks(page: Path) -> list[tuple[str, str]]:
    return [(info, body) for info, body in FENCE.findall(page.read_text())]


def _runnable(page: Path) -> list[str]:
    return [body for info, body in _blocks(page)
            if SKETCH not in info and not body.lstrip().startswith("--8<--")]


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT))


RUNNABLE_PAGES = [p for p in PAGES if _runnable(p)]


def test_the_readme_is_short_and_starts_with_use():
    lines = README.read_text().splitlines()
    assert len(lines) < 200, f"README.md has {len(lines)} lines; keep it under 200"
    headings = [line for line in lines if line.startswith("## ")]
    assert headings[:2] == ["## Quick start", "## Use it"], headings
    assert "make demo" in README.read_text() and "make test" in README.read_text()


def test_the_readme_sums_up_the_leaderboards_in_one_bullet_with_their_pages():
    text = README.read_text()
    bullets = [b for b in text.split("\n- ") if "leaderboard" in b.lower()]
    assert len(bullets) == 1, bullets
    for page in ("docs/leaderboard.md", "docs/leaderboard_pour.md", "docs/leaderboard_tasks.md"):
        assert page in bullets[0]


def test_the_readme_links_to_files_that_exist():
    missing = [target for target in LINK.findall(README.read_text())
               if "://" not in target and not (ROOT / target).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


def test_the_readme_example_runs_on_shipped_data_without_unpickling():
    example = _runnable(README)[0]
    assert "SAC.load" not in example and "load_sac_actor" in example
    assert "rollouts.npz" not in example


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_every_python_block_runs_or_says_it_is_a_sketch(page):
    """A block that does not compile must be marked as a sketch, where the reader sees it."""
    for i, body in enumerate(_runnable(page)):
        compile(body, f"{_name(page)} block {i}", "exec")


@pytest.mark.slow
@pytest.mark.parametrize("page", RUNNABLE_PAGES, ids=_name)
def test_the_blocks_that_claim_to_run_do(page, tmp_path):
    script = tmp_path / "blocks.py"
    script.write_text("\n\n".join(_runnable(page)))
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    if page == README:  # what the README says the example prints
        claimed = re.search(r"It prints (.*?)\.", README.read_text(), re.DOTALL).group(1)
        for line in re.findall(r"`([^`]+)`", claimed):
            assert line in done.stdout, (line, done.stdout)
