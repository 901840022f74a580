"""undulate.chaos: the fields of `undulate chaos --json`, and the verdict on a map and on noise."""

from __future__ import annotations

import numpy as np
import pytest

import undulate

FIELDS = [
    "lyapunov_max",
    "lyapunov_spectrum",
    "kaplan_yorke_dimension",
    "correlation_dimension",
    "surrogates",
    "zero_one",
    "recurrence",
    "verdict",
    "reason",
]


def henon(n: int) -> np.ndarray:
    a, b = 0.1, 0.1
    out = []
    for i in range(n + 100):
        a, b = 1.0 - 1.4 * a * a + b, 0.3 * a
        if i >= 100:
            out.append(a)
    return np.array(out)


def test_the_henon_map_is_chaotic_with_its_known_markers():
    r = undulate.chaos(henon(5000), 1.0)
    for f in FIELDS:
        assert f in r, f
    assert set(r["surrogates"]) >= {"statistic", "p_value", "count"}
    assert "K" in r["zero_one"]
    assert set(r["recurrence"]) >= {"rate", "determinism", "laminarity"}
    assert r["verdict"] == "chaotic", r["reason"]
    assert abs(r["lyapunov_max"] / 0.419 - 1) < 0.1
    assert abs(r["lyapunov_spectrum"][0] - 0.419) < 0.05
    assert abs(r["correlation_dimension"] - 1.21) < 0.1
    assert r["surrogates"]["p_value"] <= 0.05


def test_white_noise_is_noise_and_bad_input_is_an_error():
    rng = np.random.default_rng(1)
    r = undulate.chaos(rng.standard_normal(4000), 1.0, surrogates=19)
    assert r["verdict"] == "noise", r["reason"]
    with pytest.raises(ValueError, match="dt"):
        undulate.chaos([1.0, 2.0, 3.0], -1.0)
    with pytest.raises(ValueError, match="constant"):
        undulate.chaos([0.5] * 200, 1.0)
