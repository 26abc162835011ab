"""Gaussian radial basis function networks (11), (15), (16)."""

from __future__ import annotations

import itertools

import numpy as np

from panc_cli.config import Network


def centres(network: Network, dimension: int) -> np.ndarray:
    """The (L, dimension) centres of a network over `dimension` inputs.

    `diagonal`: centre l has every component low + (high - low) l / (L - 1);
    `grid`: p = L ** (1/dimension) points per axis, first axis slowest.
    """
    low, high = network.range
    if network.layout == "diagonal":
        line = _spread(low, high, network.neurons)
        return np.repeat(line[:, None], dimension, axis=1)
    axis = _spread(low, high, round(network.neurons ** (1 / dimension)))
    return np.array(list(itertools.product(axis, repeat=dimension)))


def _spread(low: float, high: float, count: int) -> np.ndarray:
    """`count` points low + (high - low) l / (count - 1); one point: the midpoint."""
    if count == 1:
        return np.array([(low + high) / 2])
    return low + (high - low) * np.arange(count) / (count - 1)


def features(x: np.ndarray, c: np.ndarray, width: np.ndarray) -> np.ndarray:
    """xi_l(x) = exp(-||x - c_l||^2 / (2 b^2)) (11).

    x: (B, n) inputs; c: (B, L, n) centres; width: (B,) b. Returns (B, L).
    """
    diff = x[:, None, :] - c
    distance2 = np.sum(diff * diff, axis=-1)
    return np.exp(-distance2 / (2.0 * width * width)[:, None])  # (11)


def output(W: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """The network outputs W_k^T xi (12), one per subnet: W (B, 2, L), xi (B, L) -> (B, 2)."""
    return np.sum(W * xi[:, None, :], axis=-1)  # (12)
