"""A study's keyed draws: the generator of each parameter's draw in each world.

Keyed, not sequential: a draw depends only on the study's seed, its world and the
parameter's key path (docs/studies.md), so that it is the same whatever runs it.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from panc_cli.study.spec import Study


def point_indices(study: Study, point: int) -> tuple[int, ...]:
    """The index of a point's value in each swept list, first path first."""
    indices = []
    for values in reversed(study.sweep.values()):
        point, index = divmod(point, len(values))
        indices.append(index)
    return tuple(reversed(indices))


def world_rng(seed: int, indices: tuple[int, ...], sample: int, path: str) -> np.random.Generator:
    """The generator of one parameter's draw in one world: keyed by the study's seed, the
    point's index in each swept list, the sample and the parameter's key path, so that
    more samples, values added at the end of a swept list, or another parameter drawn,
    leave every other draw as it was, whatever runs it and in what order."""
    key = (*indices, sample, zlib.crc32(path.encode()))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


# The key path of the noise seed: a study draws each world's, never takes the file's.
SEED_PATH = "sensors.seed"


def world_seed(seed: int, indices: tuple[int, ...], sample: int) -> int:
    """The noise seed (sensors.seed, 0 <= seed < 2^64) of the world of sample `sample` at
    the sweep point of `indices`: keyed as a draw of its path is, so that more samples
    keep every other world's noise."""
    rng = world_rng(seed, indices, sample, SEED_PATH)
    return int(rng.integers(2**64, dtype=np.uint64))


def world_draws(
    study: Study, indices: tuple[int, ...], sample: int, sizes: dict[str, Any]
) -> dict[str, Any]:
    """Each drawn parameter's value in the world of sample `sample` at the sweep point of
    `indices` (`point_indices`), by key path in the order of `study.vary`: a float, a
    list of `sizes[path]` floats (None: a scalar), or a choice."""
    return {
        path: draw.draw(world_rng(study.seed, indices, sample, path), sizes.get(path))
        for path, draw in study.vary.items()
    }
