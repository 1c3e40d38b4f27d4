"""The faiss search: its index files."""

import pytest

import ioda


def test_a_faiss_file_with_a_bad_scale_is_refused_even_with_good_probes(tmp_path, random_states,
                                                                        tampered_npz):
    """Mutation: `scale_ > 0 and probes_.ndim == 2 ...` as `scale_ > 0 or probes_.ndim == 2
    ...` (good probes would let any centre or scale through)."""
    pytest.importorskip("faiss")
    from ioda.plugins.metrics.lp import L2
    from ioda.plugins.searches.faiss_search import Faiss

    metric = L2().fit(random_states())
    path = Faiss().fit(random_states(), metric).save(tmp_path / "faiss.npz")
    with pytest.raises(ioda.IODAError, match="inconsistent faiss index file"):
        Faiss.load(tampered_npz(path, scale=-1.0), metric)
