"""The docs keep up with the code: every hook is documented, every plugin is in the reference."""

import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ioda
from ioda.core import hookspecs
from ioda.core.plugins import DEFAULT_PLUGINS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PLUGINS_PAGE = DOCS / "plugins.md"
REFERENCE = sorted(p for p in [DOCS / "reference.md", *(DOCS / "reference").glob("*.md")] if p.exists())
DIRECTIVE = re.compile(r"^:::\s+([\w.]+)\s*$", re.MULTILINE)
SNIPPET = re.compile(r'^--8<--\s+"([^"]+)"\s*$', re.MULTILINE)

HOOKS = sorted(name for name, obj in vars(hookspecs).items()
               if callable(obj) and hasattr(obj, "ioda_spec"))
BUILTINS = sorted((kind, name, cls) for kind in ("detector", "metric", "search")
                  for name, cls in ioda.registry(kind).items()
                  if cls.__module__.startswith("ioda."))


def _reference_text() -> str:
    return "\n".join(p.read_text() for p in REFERENCE)


def _documented_modules() -> set[str]:
    return set(DIRECTIVE.findall(_reference_text()))


def test_hookspecs_are_found():
    assert {"register_detectors", "register_metrics", "register_searches"} <= set(HOOKS)


@pytest.mark.parametrize("hook", HOOKS)
def test_every_hook_is_documented_with_its_signature(hook):
    signature = f"{hook}{inspect.signature(getattr(hookspecs, hook), eval_str=True)}"
    headings = [line for line in PLUGINS_PAGE.read_text().splitlines() if line.startswith("#")]
    assert any(signature in line for line in headings), (
        f"docs/plugins.md has no heading with the hook's signature `{signature}`; "
        "add one to its Hook reference section"
    )


def test_reference_pages_exist_and_document_the_public_api():
    assert REFERENCE, "no API reference pages under docs/"
    assert "ioda" in _documented_modules(), "the reference has no `::: ioda` directive"


@pytest.mark.parametrize("module", sorted(
    f"ioda.core.{p.stem}" for p in (ROOT / "ioda" / "core").glob("*.py") if p.stem != "__init__"))
def test_every_core_module_is_in_the_reference(module):
    assert module in _documented_modules(), f"add `::: {module}` to a page under docs/reference/"


@pytest.mark.parametrize("module", DEFAULT_PLUGINS)
def test_every_builtin_plugin_module_is_in_the_reference(module):
    assert module in _documented_modules(), f"add `::: {module}` to a page under docs/reference/"


@pytest.mark.parametrize(("kind", "name", "cls"), BUILTINS, ids=[f"{k}-{n}" for k, n, _ in BUILTINS])
def test_every_builtin_plugin_appears_in_the_reference(kind, name, cls):
    modules, text = _documented_modules(), _reference_text()
    covered = cls.__module__ in modules or f"`{name}`" in text
    assert covered, (f"{kind} {name!r} ({cls.__module__}.{cls.__qualname__}) is not in the "
                     f"reference; add `::: {cls.__module__}` to docs/reference/")


def test_tutorial_includes_the_example_package_files():
    included = SNIPPET.findall(PLUGINS_PAGE.read_text())
    example = ROOT / "examples" / "ioda-zscore"
    expected = {"pyproject.toml", "src/ioda_zscore/__init__.py", "tests/test_zscore.py"}
    assert {f"examples/ioda-zscore/{f}" for f in expected} <= set(included)
    for path in included:
        assert (ROOT / path).is_file(), f"docs/plugins.md includes {path}, which does not exist"
    assert (example / "pyproject.toml").read_text().count("[project.entry-points.ioda]") == 1


def test_nav_pages_exist():
    nav = re.findall(r":\s+([\w/.-]+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.MULTILINE)
    assert nav, "mkdocs.yml has no nav"
    missing = [page for page in nav if not (DOCS / page).is_file()]
    assert not missing, f"mkdocs.yml's nav names missing pages: {missing}"


@pytest.mark.slow
def test_docs_build_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings_handlers.python")
    mkdocs = shutil.which("mkdocs", path=str(Path(sys.executable).parent)) or "mkdocs"
    result = subprocess.run([mkdocs, "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                            cwd=ROOT, capture_output=True, text=True, timeout=600,
                            env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert result.returncode == 0, result.stdout + result.stderr


ACTIVATE = ("source .venv/bin/activate", "quickstart.md#activate-the-environment")


@pytest.mark.parametrize("page", ["quickstart.md", "sweeps.md", "plugins.md", "study.md", "tasks.md"])
def test_bare_commands_come_after_the_activation_note(page):
    """`ioda-bench` and friends are found only with the venv active (or as .venv/bin/...)."""
    text = (DOCS / page).read_text()
    bare = re.search(r"^(ioda-bench|ioda-report|ioda-play)\b", text, re.MULTILINE)
    if bare is None:
        return
    notes = [text.find(note) for note in ACTIVATE if note in text]
    assert notes and min(notes) < bare.start(), (
        f"docs/{page} runs `{bare.group(1)}` before saying how to activate .venv "
        "(link quickstart.md#activate-the-environment, or write .venv/bin/...)")


def test_install_says_how_to_install_ioda_into_a_separate_project():
    text = (DOCS / "install.md").read_text()
    for recipe in ("pip install path/to/ioda", "python -m build", "ioda-control @ git+",
                   "torch==2.13.0", "source .venv/bin/activate"):
        assert recipe in text, f"docs/install.md lacks {recipe!r}"
