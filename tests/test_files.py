"""ioda.core.files: files are written whole or not at all."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from ioda.core.files import save_figure  # noqa: E402


def test_a_figure_is_saved_as_png_and_closed(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "sub" / "line.png", dpi=50)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig.number not in plt.get_fignums()
    assert [p.name for p in path.parent.iterdir()] == ["line.png"]  # no temporary file left


def test_a_figure_that_fails_to_save_leaves_the_old_file_and_no_temporary_one(tmp_path):
    path = tmp_path / "old.png"
    path.write_bytes(b"old")
    fig = plt.figure()
    fig.savefig = lambda *a, **k: (_ for _ in ()).throw(RuntimeError("disk full"))
    with pytest.raises(RuntimeError, match="disk full"):
        save_figure(fig, path)
    assert path.read_bytes() == b"old" and list(tmp_path.iterdir()) == [path]
    assert fig.number not in plt.get_fignums()
