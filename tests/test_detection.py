"""Detection against oracle labels: AUROC, TPR and FPR equal hand-computed values."""

import math

import numpy as np
import pytest

import ioda
from ioda.core.detection import auroc, detection_metrics, run_detection


def test_auroc_counts_pairs_and_ties_half():
    # positives 0.35 and 0.8 against negatives 0.1 and 0.4: 3 of 4 pairs ordered right
    assert auroc([0.1, 0.4, 0.35, 0.8], [False, False, True, True]) == 0.75
    # a tie between a positive and a negative counts one half: (1 + 0.5) / 2
    assert auroc([0.0, 0.5, 0.5], [False, False, True]) == pytest.approx(0.75)
    assert auroc([1.0, 2.0], [True, False]) == 0.0


def test_auroc_of_a_constant_score_is_one_half():
    labels = np.array([True, False, False, True, False])
    assert auroc(np.zeros(5), labels) == 0.5


def test_auroc_is_nan_without_both_classes_or_without_scores():
    assert math.isnan(auroc([0.1, 0.2], [True, True]))
    assert math.isnan(auroc([np.nan, 0.2], [True, False]))
    with pytest.raises(ioda.IODAError, match="bool"):
        auroc([0.1, 0.2], [1, 0])


def test_rates_at_the_threshold():
    labels = np.array([True, True, True, False, False, False, False])
    flags = np.array([True, False, False, True, False, False, False])
    m = detection_metrics(np.arange(7.0), flags, labels)
    assert m["tpr"] == pytest.approx(1 / 3) and m["fpr"] == pytest.approx(1 / 4)
    assert m["positive"] == pytest.approx(3 / 7) and m["auroc"] == 0.0


def test_run_detection_pools_the_steps_of_every_episode():
    rows = [{"detector_score": np.array([0.9, 0.1]), "ood": np.array([True, False]),
             "oracle_out": np.array([True, False])},
            {"detector_score": np.array([0.2, 0.8, 0.3]), "ood": np.array([False, True, False]),
             "oracle_out": np.array([False, True, True])}]
    out = run_detection(rows)
    # pooled: positives 0.9, 0.8, 0.3 vs negatives 0.1, 0.2: 6 of 6 pairs right
    assert out["auroc_out"] == 1.0
    assert out["tpr_out"] == pytest.approx(2 / 3) and out["fpr_out"] == 0.0
    assert out["flagged_fraction"] == pytest.approx(2 / 5)
    assert run_detection([{"detector_score": np.zeros(2), "ood": np.zeros(2, bool)}]) == {}


def test_a_label_of_the_wrong_length_is_refused():
    rows = [{"detector_score": np.zeros(2), "ood": np.zeros(2, bool),
             "oracle_out": np.zeros(3, bool)}]
    with pytest.raises(ioda.IODAError, match="one label per step"):
        run_detection(rows)
