"""The node's fast paths give the same numbers as the general code they replace.

Each fast path in the node's cycle must be exact (bit for bit), not approximately equal:
the shipped scenarios' traces are compared bit for bit against a baseline elsewhere;
these tests pin the pieces where a reader could doubt it.
"""

from __future__ import annotations

import math
import random

import pytest

from ftcnet.actuator import NodeConfig
from ftcnet.actuator.reconfig import LoopModel, Prediction, predict_loop, retune_cost


def _config() -> NodeConfig:
    return NodeConfig(
        model_k_mm_s_v=9.43, model_tau_s=4.0, eps_s=3.0, noise_ratio=20.0, period_s=0.01,
        u_max_v=12.0,
    )


def _predict_by_index(loop: LoopModel, refs: list[float], y0: float, pre: bool) -> Prediction:
    """predict_loop as first written: one indexed reference per step, abs() of u."""
    h, u_max, tr = 0.05, 12.0, 1.0
    a = math.exp(-h / loop.tau_s)
    one_a = 1.0 - a
    lag = loop.tau_s * one_a
    alpha = 1.0 - math.exp(-h / tr) if pre else 1.0
    inv_tr = 1.0 / tr if pre else 0.0
    x, v, rf = y0, 0.0, y0 if pre else float(refs[0])
    ys: list[float] = []
    e_sum = u_peak = 0.0
    for i in range(len(refs)):
        r = refs[i]
        if pre:
            u = loop.kp * (rf - x) + loop.kd * ((r - rf) * inv_tr - v)
            rf += alpha * (r - rf)
        else:
            u = loop.kp * (r - x) - loop.kd * v
        u_peak = max(u_peak, abs(u))
        u = min(max(u, -u_max), u_max)
        s = loop.k * u + loop.c_mm_s
        x += s * h + (v - s) * lag
        v = a * v + one_a * s
        ys.append(x)
        e_sum += abs(r - x)
    return Prediction(ys, e_sum * h, u_peak)


@pytest.mark.parametrize("pre", [True, False])
def test_predict_loop_is_the_indexed_loop(pre: bool) -> None:
    rnd = random.Random(3)
    refs = [300.0 + rnd.uniform(-50.0, 600.0) for _ in range(400)]
    loop = LoopModel(9.1, 3.7, 1.3, 0.04, 0.15)
    got = predict_loop(
        loop, r_mm=refs, y0_mm=310.0, v0_mm_s=0.0, rf0_mm=310.0, horizon_s=20.0,
        step_s=0.05, u_max_v=12.0, derivative="prefiltered" if pre else "measurement",
        ref_filter_s=1.0,
    )
    want = _predict_by_index(loop, refs, 310.0, pre)
    assert got.y_mm == want.y_mm  # exact
    assert (got.e_index_mm_s, got.u_peak_v) == (want.e_index_mm_s, want.u_peak_v)
    assert got.u_peak_v > 12.0  # the saturation and the peak were exercised


def test_retune_cost_rejects_predictions_of_different_lengths() -> None:
    loop = LoopModel(9.43, 4.0, 0.0, 0.0, 0.0)
    faulty = Prediction([300.0] * 3, 0.0, 0.0)
    with pytest.raises(ValueError, match="one length"):
        retune_cost(
            3.0, own=loop, faulty=faulty, design_k=9.43, design_tau_s=4.0, w1=1.0, w2=1.0,
            r_mm=[300.0] * 4, y0_mm=300.0, v0_mm_s=0.0, rf0_mm=300.0, horizon_s=5.0,
            step_s=0.05, u_max_v=12.0, derivative="prefiltered", ref_filter_s=1.0,
        )
