"""Arrays that live through the time loop, with views of their columns made once."""

from __future__ import annotations

import numpy as np


class Buffer:
    """A (rows, width) array and views of its columns, made once per batch.

    At the paper's batch sizes a NumPy view costs about as much as the arithmetic on it
    (0.2 us against 0.3 us for a ufunc on twelve rows), and a step reads some sixty
    columns. array: (rows, width); columns: `width` (rows,) views of it; tall: the same
    columns as (rows, 1) views, to broadcast against (rows, L).
    """

    __slots__ = ("array", "columns", "tall")

    def __init__(self, array: np.ndarray) -> None:
        self.array = array
        self.columns = tuple(array.T)
        self.tall = tuple(array.T[:, :, None])

    @classmethod
    def zeros(cls, rows: int, width: int) -> Buffer:
        """A buffer of zeros, (rows, width)."""
        return cls(np.zeros((rows, width)))
