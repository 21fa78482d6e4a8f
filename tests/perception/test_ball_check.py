"""The learned check: plain arrays, loaded with numpy, reproduced by its training script."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from ballbot.perception.ball_check import (
    FEATURES,
    N_TERMS,
    BallCheck,
    BoostedTrees,
    expanded,
    load_check,
    shipped_check,
)

ROOT = Path(__file__).resolve().parents[2]
PHOTOS = ROOT.parent / "shared" / "data" / "real_court_photos"


def check(threshold=0.5):
    n = len(FEATURES)
    return BallCheck(
        mean=np.zeros(n),
        scale=np.ones(n),
        weights=np.eye(N_TERMS)[3],
        bias=-1.0,
        threshold=threshold,
    )


def test_the_probability_is_the_logistic_of_the_standardized_features():
    features = np.zeros((2, len(FEATURES)))
    features[1, 3] = 3.0  # the contrast feature
    assert check().probability(features) == pytest.approx([1 / (1 + np.e), 1 / (1 + np.exp(-2.0))])


def stump(bias=0.1):
    """One tree of depth 1 on the contrast feature: -1 at or below 0.5, +2 above."""
    return BoostedTrees(
        feature=np.array([[3]]), split=np.array([[0.5]]), leaf=np.array([[-1.0, 2.0]]), bias=bias
    )


def test_the_trees_add_one_leaf_each_to_their_bias():
    features = np.zeros((3, len(FEATURES)))
    features[1, 3], features[2, 3] = 0.5, 0.6
    assert stump().margin(features) == pytest.approx([-0.9, -0.9, 2.1])
    two = BoostedTrees(
        feature=np.array([[3, 0, 1], [0, 0, 0]]),
        split=np.array([[0.0, 0.0, 0.0], [np.inf, np.inf, np.inf]]),
        leaf=np.array([[1.0, 2.0, 3.0, 4.0], [10.0, 0.0, 0.0, 0.0]]),
        bias=0.0,
    )
    features[:, 1] = [0.0, 1.0, 1.0]  # the right child splits on feature 1
    assert two.margin(features) == pytest.approx([11.0, 14.0, 14.0])


def test_with_trees_the_probability_is_the_mean_of_the_two():
    features = np.zeros((1, len(FEATURES)))
    both = BallCheck(**{**_fields(check()), "trees": stump(bias=1.0)})
    expected = 0.5 * (1 / (1 + np.e) + 1 / (1 + np.exp(-0.0)))
    assert both.probability(features) == pytest.approx([expected])


def _fields(c):
    return {k: getattr(c, k) for k in ("mean", "scale", "weights", "bias", "threshold")}


def test_the_expanded_terms_are_the_features_and_their_pairwise_products():
    z = np.array([[1.0, 2.0, 3.0]])
    assert expanded(z).tolist() == [[1.0, 2.0, 3.0, 1.0, 2.0, 3.0, 4.0, 6.0, 9.0]]
    assert expanded(np.zeros((1, len(FEATURES)))).shape[1] == N_TERMS


def test_a_check_saves_and_loads_as_the_same_arrays(tmp_path):
    check(0.3).save(tmp_path / "c.npz")
    loaded = load_check(tmp_path / "c.npz")
    assert np.array_equal(loaded.weights, check().weights) and loaded.threshold == 0.3


def test_a_check_with_trees_saves_and_loads_them(tmp_path):
    BallCheck(**{**_fields(check()), "trees": stump()}).save(tmp_path / "c.npz")
    loaded = load_check(tmp_path / "c.npz").trees
    assert loaded is not None and np.array_equal(loaded.leaf, stump().leaf)
    assert loaded.feature.tolist() == [[3]] and loaded.bias == 0.1


def test_a_file_for_other_features_is_refused(tmp_path):
    path = tmp_path / "c.npz"
    np.savez(
        path,
        mean=np.zeros(2),
        scale=np.ones(2),
        weights=np.zeros(2),
        bias=0.0,
        threshold=0.5,
        features=np.array(["a", "b"]),
    )
    with pytest.raises(ValueError, match="features"):
        load_check(path)


def test_a_bad_shape_is_refused():
    with pytest.raises(ValueError, match="arrays"):
        BallCheck(mean=np.zeros(2), scale=np.ones(2), weights=np.zeros(2), bias=0.0, threshold=0.5)


@pytest.mark.skipif(not PHOTOS.is_dir(), reason="real court photos not present")
def test_the_training_script_reproduces_the_shipped_check(monkeypatch):
    pytest.importorskip("mujoco")
    spec = importlib.util.spec_from_file_location(
        "train_ball_check", ROOT / "scripts" / "train_ball_check.py"
    )
    script = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, script)  # its dataclass looks itself up there
    spec.loader.exec_module(script)
    trained, _ = script.train()
    shipped = shipped_check()
    assert trained.threshold == shipped.threshold
    for name in ("mean", "scale", "weights"):
        np.testing.assert_allclose(getattr(trained, name), getattr(shipped, name), rtol=1e-9)
    assert trained.bias == pytest.approx(shipped.bias, rel=1e-9)
    assert trained.trees is not None and shipped.trees is not None
    assert np.array_equal(trained.trees.feature, shipped.trees.feature)
    for name in ("split", "leaf"):
        np.testing.assert_allclose(
            getattr(trained.trees, name), getattr(shipped.trees, name), rtol=1e-9
        )
    assert trained.trees.bias == pytest.approx(shipped.trees.bias, rel=1e-9, abs=1e-12)
