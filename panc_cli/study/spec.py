"""A study's spec (docs/studies.md): sweep points x Monte Carlo samples, and the draws.

`Study` is the experiment file's `study:` section; each drawn parameter is a `Draw`, one of
the distributions below or a `choice`, drawn in each world by panc_cli.study.draws' keyed
generator.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, Strict, field_validator, model_validator

from panc_cli.signals import SIGNALS
from panc_cli.strict import Count, Real, Strict_

Reals = Real | list[Real]  # a scalar, or one value per component of the parameter
SignalName = Literal[tuple(signal.name for signal in SIGNALS)]
# What a study keeps of each case when its `store` is not given: enough for the path, the
# errors, the effort and the estimates; the metrics are computed from every signal first.
STUDY_STORE = ("q", "q_r", "e", "e_c", "tau", "H_hat")


def _components(value: float | list[float], size: int | None) -> np.ndarray:
    """A distribution's parameter as the parameter's shape: a scalar stays one, a list
    must have one value per component, and a scalar is repeated over them."""
    if isinstance(value, list):
        return np.array(value, dtype=float)
    return np.full(size, float(value)) if size is not None else np.array(float(value))


def _sizes(**values: float | list[float]) -> int | None:
    """The components that a distribution's parameters give (None: scalars only);
    refuses lists of different lengths."""
    lengths = {len(v) for v in values.values() if isinstance(v, list)}
    if len(lengths) > 1:
        given = ", ".join(f"{k} {len(v)}" for k, v in values.items() if isinstance(v, list))
        raise ValueError(f"the lists have different lengths ({given}); give each the same")
    return lengths.pop() if lengths else None


class Uniform(Strict_):
    """Uniform on [low, high], component by component."""

    low: Reals
    high: Reals

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        size = _sizes(low=self.low, high=self.high)
        if np.any(_components(self.low, size) > _components(self.high, size)):
            raise ValueError("low is above high; give low <= high")
        return self

    def draw(self, rng: np.random.Generator, size: int | None) -> np.ndarray:
        low, high = _components(self.low, size), _components(self.high, size)
        return rng.uniform(low, high, size)


def _check_mass(mean: np.ndarray, std: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
    """Refuse a truncated normal whose bounds hold no probability that a float64 can hold
    (an interval more than about 38.5 std beyond the mean): nothing could be drawn there.
    The probability is computed in the tail where [low, high] lies (erfc), so that a far
    but representable tail is kept."""
    arrays = np.broadcast_arrays(mean, std, low, high)
    for index in np.ndindex(arrays[0].shape):
        m, s, lo, hi = (float(array[index]) for array in arrays)
        if s == 0 or lo <= m <= hi:
            continue  # the mean itself, or an interval around it: mass to draw from
        near, far = sorted((abs(lo - m) / s, abs(hi - m) / s))  # inf past float64's range
        if 0.5 * (math.erfc(near / math.sqrt(2)) - math.erfc(far / math.sqrt(2))) > 0:
            continue
        component = f" (component {index[0] + 1})" if index else ""
        raise ValueError(
            f"truncated: [low, high] lies {near:.3g} standard deviations from the mean"
            f"{component}: the normal has no probability there that a float64 can hold; "
            "widen the bounds, bring the mean nearer or raise std"
        )


class Normal(Strict_):
    """Normal of `mean` and standard deviation `std`; `truncated: [low, high]` keeps it
    within the bounds (the normal conditioned on them, not clipped)."""

    mean: Reals
    std: Reals
    truncated: tuple[Reals, Reals] | None = None

    @model_validator(mode="after")
    def _valid(self) -> Normal:
        bounds = self.truncated or (None, None)
        given = {"mean": self.mean, "std": self.std, "low": bounds[0], "high": bounds[1]}
        size = _sizes(**{k: v for k, v in given.items() if v is not None})
        if np.any(_components(self.std, size) < 0):
            raise ValueError("std is negative; give std >= 0")
        if self.truncated is not None:
            low, high = (_components(bound, size) for bound in self.truncated)
            if np.any(low >= high):
                raise ValueError("truncated: [low, high] needs low < high")
            mean, std = _components(self.mean, size), _components(self.std, size)
            if np.any((std == 0) & ((mean < low) | (mean > high))):
                raise ValueError("with std 0 the mean must lie within truncated: [low, high]")
            _check_mass(mean, std, low, high)
        return self

    def draw(self, rng: np.random.Generator, size: int | None) -> np.ndarray:
        mean, std = _components(self.mean, size), _components(self.std, size)
        if self.truncated is None:
            return rng.normal(mean, std, size)
        from scipy.stats import truncnorm  # imported here: only truncated draws need it

        low, high = (_components(bound, size) for bound in self.truncated)
        spread = np.where(std > 0, std, 1.0)  # std 0: the mean itself, drawn as such below
        drawn = truncnorm.rvs(
            (low - mean) / spread, (high - mean) / spread, mean, spread, size, random_state=rng
        )
        return np.where(std > 0, drawn, mean)


class LogNormal(Strict_):
    """exp(y), y normal of mean `mean` and standard deviation `sigma` (numpy's lognormal):
    positive, with median exp(mean)."""

    mean: Reals
    sigma: Reals

    @model_validator(mode="after")
    def _valid(self) -> LogNormal:
        size = _sizes(mean=self.mean, sigma=self.sigma)
        if np.any(_components(self.sigma, size) < 0):
            raise ValueError("sigma is negative; give sigma >= 0")
        return self

    def draw(self, rng: np.random.Generator, size: int | None) -> np.ndarray:
        return rng.lognormal(_components(self.mean, size), _components(self.sigma, size), size)


class Draw(Strict_):
    """How one parameter is drawn in each world: exactly one of the distributions, or
    `choice`, a list of whole values of the parameter, one taken with equal chances."""

    uniform: Uniform | None = None
    normal: Normal | None = None
    lognormal: LogNormal | None = None
    choice: Annotated[list[Any], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one(self) -> Draw:
        given = [name for name in type(self).model_fields if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(
                f"give exactly one of uniform, normal, lognormal or choice (got "
                f"{', '.join(given) or 'none'})"
            )
        return self

    @property
    def numeric(self) -> bool:
        return self.choice is None

    def size(self) -> int | None:
        """The components the distribution's parameters give, None for scalars only."""
        law = self.uniform or self.normal or self.lognormal
        if law is None:
            return None
        given = [value for _, value in law if value is not None]
        if isinstance(law, Normal) and law.truncated is not None:
            given = [*given[:-1], *law.truncated]
        return _sizes(**{str(i): value for i, value in enumerate(given)})

    def draw(self, rng: np.random.Generator, size: int | None) -> Any:
        """One value: a float (size None), a list of `size` floats, or a choice."""
        if self.choice is not None:
            return self.choice[int(rng.integers(len(self.choice)))]
        law = self.uniform or self.normal or self.lognormal
        assert law is not None  # _one made sure
        value = law.draw(rng, size)
        return float(value) if size is None else [float(x) for x in value]


class Study(Strict_):
    """Sweep points x samples: every case of the file runs in every world (docs/studies.md)."""

    sweep: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        {}, description="key path -> values: a full factorial over the paths, first slowest"
    )
    samples: Count = Field(1, description="Monte Carlo worlds per sweep point")
    seed: Annotated[int, Strict(), Field(ge=0)] = Field(0, description="of every draw")
    vary: dict[str, Draw] = Field({}, description="key path -> how it is drawn in each world")
    store: list[SignalName] | None = Field(
        None, description=f"the signals kept per case (default {', '.join(STUDY_STORE)})"
    )

    @field_validator("store")
    @classmethod
    def _once(cls, value: list[str] | None) -> list[str] | None:
        if value is not None and len(set(value)) != len(value):
            raise ValueError("list each signal once")
        return value

    @property
    def points(self) -> int:
        return math.prod(len(values) for values in self.sweep.values())
