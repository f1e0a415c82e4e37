"""Bin + residual and size encodings: encode → decode is the identity."""
import math

import torch

from perspectivenet_core.model.coder import BinResidualCoder, decode_size, encode_size


def _one_hot_logits(bins, n):
    return torch.nn.functional.one_hot(bins, n).to(torch.float64) * 10


def test_bins_round_trip_inside_and_outside_range():
    coder = BinResidualCoder(0.0, 10.0, 10)
    x = torch.cat([torch.linspace(0.0, 9.999, 101, dtype=torch.float64),
                   torch.tensor([-0.7, 12.3], dtype=torch.float64)])
    b, r = coder.encode(x)
    assert b.min() >= 0 and b.max() <= 9
    inside = (x >= 0) & (x < 10)
    assert r[inside].abs().max() <= 0.5 + 1e-9
    residuals = torch.zeros(len(x), 10, dtype=torch.float64).scatter(1, b[:, None], r[:, None])
    torch.testing.assert_close(coder.decode_logits(_one_hot_logits(b, 10), residuals), x)
    torch.testing.assert_close(coder.decode(b, r), x)


def test_periodic_bins_wrap_angles():
    coder = BinResidualCoder(-math.pi, math.pi, 12, periodic=True)
    yaw = torch.linspace(-math.pi, math.pi - 1e-6, 50, dtype=torch.float64)
    b, r = coder.encode(yaw + 2 * math.pi)  # same angle one turn later
    torch.testing.assert_close(coder.decode(b, r), yaw)
    assert r.abs().max() <= 0.5 + 1e-9


def test_size_round_trip():
    mean = torch.tensor([[1.0, 0.8, 0.5], [2.0, 0.4, 1.5]], dtype=torch.float64)
    size = torch.tensor([[1.3, 0.7, 0.45], [0.5, 1.2, 3.0]], dtype=torch.float64)
    t = encode_size(size, mean)
    torch.testing.assert_close(decode_size(t, mean), size)
    torch.testing.assert_close(encode_size(mean, mean), torch.zeros_like(mean))
    assert torch.isfinite(encode_size(torch.zeros(2, 3), mean.float())).all()
