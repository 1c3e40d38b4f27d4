"""A distribution laid out on sys.path as pip would install it, for the entry-point tests."""


def install_distribution(site, monkeypatch, name: str, module: str, entry: str) -> None:
    """Lay out an installed distribution ``ioda-<name>`` (as pip would) in ``site``, on sys.path.

    ``module`` is the source of its module ``ioda_<name>``, which the ``ioda`` entry point
    ``entry`` names; the plugin manager is reset so the next lookup loads it.
    """
    from ioda.core import plugins

    (site / f"ioda_{name}.py").write_text(module)
    info = site / f"ioda_{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: ioda-{name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[ioda]\n{entry} = ioda_{name}\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(plugins, "_pm", None)
