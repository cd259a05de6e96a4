"""The pi0.5 parts that need no language model: demo encoder, 3-D positions, state prompt."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from baselines.pi05.demo_encoder import (
    DemoEncoder,
    group_centres,
    pool_patches,
    position_embedding_3d,
    sincos_1d,
)
from baselines.pi05.state_prompt import discretise_state, state_prompt


def test_sincos_by_hand():
    e = sincos_1d(torch.tensor([2.0]), dim=4, base=100.0)[0]
    # w = 100^(-0/2), 100^(-1/2) = 1, 0.1
    assert torch.allclose(e, torch.tensor([math.sin(2), math.sin(0.2), math.cos(2), math.cos(0.2)]))


def test_3d_position_embedding_by_hand():
    assert group_centres(16, 4).tolist() == [1.5, 5.5, 9.5, 13.5]
    e = position_embedding_3d(torch.tensor([[0, 47]]), dim=768)
    assert e.shape == (1, 2, 16, 768)
    # Token 6 of a frame is pooled cell (y=1, x=2): centres 5.5 and 9.5 patches.
    y, x, t = e[0, 1, 6, :256], e[0, 1, 6, 256:512], e[0, 1, 6, 512:]
    i = 3
    assert y[i].item() == pytest.approx(math.sin(5.5 * 1000 ** (-i / 128)), abs=1e-6)
    assert x[128 + i].item() == pytest.approx(math.cos(9.5 * 1000 ** (-i / 128)), abs=1e-6)
    assert t[i].item() == pytest.approx(math.sin(47 * 10000 ** (-i / 128)), abs=1e-6)
    assert torch.equal(e[0, 0, :, :512], e[0, 1, :, :512])  # space does not depend on time
    assert torch.equal(e[0, 1, 0, 512:], e[0, 1, 15, 512:])  # time is the same over a frame
    assert torch.allclose(e[0, 0, 0, 512:], torch.cat([torch.zeros(128), torch.ones(128)]))  # frame 0


def test_pooling_and_the_encoder():
    f = torch.arange(16 * 16, dtype=torch.float32).reshape(1, 256, 1)  # patch (r, c) holds 16 r + c
    pooled = pool_patches(f)
    assert pooled.shape == (1, 16, 1) and pooled[0, 0, 0].item() == pytest.approx(16 * 1.5 + 1.5)
    enc = DemoEncoder()
    assert sum(p.numel() for p in enc.parameters()) == 768 * 768 + 768 + 2816 * 2048 + 2048 == 6_359_808
    small = DemoEncoder(feature_dim=8, pos_dim=12, width=6)
    z = small(torch.randn(2, 3, 16, 8), torch.tensor([[0, 5, 9], [1, 2, 3]]))
    assert z.shape == (2, 48, 6)


def test_discretised_state_prompt_by_hand():
    s = np.array([-1.0, -0.99, 0.0, 0.5, 1.0, 3.0, -7.0])
    # bin width 2/256: -0.99 is 0.01 above -1 -> bin 1; 0 -> 128; 0.5 -> 192; 1 and above -> 255.
    assert discretise_state(s).tolist() == [0, 1, 128, 192, 255, 255, 0]
    assert state_prompt("pick_cube\nnow", np.array([0.0, -1.0])) == "Task: pick cube now, State: 128 0;\nAction: "

