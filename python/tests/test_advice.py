"""The advice on h/Δx (docs/stability.md, "Recommended h/Δx"): an Approximator built below it
warns once with a KsphAdviceWarning that gives the advised h; at the advice it is silent."""

import warnings

import numpy as np
import pytest

import ksph


def _jittered(n: int) -> tuple[np.ndarray, float]:
    rng = np.random.default_rng(1)
    dx = 1.0 / n
    g = (np.arange(n) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    return x + 0.35 * dx * (rng.random(x.shape) - 0.5), dx


def test_below_the_advice_warns_once_with_the_advised_h():
    x, dx = _jittered(30)
    with pytest.warns(ksph.KsphAdviceWarning) as record:
        ksph.Approximator(x, np.full(len(x), dx * dx), kernel="wendland-c4", order=3, h=dx)
    assert len(record) == 1
    text = str(record[0].message)
    assert "advised 2 " in text and "advised h ≥" in text, text
    # The advised h is 2 Δx, within the spacing estimate's 10 %.
    advised_h = float(text.split("advised h ≥ ")[1].split(";")[0])
    assert 1.8 * dx <= advised_h <= 2.2 * dx, text


def test_at_the_advice_is_silent():
    x, dx = _jittered(30)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ksph.KsphAdviceWarning)
        ksph.Approximator(x, np.full(len(x), dx * dx), kernel="wendland-c4", order=3, h=2.0 * dx)
        ksph.Approximator(x, kernel="wendland-c4", order=3, neighbors=60)
