"""Gaussian radial basis function networks (11), (15), (16)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from panc_cli.config import Network
from panc_cli.engine.buffer import Buffer


def centres(network: Network, dimension: int) -> np.ndarray:
    """The (L, dimension) centres of a network over `dimension` inputs.

    `diagonal`: centre l has every component low + (high - low) l / (L - 1);
    `grid`: p = L ** (1/dimension) points per axis, first axis slowest.
    """
    low, high = network.range
    if network.layout == "diagonal":
        line = _spread(low, high, network.neurons)
        return np.repeat(line[:, None], dimension, axis=1)
    axis = _spread(low, high, network.points_per_axis(dimension))
    return np.array(list(itertools.product(axis, repeat=dimension)))


def _spread(low: float, high: float, count: int) -> np.ndarray:
    """`count` points low + (high - low) l / (count - 1); one point: the midpoint."""
    if count == 1:
        return np.array([(low + high) / 2])
    return low + (high - low) * np.arange(count) / (count - 1)


@dataclass(frozen=True)
class Layer:
    """The hidden layer of one network for every case of a batch.

    c: the n components of the centres, each one contiguous (B, L) block, or (1, L)
    broadcast over the batch when every case has the same network (a large batch then
    reads them from cache, not memory); scale: (B, L), -1 / (2 b^2) with b each case's
    width, written out along L because NumPy multiplies arrays of one shape several
    times faster than it broadcasts; xi, work: (B, L) scratch buffers that `features`
    overwrites; xi_row: xi as a (B, 1, L) view, for the outer products of the laws.
    """

    c: tuple[np.ndarray, ...]
    scale: np.ndarray
    xi: np.ndarray
    work: np.ndarray
    xi_row: np.ndarray

    @classmethod
    def of(cls, networks: list[Network], dimension: int, neurons: int) -> Layer:
        """The layer of one network per case, all of `neurons` neurons."""
        distinct = networks[:1] if all(n == networks[0] for n in networks) else networks
        c = np.zeros((len(distinct), neurons, dimension))
        for row, network in enumerate(distinct):
            c[row] = centres(network, dimension)
        width = np.array([network.width for network in networks], dtype=float)
        xi = np.zeros((len(networks), neurons))
        return cls(
            c=tuple(np.ascontiguousarray(c.transpose(2, 0, 1))),
            scale=np.repeat((-0.5 / (width * width))[:, None], neurons, axis=1),
            xi=xi,
            work=np.zeros((len(networks), neurons)),
            xi_row=xi[:, None, :],
        )

    def features(self, x: Buffer) -> np.ndarray:
        """xi_l(x) = exp(-||x - c_l||^2 / (2 b^2)) (11), (B, L), for the inputs in x (B, n).

        Returns the layer's own buffer: the next call overwrites it.
        """
        out, work, inputs, c = self.xi, self.work, x.tall, self.c
        np.subtract(inputs[0], c[0], out=out)
        np.multiply(out, out, out=out)
        for j in range(1, len(c)):
            np.subtract(inputs[j], c[j], out=work)
            np.multiply(work, work, out=work)
            np.add(out, work, out=out)
        np.multiply(out, self.scale, out=out)
        return np.exp(out, out=out)  # (11)


def output(W: np.ndarray, xi: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The network outputs W_k^T xi (12), one per subnet: W (B, 2, L), xi (B, L) -> (B, 2),
    into `out` if given."""
    return np.einsum("bkl,bl->bk", W, xi, out=out)  # (12)
