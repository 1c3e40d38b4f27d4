"""tools/check_overflow.py: which tables and code blocks of a built site are wider than the page."""

import importlib.util
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("check_overflow", ROOT / "tools" / "check_overflow.py")
check_overflow = importlib.util.module_from_spec(spec)
sys.modules["check_overflow"] = check_overflow
spec.loader.exec_module(check_overflow)

needs_chromium = pytest.mark.skipif(
    not any(shutil.which(name) for name in check_overflow.CHROMIUM_NAMES),
    reason="no Chromium on PATH (apt-get install chromium)")

PAGE = "<!doctype html><html><head><meta charset='utf-8'></head><body style='margin:0'>{}</body></html>"
WIDE = PAGE.format(
    "<h2>Narrow column</h2>"
    "<div style='width:300px'>"
    "<table style='width:500px'><tr><th>a</th><th>b</th></tr></table>"            # 200 px out
    "<table style='width:250px'><tr><td>fits</td></tr></table>"
    "<table style='display:none; width:2000px'><tr><td>hidden</td></tr></table>"  # not rendered
    "<pre style='margin:0; overflow:auto'><code style='display:block; overflow:auto'>"
    "<span style='display:inline-block; width:450px'>x</span></code></pre>"        # scrolls 150 px
    "<details><summary>more</summary><pre style='margin:0; width:340px'>y</pre></details>"  # 40 px
    "</div>"
    "<h2>Full width</h2>"
    "<div><p>Per setting</p>"
    "<table style='width:900px; border-spacing:0'><tr><td>wide at 800</td></tr></table></div>")
FITS = PAGE.format("<div style='width:300px'><table><tr><td>short</td></tr></table><pre>short</pre></div>")


def make_site(root: Path) -> Path:
    (root / "wide").mkdir(parents=True)
    (root / "index.html").write_text(FITS)
    (root / "wide" / "index.html").write_text(WIDE)
    (root / "notes.html").write_text(FITS)
    return root


def test_site_pages_are_url_paths_with_index_html_dropped(tmp_path):
    assert check_overflow.site_pages(make_site(tmp_path)) == ["", "notes.html", "wide/"]


def test_a_folder_without_a_built_site_is_refused_with_what_to_do(tmp_path):
    with pytest.raises(FileNotFoundError, match="holds no index.html: build the site first"):
        check_overflow.check_site(tmp_path)


def test_an_unknown_page_is_refused_naming_the_pages_there_are(tmp_path):
    listed = r"no such page\(s\) in .*\['nope/'\]; the site has \['', 'notes.html', 'wide/'\]"
    with pytest.raises(ValueError, match=listed):
        check_overflow.check_site(make_site(tmp_path), pages=["nope/"])


def test_a_viewport_narrower_than_200_px_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        check_overflow.main([str(make_site(tmp_path)), "--width", "100"])
    assert "--width must be at least 200 px, got (100,)" in capsys.readouterr().err


def test_an_overflow_reads_page_width_element_and_px():
    overflow = check_overflow.Overflow("leaderboard/", 800, 'table 3 under "Walks" (columns: a | b)', 42)
    assert str(overflow) == 'leaderboard/ @ 800 px: table 3 under "Walks" (columns: a | b) overflows by 42 px'


@pytest.mark.slow  # starts Chromium twice: about 5 s
@needs_chromium
def test_chromium_finds_each_overflowing_element_by_its_px_at_each_width(tmp_path, capsys):
    site = make_site(tmp_path)
    assert check_overflow.main([str(site), "--width", "1280", "--width", "800"]) == 1
    found = {(o.page, o.width, o.element.split(" under ")[0], o.px)
             for o in check_overflow.check_site(site, widths=(1280, 800))}
    in_column = {("table 1", 200), ("pre 1", 150), ("pre 2", 40)}
    at_800_only = {("wide/", 800, "table 4", 100)}
    assert found == {("wide/", width, *hit) for width in (1280, 800) for hit in in_column} | at_800_only
    out = capsys.readouterr().out
    assert 'wide/ @ 1280 px: table 1 under "Narrow column" (columns: a | b) overflows by 200 px' in out
    assert 'wide/ @ 800 px: table 4 under "Full width" after "Per setting" (columns: wide at 800) ' \
           "overflows by 100 px" in out
    assert "7 table(s) or code block(s) wider than the page (3 pages at 1280, 800 px)" in out
