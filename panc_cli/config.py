"""The experiment file: pydantic models, YAML loading with positions, grid expansion.

Every parameter of the model (docs/model.md) has a field here, at its paper value by
default, with its unit in the field's description. An experiment file names the
parameters shared by every case at the top level, a `grid` of scenario x KNC x torque
controller, per-case `overrides`, extra named `cases`, and an optional `study`: sweep
points x Monte Carlo samples ("worlds"), every case run in every world (docs/studies.md).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import shlex
import types
import unicodedata
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, NamedTuple, Union, get_args, get_origin

import numpy as np
import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from panc_cli.keypaths import flat
from panc_cli.laws import LAW, LAWS
from panc_cli.metrics import TAIL_WINDOW
from panc_cli.signals import SIGNALS
from panc_cli.vocabulary import (
    KNC_VARIANTS,
    PAPER_ID,
    PAPER_TORQUES,
    SCENARIOS,
    KncVariant,
    Scenario,
    Torque,
    did_you_mean,
    paper_id,
    plural,
)
from panc_cli.world import world_case_id, world_id

Real = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Positive = Annotated[float, Strict(), Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]
PositivePair = tuple[Positive, Positive]
RealPair = tuple[Real, Real]
NonNegativePair = tuple[NonNegative, NonNegative]
RealTriple = tuple[Real, Real, Real]
Count = Annotated[int, Strict(), Field(ge=1)]

CASE_ID = re.compile(r"[a-z0-9_-]+")  # a whole case id (fullmatch)

# The limits of one run (docs/cli.md, "Limits"), checked from the definition before
# anything is expanded or allocated: each is far above what the paper needs, and at each
# the run still fits this 24 GiB machine.
MAX_CASES = 1_000_000  # runs of a study (points x samples x cases): ~3.5 GB expanded
MAX_STEPS = 1_000_000_000  # steps of a case, duration / dt: 8,000 x the paper's
MAX_NEURONS = 10_000  # a network's neurons: 400 x the paper's; ~1 MB of state a robot
MAX_ROWS = 10_000_000  # recorded rows of a case, held in memory while it runs
# A recorded row: the time, then every component of every signal, 8 bytes each.
ROW_BYTES = 8 * (1 + sum(len(signal.components) for signal in SIGNALS))


def _one_line(text: str, allowed: str = "") -> str:
    """`text`, refused if it has a control character (NUL, a newline, an escape...) other
    than those `allowed`: it is stored in the results and shown in terminals and reports."""
    for at, char in enumerate(text, 1):
        if unicodedata.category(char) == "Cc" and char not in allowed:
            raise ValueError(
                f"has a control character (U+{ord(char):04X}) at character {at}; remove it"
            )
    return text


# A label: one line of plain text. A description may also have newlines and tabs.
Label = Annotated[str, AfterValidator(_one_line)]
Description = Annotated[str, AfterValidator(lambda text: _one_line(text, "\n\t"))]


class Strict_(BaseModel):
    """Base of every model: unknown keys refused, values frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Simulation(Strict_):
    dt: Positive = Field(0.001, description="Euler step, s")
    duration: Positive = Field(40 * math.pi, description="simulated time T, s")
    record_every: Count = Field(10, description="record the signals every N steps")
    integrator: Literal["euler"] = Field("euler", description="explicit Euler (paper)")
    divergence_bound: Positive = Field(1e3, description="a case diverges when |v_k| exceeds this")

    @property
    def steps(self) -> int:
        """n = round(T / dt): a run records steps 0 ... n."""
        return round(self.duration / self.dt)

    @property
    def rows(self) -> int:
        """The recorded samples: every `record_every`-th step, and always the last, n."""
        return self.steps // self.record_every + 1 + (self.steps % self.record_every != 0)

    @field_validator("record_every")
    @classmethod
    def _record_bounded(cls, value: int) -> int:
        if value > MAX_STEPS:
            raise ValueError(
                f"more than panc's limit of {MAX_STEPS:,} steps a case; record every "
                f"{MAX_STEPS:,} steps at most"
            )
        return value

    @model_validator(mode="after")
    def _dt_fits(self) -> Simulation:
        if self.dt > self.duration:
            raise ValueError(
                f"dt ({self.dt} s) is longer than duration ({self.duration} s); "
                "make dt smaller than the duration"
            )
        steps = self.duration / self.dt  # inf past float64's range: refused as well
        if not steps <= MAX_STEPS:
            raise ValueError(
                f"duration / dt is {steps:.3g} steps, more than panc's limit of "
                f"{MAX_STEPS:,} a case; make dt larger or duration shorter"
            )
        if self.rows > MAX_ROWS:
            raise ValueError(
                f"a case records {self.rows:,} rows ({self.rows * ROW_BYTES / 1e9:.3g} GB "
                f"held in memory while it runs), more than panc's limit of {MAX_ROWS:,}; "
                f"make record_every at least {-(-self.steps // (MAX_ROWS - 2)):,}"
            )
        return self


class Reference(Strict_):
    """What every trajectory shares: how theta_r is obtained (docs/model.md, readings)."""

    theta_r: Literal["formula", "integrated"] = Field(
        "formula",
        description="formula: atan2(y_r', x_r') at every t (21); integrated: theta_r(0) = "
        "theta_r0, then d theta_r / dt = omega_ar",
    )
    theta_r0: Real = Field(
        math.pi / 6, description="theta_r(0) when theta_r is integrated, rad (as printed)"
    )


class FigureEight(Reference):
    """x_r = a_x sin(w_x t), y_r = a_y sin(w_y t) (section 4)."""

    kind: Literal["figure_eight"] = "figure_eight"
    amplitude: PositivePair = Field((1.0, 1.0), description="a_x, a_y, m")
    frequency: PositivePair = Field((0.1, 0.05), description="w_x, w_y, rad/s")


class Circle(Reference):
    """x_r = c_x + R sin(w t), y_r = c_y - R cos(w t): counter-clockwise from (c_x, c_y - R)."""

    kind: Literal["circle"]
    radius: Positive = Field(1.0, description="R, m")
    angular_rate: Positive = Field(0.1, description="w, rad/s")
    center: RealPair = Field((0.0, 0.0), description="c_x, c_y, m")


class Line(Reference):
    """x_r = x_0 + v_x t, y_r = y_0 + v_y t."""

    kind: Literal["line"]
    start: RealPair = Field((0.0, 0.0), description="x_0, y_0, m")
    velocity: RealPair = Field((0.1, 0.05), description="v_x, v_y, m/s")

    @field_validator("velocity")
    @classmethod
    def _moving(cls, value: tuple[float, float]) -> tuple[float, float]:
        if value[0] == 0 and value[1] == 0:
            raise ValueError("the line needs a non-zero velocity (theta_r is undefined)")
        return value


Trajectory = Annotated[FigureEight | Circle | Line, Field(discriminator="kind")]


class RelativeStart(Strict_):
    """q(0) = q_r(0) + [dx, dy, dtheta]: the start as an offset from the pose of the case's
    own reference at t = 0, (x_r(0), y_r(0), theta_r(0)). The engine resolves it."""

    relative: RealTriple = Field(description="dx, dy, dtheta: m, m, rad")


def _start_kind(value: Any) -> str:
    """Which form of `robot.q0` a value is: a mapping is a relative start."""
    return "relative" if isinstance(value, (dict, RelativeStart)) else "absolute"


# `robot.q0`: [x, y, theta], or {relative: [dx, dy, dtheta]}. Told apart by the value's
# type, so a bad value is reported against the one form it meant (see _clean_loc).
Start = Annotated[
    Annotated[RealTriple, Tag("absolute")] | Annotated[RelativeStart, Tag("relative")],
    Discriminator(_start_kind),
]


def _velocity_kind(value: Any) -> str:
    """Which form of `robot.v0` a value is: a string is the reference's."""
    return "reference" if isinstance(value, str) else "numbers"


# `robot.v0`: [v_l, omega_a], or `reference` for the reference's own at t = 0.
InitialVelocity = Annotated[
    Annotated[RealPair, Tag("numbers")] | Annotated[Literal["reference"], Tag("reference")],
    Discriminator(_velocity_kind),
]


class Robot(Strict_):
    mass: Positive = Field(22.9644, description="m, kg")
    inertia: Positive = Field(0.4732, description="I, kg m^2")
    q0: Start = Field(
        (0.2, -0.3, math.pi / 3),
        description="initial posture x, y, theta (m, m, rad), absolute; or "
        "{relative: [dx, dy, dtheta]} from the reference's pose at t = 0",
    )
    v0: InitialVelocity = Field(
        (0.0, 0.0),
        description="initial velocity v_l, omega_a (m/s, rad/s); or reference: "
        "[v_lr(0), omega_ar(0)]",
    )


class KinematicDisturbance(Strict_):
    """d_v = offset + amplitude * [sin(w_1 t), cos(w_2 t)] (80)."""

    offset: RealPair = Field((0.5, 0.8), description="m/s, rad/s")
    amplitude: RealPair = Field((0.1, 0.1), description="m/s, rad/s")
    frequency: NonNegativePair = Field((0.01, 0.01), description="w_1, w_2, rad/s")


class Disturbance(Strict_):
    """Applied in the `disturbed` scenario only."""

    d_v: KinematicDisturbance = KinematicDisturbance()
    f_s: NonNegativePair = Field((1.5, 1.5), description="Coulomb friction (81), N and N m")
    sensors_see_disturbance: Annotated[bool, Strict()] = Field(
        True, description="velocity sensors measure v + d_v, friction acts on it"
    )


class Network(Strict_):
    """A Gaussian RBF network (11): L neurons of width b, centres spanning [low, high]."""

    neurons: Count = Field(25, description="L")
    width: Positive = Field(math.sqrt(1.5), description="b, the standard deviation")
    range: RealPair = Field((-1.0, 1.0), description="low, high of the centres")
    layout: Literal["diagonal", "grid"] = "diagonal"

    @field_validator("range")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] < value[1]:
            raise ValueError("range must be [low, high] with low < high")
        return value

    @field_validator("neurons")
    @classmethod
    def _bounded(cls, value: int) -> int:
        if value > MAX_NEURONS:
            raise ValueError(
                f"more than panc's limit of {MAX_NEURONS:,} neurons a network; use fewer"
            )
        return value

    # The number of inputs of the network: sigma* and s have 2, the posture q has 3.
    inputs: ClassVar[int] = 2

    def points_per_axis(self, dimension: int) -> int:
        """p with p ** dimension = neurons: the points per axis of a `grid` layout."""
        return round(self.neurons ** (1 / dimension))

    @model_validator(mode="after")
    def _grid_fits(self) -> Network:
        """Refuse a grid layout whose neuron count is not p ** inputs."""
        n = self.inputs
        p = self.points_per_axis(n)
        if self.layout == "grid" and p**n != self.neurons:
            near = sorted({max(p - 1, 1) ** n, p**n, (p + 1) ** n} - {self.neurons})
            raise ValueError(
                f"a grid over {n} inputs needs neurons = p^{n}; {self.neurons} is not "
                f"(try {' or '.join(map(str, near))}, or layout: diagonal)"
            )
        return self


class PostureNetwork(Network):
    """A network on the posture q = [x, y, theta]: three inputs."""

    inputs: ClassVar[int] = 3


class KNC(Strict_):
    k1: Positive = Field(1.0, description="(26)")
    k2: Positive = Field(1.0, description="(26)")
    k3: Positive = Field(0.25, description="(26)")
    Kp: PositivePair = Field((7.5, 15.0), description="diagonal of K_p (52)")
    Gamma: Positive = Field(0.37, description="learning rate of (56)")
    law: Literal["lyapunov", "as_printed"] = Field(
        "lyapunov",
        description="the sign of (56): lyapunov, dW/dt = +Gamma xi sigma*; as_printed, "
        "(56) for W~ = W - W-hat taken literally, dW/dt = -Gamma xi sigma*",
    )
    network: Network = Network()
    on_singular: Literal["stop", "floor"] = Field(
        "stop", description="what a singular B0sigma does (docs/model.md)"
    )


class CTC(Strict_):
    Kr: PositivePair = Field((5.0, 5.0), description="diagonal of K_r (86), 1/s")
    H_bar: PositivePair = Field(
        (22.9644, 0.4732),
        description="the nominal model diag(m, I) that CTC (85) uses, kg and kg m^2; the "
        "plant's own is robot.mass and robot.inertia",
    )


class NNC(Strict_):
    Gamma: PositivePair = Field((120.0, 25.0), description="diagonal of Gamma-bar (90)")
    Kv: PositivePair = Field((45.0, 25.0), description="diagonal of K-bar_v (88)")
    H_hat0: RealPair = Field(
        (0.0, 0.0), description="initial estimates W(0) = [m_hat, I_hat] (88), kg, kg m^2"
    )


class TNC(Strict_):
    Lambda: PositivePair = Field((0.5, 0.5), description="diagonal of Lambda_s (61)")
    Ks: PositivePair = Field((20.0, 12.0), description="diagonal of K_s (62)")
    inertia_network: PostureNetwork = PostureNetwork(width=4.0)
    H_hat0: RealPair = Field(
        (0.0, 0.0),
        description="initial estimates H_hat_11(0), H_hat_22(0) (62), kg, kg m^2: every "
        "weight of W_H,k starts at H_hat0_k / sum of xi_H(q(0))",
    )
    Gamma_H: PositivePair = Field((3.75, 10.0), description="Gamma_H,k (70)")
    k_H: NonNegative = Field(0.01, description="e-modification of W_H (70)")
    robust_network: Network = Network()
    Gamma_P: PositivePair = Field((0.5, 0.5), description="Gamma_P,k (70)")
    k_P: NonNegative = Field(0.01, description="e-modification of W_P (70)")


class Controllers(Strict_):
    knc: KNC = KNC()
    ctc: CTC = CTC()
    nnc: NNC = NNC()
    tnc: TNC = TNC()


# Each torque law's parameters are the model of its field: controllers.<name>.
if tuple(Controllers.model_fields) != ("knc", *(law.name for law in LAWS)):
    raise RuntimeError(
        "config.Controllers needs knc, then one field per torque law of panc_cli.laws "
        "named as the law, in its order, whose model holds the law's parameters"
    )


class Metrics(Strict_):
    tail_window: Positive = Field(
        TAIL_WINDOW, description="the metrics' `tail`: the last this many seconds, s"
    )


class Parameters(Strict_):
    """Every parameter of one case."""

    simulation: Simulation = Simulation()
    trajectory: Trajectory = FigureEight()
    robot: Robot = Robot()
    disturbance: Disturbance = Disturbance()
    controllers: Controllers = Controllers()
    metrics: Metrics = Metrics()


PARAMETER_SECTIONS = tuple(Parameters.model_fields)


class Grid(Strict_):
    scenario: list[Scenario] = list(SCENARIOS)
    knc: list[KncVariant] = list(KNC_VARIANTS)
    torque: list[Torque] = list(PAPER_TORQUES)

    @field_validator("scenario", "knc", "torque")
    @classmethod
    def _unique(cls, value: list[str]) -> list[str]:
        if len(set(value)) != len(value) or not value:
            raise ValueError("list each choice once, and at least one")
        return value


class ResultsOptions(Strict_):
    """How the results file is written (docs/results.md)."""

    compression: Literal["none", "gzip"] = Field(
        "none", description="none, or gzip with shuffle: about a third smaller, slower to write"
    )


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


class ExtraCase(Strict_):
    """A named case beside the grid: its kind, and any parameter sections to override."""

    scenario: Scenario
    knc: KncVariant
    torque: Torque
    label: Label | None = None
    simulation: dict[str, Any] | None = None
    trajectory: dict[str, Any] | None = None
    robot: dict[str, Any] | None = None
    disturbance: dict[str, Any] | None = None
    controllers: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None


class ExperimentFile(Strict_):
    """The top level of experiments.yaml. Parameter sections are validated separately."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$")]
    description: Description = ""
    simulation: dict[str, Any] | None = None
    trajectory: dict[str, Any] | None = None
    robot: dict[str, Any] | None = None
    disturbance: dict[str, Any] | None = None
    controllers: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None
    grid: Grid | None = None
    overrides: dict[str, dict[str, Any]] = {}
    cases: dict[str, ExtraCase] = {}
    results: ResultsOptions = ResultsOptions()
    study: Study | None = None


class Case(Strict_):
    """One fully resolved case: what the engine simulates."""

    case_id: str
    scenario: Scenario
    knc_neural: bool
    torque: Torque
    label: str
    parameters: Parameters

    def config_json(self) -> str:
        """The resolved case as canonical JSON (sorted keys), stored with the results."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True)

    def config_sha256(self) -> str:
        return hashlib.sha256(self.config_json().encode()).hexdigest()


class World(Strict_):
    """Where a case of a study runs: its sweep point and sample, and their values."""

    case: str  # the id of the file's case that this one runs in the world
    point: int  # the sweep point, 0 ... points - 1 (first swept path slowest)
    sample: int  # 0 ... samples - 1
    index: int  # the world, point * samples + sample
    values: dict[str, Any]  # key path -> its swept or drawn value, sweep first
    store: tuple[str, ...]  # the signals the results keep


class WorldCase(Case):
    """A case of a study: the file's case `world.case` with the world's values."""

    world: World


class Experiment(Strict_):
    name: str
    description: str
    source: str
    text: str
    cases: tuple[Case, ...]
    compression: Literal["none", "gzip"] = "none"
    sets: tuple[str, ...] = ()  # the `--set PATH=VALUE` changes applied over the file
    resolved_json: str = ""  # the document after every --set, canonical JSON (sorted keys)
    study: Study | None = None
    points: tuple[dict[str, Any], ...] = ()  # a study's sweep points: key path -> value

    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()


class ConfigError(Exception):
    """The experiment file was refused. `problems` holds one line per problem."""

    def __init__(self, source: str, problems: list[str]) -> None:
        self.source = source
        self.problems = problems
        super().__init__(f"{source}: " + "; ".join(problems))

    def __str__(self) -> str:
        count = len(self.problems)
        head = f"{self.source}: {count} problem{'s' if count > 1 else ''}"
        return "\n".join([head, *(f"  {p}" for p in self.problems)])


Path_ = tuple[str | int, ...]
# `Union[A, B]` and `A | B` have different origins.
UNIONS = (Union, types.UnionType)


# Values a document may expand to: YAML aliases nest, and nine of nine of ... would
# otherwise take hours to validate (a paper file has a few hundred values).
MAX_VALUES = 200_000


class _TooLarge(Exception):
    """The document expands past MAX_VALUES; `args` is the line and column reached."""


class _Positions:
    """Where each key path of a YAML document stands (1-based line and column)."""

    def __init__(self) -> None:
        self.at: dict[Path_, tuple[int, int]] = {}
        self.given: dict[Path_, str] = {}  # key paths set on the command line: `--set ...`
        self.duplicates: list[tuple[Path_, tuple[int, int]]] = []
        self.count = 0

    def walk(self, node: yaml.Node, path: Path_) -> None:
        self.count += 1
        if self.count > MAX_VALUES:
            raise _TooLarge(node.start_mark.line + 1, node.start_mark.column + 1)
        self.at.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key, value in node.value:
                name = key.value
                place = (key.start_mark.line + 1, key.start_mark.column + 1)
                if name in seen:
                    self.duplicates.append(((*path, name), place))
                seen.add(name)
                self.at[(*path, name)] = place
                self.walk(value, (*path, name))
        elif isinstance(node, yaml.SequenceNode):
            for index, item in enumerate(node.value):
                self.walk(item, (*path, index))

    def where(self, source: str, path: Path_) -> str:
        """The `--set` that gave `path` (at it, above it, or, for a problem of a whole
        mapping, the last one inside it), else `file:line:column` of `path` in the
        document: a `--set` replaces what the file has there."""
        for end in range(len(path), -1, -1):
            if path[:end] in self.given:
                return self.given[path[:end]]
        inside = [given for at, given in self.given.items() if at[: len(path)] == path]
        if inside:
            return inside[-1]
        for end in range(len(path), -1, -1):
            if path[:end] in self.at:
                line, column = self.at[path[:end]]
                return f"{source}:{line}:{column}"
        return source


def _dotted(path: Path_) -> str:
    """`controllers.tnc.Ks`; a key that is not a plain word is quoted (`cases."a b"`)."""
    parts = [p if re.fullmatch(r"[A-Za-z0-9_-]+", str(p)) else json.dumps(str(p)) for p in path]
    return ".".join(map(str, parts)) or "(top level)"


def _model_at(model: Any, path: Path_) -> Any:
    """The pydantic model class that validates the mapping at `path` under `model`."""
    for part in path:
        model = _unwrap(model)
        if isinstance(model, type) and issubclass(model, BaseModel):
            field = model.model_fields.get(str(part))
            if field is None:
                return None
            model = field.annotation
        elif get_origin(model) is dict:
            model = get_args(model)[1]
        elif get_origin(model) in (list, tuple):
            model = get_args(model)[0]
        else:
            return None
    return _unwrap(model)


def _unwrap(annotation: Any) -> Any:
    """Strip Optional and Annotated; a discriminated union stays a union."""
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation = get_args(annotation)[0]
        elif origin in UNIONS and type(None) in get_args(annotation):
            rest = [a for a in get_args(annotation) if a is not type(None)]
            annotation = rest[0] if len(rest) == 1 else Union[tuple(rest)]  # noqa: UP007
        else:
            return annotation


def _keys_of(model: Any, data: Any) -> list[str]:
    """The keys a mapping validated by `model` may have (a union: the chosen member)."""
    if get_origin(model) in UNIONS:
        kind = data.get("kind") if isinstance(data, dict) else None
        for member in map(_unwrap, get_args(model)):
            if not (isinstance(member, type) and issubclass(member, BaseModel)):
                continue  # a form that is not a mapping (robot.q0's [x, y, theta])
            tag = member.model_fields.get("kind")
            if tag is None or kind is None or tag.default == kind:
                return list(member.model_fields)
        return []
    if isinstance(model, type) and issubclass(model, BaseModel):
        return list(model.model_fields)
    return []


def _get(data: Any, path: Path_) -> Any:
    for part in path:
        if isinstance(data, dict) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and part < len(data):
            data = data[part]
        else:
            return None
    return data


def _has(data: Any, path: Path_) -> bool:
    """Whether `data` has a value, null included, at `path`."""
    parent = _get(data, path[:-1])
    return bool(path) and isinstance(parent, dict) and path[-1] in parent


def _tags(model: Any) -> set[str]:
    """The tags of a union told apart by a callable discriminator (`Start`), else none."""
    if get_origin(model) not in UNIONS:
        return set()
    return {
        meta.tag
        for member in get_args(model)
        if get_origin(member) is Annotated
        for meta in get_args(member)[1:]
        if isinstance(meta, Tag)
    }


def _clean_loc(model: Any, data: Any, loc: tuple[Any, ...]) -> Path_:
    """Drop what pydantic adds to a location that is not a key of the document."""
    path: list[Any] = []
    tagged: Path_ | None = None  # where a union's tag was dropped: only one per place
    for part in loc:
        here = _get(data, tuple(path))
        if tagged != tuple(path) and part in _tags(_model_at(model, tuple(path))):
            tagged = tuple(path)
            continue  # the tag of robot.q0's form, which may also be a key ("relative")
        if isinstance(here, dict) and part in here:
            path.append(part)
        elif isinstance(here, list) and isinstance(part, int):
            path.append(part)
        elif isinstance(here, dict) and here.get("kind") == part:
            continue  # the tag of a discriminated union
        elif isinstance(part, str) and part.startswith(("function-", "union", "tagged")):
            continue
        else:
            path.append(part)
    return tuple(path)


def _unknown_key(key: str, allowed: Sequence[str]) -> str:
    """The problem of a key that is not one of `allowed`, with the closest spelling."""
    hint = did_you_mean(key, allowed, cutoff=0.5)  # 0.5: `Kz` is one letter from `Ks`
    return f"unknown key; {hint + ' ' if hint else ''}allowed here: {', '.join(allowed) or 'none'}"


# pydantic's wording of a problem, and panc's.
WORDING = (
    (re.compile(r"^Value error, "), ""),
    (re.compile(r"^Input should be a valid dictionary or instance of \w+"), "must be a mapping"),
    (re.compile(r"^Input should be "), "must be "),
    (
        re.compile(r"^String should match pattern '\^(.*)\$'"),
        r"use only letters, digits, _, . and - (the pattern \1)",
    ),
)


def _in_panc_words(message: str) -> str:
    for pattern, words in WORDING:
        message = pattern.sub(words, message)
    return message


def _describe(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, (dict, list, str, bool)) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# Keys whose value takes one of several forms: the forms, told with any problem of the
# value (but an unknown key, which comes with its own spelling).
FORMS: dict[Path_, str] = {
    ("robot", "q0"): "write [x, y, theta] (absolute) or {relative: [dx, dy, dtheta]}",
    ("robot", "v0"): "write [v_l, omega_a] or reference",
}


def _form_of(path: Path_) -> str | None:
    """The forms of the value at `path` or at a key above it, if it has several."""
    return next(
        (FORMS[path[:end]] for end in range(len(path), 0, -1) if path[:end] in FORMS), None
    )


class _Reporter:
    """Turns validation errors into lines naming file, line, column, key path and fix."""

    def __init__(self, source: str, positions: _Positions) -> None:
        self.source = source
        self.positions = positions
        self.problems: list[str] = []

    def add(self, path: Path_, message: str) -> None:
        where = self.positions.where(self.source, path)
        self.problems.append(f"{where}: {_dotted(path)}: {message}")

    def pydantic(self, errors: list[Any], model: Any, data: Any, prefix: Path_ = ()) -> None:
        for item in errors:
            path = _clean_loc(model, data, item["loc"])
            full = (*prefix, *path)
            kind = item["type"]
            kept = len(self.problems)
            if kind == "extra_forbidden":
                parent = path[:-1]
                allowed = _keys_of(_model_at(model, parent), _get(data, parent))
                self.add(full, _unknown_key(str(path[-1]), allowed))
            elif kind == "missing" and isinstance(path[-1], int):
                got = _get(data, path[:-1])
                self.add(
                    full[:-1],
                    f"too few values: got {len(got)} ({_describe(got)}), "
                    f"value {path[-1] + 1} is missing",
                )
            elif kind == "missing":
                self.add(full, "required key is missing; add it")
            elif kind == "literal_error":
                choices = re.findall(r"'([^']*)'", item["ctx"]["expected"])
                hint = did_you_mean(str(item["input"]), choices, cutoff=0.5)
                got = f"{_in_panc_words(item['msg'])} (got {_describe(item['input'])})"
                self.add(full, f"{got}; {hint}" if hint else got)
            elif kind == "union_tag_invalid":
                self.add(
                    (*full, "kind"),
                    f"unknown kind {_describe(item['input'].get('kind'))}; "
                    "expected one of figure_eight, circle, line",
                )
            elif kind == "union_tag_not_found":
                self.add(full, "needs a `kind` (figure_eight, circle or line)")
            else:
                message = _in_panc_words(item["msg"])
                got = item.get("input")
                got_text = "" if isinstance(got, dict) else f" (got {_describe(got)})"
                self.add(full, f"{message}{got_text}")
            form = _form_of(path)
            if form and kind != "extra_forbidden":  # an unknown key has its fix already
                self.problems[kept:] = [f"{p}; {form}" for p in self.problems[kept:]]

    def raise_if_any(self) -> None:
        if self.problems:
            raise ConfigError(self.source, self.problems)


def _merge(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge `patch` over `base`; a trajectory of another kind replaces the whole."""
    out = dict(base)
    for key, value in patch.items():
        old = out.get(key)
        if (
            isinstance(old, dict)
            and isinstance(value, dict)
            and old.get("kind", value.get("kind")) == value.get("kind", old.get("kind"))
        ):
            out[key] = _merge(old, value)
        else:
            out[key] = value
    return out


def _sections(raw: Any) -> dict[str, Any]:
    return {k: v for k, v in raw.items() if k in PARAMETER_SECTIONS and v is not None}


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser when built
    """PyYAML's safe loader, reading `1e-3` as a number (YAML 1.2) rather than a string."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def parse_yaml(text: str, source: str) -> tuple[Any, _Positions]:
    """Parse one YAML document, keeping where every key stands; refuse duplicate keys."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        problem = getattr(error, "problem", None) or str(error)
        raise ConfigError(
            source, [f"{where}: YAML syntax error: {problem}; check the indentation and quotes"]
        ) from None
    finally:
        loader.dispose()
    positions = _Positions()
    try:
        if node is not None:
            positions.walk(node, ())
    except (_TooLarge, RecursionError) as error:
        where = (
            f"{source}:{error.args[0]}:{error.args[1]}" if isinstance(error, _TooLarge) else source
        )
        raise ConfigError(
            source,
            [
                f"{where}: the document expands to more than {MAX_VALUES:,} values or nests "
                "too deeply (through YAML aliases?); write the experiment out plainly"
            ],
        ) from None
    if positions.duplicates:
        reporter = _Reporter(source, positions)
        for path, _ in positions.duplicates:
            reporter.add(path, "duplicate key; give each key once")
        reporter.raise_if_any()
    return data, positions


def load_experiment(path: str | Path, sets: Sequence[str] = ()) -> Experiment:
    """Read, validate and expand an experiment file, with the `--set PATH=VALUE` changes
    `sets` applied over it. Raises ConfigError, never more."""
    source = str(path)
    file = Path(path)
    if not file.exists():
        raise ConfigError(source, [f"{source}: no such file; check the path"])
    if file.is_dir():
        raise ConfigError(source, [f"{source}: is a directory, not an experiment file"])
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(source, [f"{source}: cannot be read ({error})"]) from None
    return parse_experiment(text, source, sets)


class _Kind(NamedTuple):
    """A case before its parameters are resolved: what it is and where its own keys are."""

    scenario: str
    knc: str
    torque: str
    label: str | None
    own: dict[str, Any]  # its own parameter sections (an extra case's), {} for a grid case
    own_path: Path_  # where those stand in the file, () for a grid case


def parse_experiment(text: str, source: str = "<string>", sets: Sequence[str] = ()) -> Experiment:
    """Validate and expand the text of an experiment file into resolved cases, with the
    changes `sets` (`PATH=VALUE`, a YAML value at a dotted key path) applied over it."""
    data, positions = parse_yaml(text, source)
    data = _apply_sets(data, sets, source, positions)
    reporter = _Reporter(source, positions)
    top = _validated_top(data, reporter)
    _check_swept_sets(top.study, data, positions, reporter)
    base = _sections(data)
    kinds = _case_kinds(top, data, reporter)
    _check_overrides(top, kinds, reporter)
    reporter.raise_if_any()
    resolved = [_resolve(case_id, kind, base, top, reporter) for case_id, kind in kinds.items()]
    reporter.raise_if_any()
    cases: list[Case] = [case for case in resolved if case is not None]
    points: list[dict[str, Any]] = []
    if top.study is not None:
        _check_size(top.study, len(cases), reporter)
        points = _sweep_points(top.study)
        cases = _study_cases(top.study, points, cases, reporter)
    return Experiment(
        name=top.name,
        description=top.description,
        source=source,
        text=text,
        cases=tuple(cases),
        compression=top.results.compression,
        sets=tuple(sets),
        resolved_json=json.dumps(data, sort_keys=True),
        study=top.study,
        points=tuple(points),
    )


# The mappings of a study whose keys are key paths of a case (`robot.mass`).
STUDY_KEYED = ("sweep", "vary")


def _apply_sets(data: Any, sets: Sequence[str], source: str, positions: _Positions) -> Any:
    """The document with each `PATH=VALUE` of `sets` written in at its key path (mappings
    made where missing); the paths are remembered in `positions` for the messages."""
    problems = []
    for given in sets:
        shown = f"--set {_escaped(given)}"
        path_text, equals, value_text = given.partition("=")
        path = tuple(path_text.strip().split("."))
        if path[:1] == ("study",) and len(path) > 3 and path[1] in STUDY_KEYED:
            path = (*path[:2], ".".join(path[2:]))  # the key there is itself a key path
        if not equals or not all(path):
            problems.append(f"{shown}: write PATH=VALUE, e.g. --set simulation.dt=0.0005")
            continue
        if not value_text.strip():
            problems.append(
                f"{shown}: no value after =; give one (null removes the key, '' is an empty text)"
            )
            continue
        try:
            events = list(yaml.parse(value_text, Loader=_Loader))
            value = yaml.load(value_text, Loader=_Loader)  # _Loader is the safe loader
        except yaml.YAMLError as error:
            problem = str(getattr(error, "problem", None) or error).splitlines()[0]
            problems.append(f"{shown}: the value is not YAML ({problem}); quote it")
            continue
        if any(isinstance(e, yaml.AliasEvent) or getattr(e, "anchor", None) for e in events):
            problems.append(
                f"{shown}: the value has a YAML anchor or alias (&name, *name); write it out"
            )
            continue
        if data is None:
            data = {}
        here = data
        for depth, key in enumerate(path[:-1]):
            if not isinstance(here, dict) or not isinstance(here.setdefault(key, {}), dict):
                parent = ".".join(path[: depth + 1])
                problems.append(f"{shown}: {parent} is not a mapping of keys")
                break
            here = here[key]
        else:
            if isinstance(here, dict):
                here[path[-1]] = value
                positions.given[path] = shown
    if problems:
        raise ConfigError(source, problems)
    return data


def _escaped(text: str) -> str:
    """`text` with its control characters written as escapes (`\\x00`): fit for a message."""
    return "".join(
        char.encode("unicode_escape").decode() if unicodedata.category(char) == "Cc" else char
        for char in text
    )


def _check_swept_sets(
    study: Study | None, data: dict[str, Any], positions: _Positions, reporter: _Reporter
) -> None:
    """Refuse a `--set` of a parameter that the study sweeps or draws: each world's value
    would replace it, and the change be lost without a word. A swept or drawn mapping
    replaces only its own keys (it is merged over the section)."""
    if study is None:
        return
    replaced = {
        (section, key): {
            leaf
            for value in (values if section == "sweep" else values.choice or [None])
            for leaf in _leaves(value, tuple(key.split(".")))
        }
        for section, given in (("sweep", study.sweep), ("vary", study.vary))
        for key, values in given.items()
    }
    for path, shown in positions.given.items():
        for leaf in _leaves(_get(data, path), path):
            # the parameter set: a shared section's, or an override's or extra case's own
            parameter = leaf[2:] if leaf[:1] in (("overrides",), ("cases",)) else leaf
            for (section, key), leaves in replaced.items():
                # the set value lies under a replaced one, or holds one (a value, not a
                # mapping, that the world's replaces or merges into)
                if not any(_nested(parameter, each) for each in leaves):
                    continue
                if section == "sweep":
                    direct = leaf == path == tuple(key.split("."))
                    value = shown.partition("=")[2] if direct else "..."
                    fix, how, what = f"study.sweep.{key}=[{value}]", "sweeps", "sweep"
                else:
                    fix, how = f"study.vary.{key}={{uniform: {{low: ..., high: ...}}}}", "draws"
                    what = "draw"
                reporter.add(
                    path,
                    f"the study {how} {key} in every world, which replaces this value; "
                    f"change the {what} instead: --set {shlex.quote(fix)}",
                )


def _nested(one: Path_, other: Path_) -> bool:
    """Whether one key path lies under the other, or they are equal."""
    depth = min(len(one), len(other))
    return one[:depth] == other[:depth]


def _leaves(value: Any, path: Path_) -> list[Path_]:
    """The key paths of the values in `value` (at `path`): a mapping's, key by key."""
    if isinstance(value, dict) and value:
        return [leaf for key, item in value.items() for leaf in _leaves(item, (*path, key))]
    return [path]


def _validated_top(data: Any, reporter: _Reporter) -> ExperimentFile:
    """The file's top level, and its shared parameter sections, validated; refused with
    every problem found otherwise."""
    if data is None:
        reporter.add((), "the file is empty; start from the paper's experiments.yaml")
    elif not isinstance(data, dict):
        reporter.add((), f"expected a mapping of keys, got a {type(data).__name__}")
    reporter.raise_if_any()
    try:
        top = ExperimentFile.model_validate(data)
    except ValidationError as error:
        reporter.pydantic(error.errors(), ExperimentFile, data)
        reporter.raise_if_any()
    base = _sections(data)
    try:
        Parameters.model_validate(base)
    except ValidationError as error:
        reporter.pydantic(error.errors(), Parameters, base)
        reporter.raise_if_any()
    return top


def _case_kinds(
    top: ExperimentFile, data: dict[str, Any], reporter: _Reporter
) -> dict[str, _Kind]:
    """Every case of the file by id: the grid's, then the extra cases (their ids checked)."""
    kinds: dict[str, _Kind] = {}
    if top.grid is not None:
        grid = top.grid
        for scenario, knc, torque in itertools.product(grid.scenario, grid.knc, grid.torque):
            kinds[paper_id(scenario, knc == "neural", torque)] = _Kind(
                scenario, knc, torque, None, {}, ()
            )
    for case_id, extra in top.cases.items():
        where = ("cases", case_id)
        paper = PAPER_ID.match(case_id)
        if not CASE_ID.fullmatch(case_id):
            reporter.add(where, "a case id uses only a-z, 0-9, _ and -")
        elif case_id in kinds:
            reporter.add(where, "this id is already a grid case; rename it or use overrides")
        elif paper and paper.groups() != (extra.scenario, extra.knc, extra.torque):
            reporter.add(
                where,
                f"an id of the paper's form names that case: scenario {paper[1]}, knc "
                f"{paper[2]}, torque {paper[3]}; give this one another id",
            )
        own = _sections(data["cases"][case_id])
        kinds[case_id] = _Kind(extra.scenario, extra.knc, extra.torque, extra.label, own, where)
    if not kinds:
        reporter.add((), "no cases: add a `grid` or `cases`")
    return kinds


def _check_overrides(top: ExperimentFile, kinds: dict[str, _Kind], reporter: _Reporter) -> None:
    """Each override names a case of the file and only parameter sections."""
    for case_id, sections in top.overrides.items():
        if case_id not in kinds:
            hint = did_you_mean(case_id, list(kinds), cutoff=0.5)
            reporter.add(
                ("overrides", case_id),
                f"no such case; {hint + ' ' if hint else ''}cases: {', '.join(kinds)}",
            )
            continue
        for key in sorted(set(sections) - set(PARAMETER_SECTIONS)):
            reporter.add(("overrides", case_id, key), _unknown_key(key, PARAMETER_SECTIONS))


def _resolve(
    case_id: str, kind: _Kind, base: dict[str, Any], top: ExperimentFile, reporter: _Reporter
) -> Case | None:
    """The case with its parameters: the file's shared sections, then its own, then its
    override. None, with the problems reported where the offending key stands, if they
    do not validate."""
    override = top.overrides.get(case_id, {})
    merged = _merge(base, _merge(kind.own, override))
    try:
        parameters = Parameters.model_validate(merged)
    except ValidationError as error:
        for item in error.errors():
            path = _clean_loc(Parameters, merged, item["loc"])
            # A list too short is reported at an index it does not have: at the list.
            key = path[:-1] if path and isinstance(path[-1], int) else path
            if case_id in top.overrides and _has(override, key):
                prefix: Path_ = ("overrides", case_id)
            elif kind.own_path and _get(kind.own, path[:1]) is not None:
                prefix = kind.own_path
            else:
                prefix = ()
            reporter.pydantic([item], Parameters, merged, prefix)
        return None
    neural = kind.knc == "neural"
    label = f"{LAW[kind.torque].label}, KNC {'with' if neural else 'without'} neural term"
    return Case(
        case_id=case_id,
        scenario=kind.scenario,
        knc_neural=neural,
        torque=kind.torque,
        label=kind.label or f"{label}, {kind.scenario}",
        parameters=parameters,
    )


def changes_from_defaults(case: Case) -> dict[str, tuple[Any, Any]]:
    """Every parameter of `case` that differs from the paper's value (docs/model.md), by
    key path: (the paper's value, or None where the paper has no such key; the case's)."""
    return parameter_changes(case.parameters.model_dump(mode="json"))


def parameter_changes(parameters: Mapping[str, Any]) -> dict[str, tuple[Any, Any]]:
    """`changes_from_defaults` of a case's resolved parameters as JSON (a results file's
    `config_json` keeps them under `parameters`), read as they are, not validated."""
    paper = flat(Parameters().model_dump(mode="json"))
    own = flat(dict(parameters))
    return {
        path: (paper.get(path), value) for path, value in own.items() if paper.get(path) != value
    }


def _check_size(study: Study, cases: int, reporter: _Reporter) -> None:
    """Refuse a study of more than MAX_CASES runs, counted before any is made."""
    runs = study.points * study.samples * cases
    if runs > MAX_CASES:
        reporter.add(
            ("study",),
            f"{plural(study.points, 'sweep point')} x {plural(study.samples, 'sample')} x "
            f"{plural(cases, 'case')} is {runs:,} runs, more than panc's limit of "
            f"{MAX_CASES:,}; take fewer samples, sweep values or cases",
        )
        reporter.raise_if_any()


def change_text(path: str, paper: Any, value: Any) -> str:
    """One change as `panc validate --changes` prints it: `robot.mass: 29.85 (paper:
    22.9644)`."""
    was = "no such key" if paper is None else json.dumps(paper)
    return f"{path}: {json.dumps(value)} (paper: {was})"


def _sweep_points(study: Study) -> list[dict[str, Any]]:
    """The full factorial of the sweep, first path slowest: key path -> value per point."""
    paths = list(study.sweep)
    return [dict(zip(paths, values)) for values in itertools.product(*study.sweep.values())]


def _point_indices(study: Study, point: int) -> tuple[int, ...]:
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


def _at(dump: dict[str, Any], parts: Sequence[str]) -> Any:
    """The value at a key path of a case's parameters (KeyError if there is none)."""
    value: Any = dump
    for part in parts:
        if not isinstance(value, dict):
            raise KeyError(part)
        value = value[part]
    return value


def _with(dump: dict[str, Any], parts: Sequence[str], value: Any) -> dict[str, Any]:
    """A copy of `dump` with `value` at the key path (only the mappings on the path are
    copied; the rest is shared, and never changed). A mapping is merged over the mapping
    there, as the file's sections are (`_merge`)."""
    out = dict(dump)
    if len(parts) > 1:
        out[parts[0]] = _with(dump[parts[0]], parts[1:], value)
    elif isinstance(value, dict) and isinstance(dump[parts[0]], dict):
        out[parts[0]] = _merge(dump[parts[0]], value)
    else:
        out[parts[0]] = value
    return out


def _study_paths(study: Study, cases: Sequence[Case], reporter: _Reporter) -> dict[str, Any]:
    """Check every swept and drawn key path against every case; the size each draw
    takes (None: a scalar; n: a list of n). Problems are reported, not raised."""
    given = [("sweep", path) for path in study.sweep] + [("vary", path) for path in study.vary]
    dumps = [(case.case_id, case.parameters.model_dump(mode="json")) for case in cases]
    sizes: dict[str, Any] = {}
    for section, path in given:
        where = ("study", section, path)
        parts = path.split(".")
        problem = _missing_path(parts, dumps)
        if problem:
            reporter.add(where, problem)
            continue
        clash = next(
            (
                (other_section, other)
                for other_section, other in given
                if (other_section, other) != (section, path)
                and (f"{other}.".startswith(f"{path}.") or f"{path}.".startswith(f"{other}."))
            ),
            None,
        )
        if clash:
            reporter.add(
                where,
                f"overlaps study.{clash[0]} {clash[1]}: sweep or draw each parameter once",
            )
        if section == "vary":
            draw = study.vary[path]
            shapes = {_shape(_at(dump, parts)) for _, dump in dumps}
            if draw.numeric and shapes & {"other"}:
                reporter.add(
                    where,
                    "is not a number or a list of numbers; draw its values with `choice: [...]`",
                )
            elif draw.numeric and len(shapes) > 1:
                reporter.add(where, "has other shapes in other cases; draw it with `choice`")
            elif draw.numeric:
                (shape,) = shapes
                size = draw.size()
                if size is not None and size != shape:
                    want = "one number" if shape is None else f"one or {shape} numbers"
                    reporter.add(
                        where, f"the distribution gives {size} values; the parameter takes {want}"
                    )
                sizes[path] = shape
    return sizes


def _shape(value: Any) -> Any:
    """None for a number, n for a list of n numbers, "other" for anything else."""
    number = (int, float)
    if isinstance(value, number) and not isinstance(value, bool):
        return None
    if isinstance(value, list) and all(
        isinstance(v, number) and not isinstance(v, bool) for v in value
    ):
        return len(value)
    return "other"


def _missing_path(parts: Sequence[str], dumps: Sequence[tuple[str, dict[str, Any]]]) -> str:
    """Why a key path names no parameter of some case, or "" when it names one in each."""
    if parts[0] not in PARAMETER_SECTIONS:
        return f"not a parameter: {_unknown_key(parts[0], PARAMETER_SECTIONS)}"
    for case_id, dump in dumps:
        here: Any = dump
        for depth, part in enumerate(parts):
            above = ".".join(parts[:depth]) or "(top level)"
            if not isinstance(here, dict):
                return f"{above} is a value in case {case_id}, with no key {part}"
            if part not in here:
                return f"no parameter {part} under {above} in case {case_id}: " + _unknown_key(
                    part, list(here)
                )
            here = here[part]
    return ""


# At most this many refused worlds are named for one drawn parameter.
MAX_REFUSED_WORLDS = 3


def _study_cases(
    study: Study, points: list[dict[str, Any]], cases: Sequence[Case], reporter: _Reporter
) -> list[Case]:
    """Every case in every world: for each point and sample, each case with the point's
    swept values and the world's draws, validated like the file. Refused values are
    reported at the study key that gave them."""
    sizes = _study_paths(study, cases, reporter)
    reporter.raise_if_any()
    split = {path: path.split(".") for path in [*study.sweep, *study.vary]}
    store = tuple(study.store if study.store is not None else STUDY_STORE)
    refused: dict[str, list[str]] = {}
    out: list[Case] = []
    for point, swept in enumerate(points):
        indices = _point_indices(study, point)
        # Cases whose parameters are equal (the paper's twelve are) are validated once.
        distinct: list[tuple[dict[str, Any], list[Case]]] = []
        for case in cases:
            dump = case.parameters.model_dump(mode="json")
            for path, value in swept.items():
                dump = _with(dump, split[path], value)
            same = next((group for known, group in distinct if known == dump), None)
            if same is not None:
                same.append(case)
            elif _refused(dump, swept, {}, split, refused, f"point {point}") is not None:
                distinct.append((dump, [case]))
        for sample in range(study.samples):
            drawn = {
                path: draw.draw(world_rng(study.seed, indices, sample, path), sizes.get(path))
                for path, draw in study.vary.items()
            }
            world = world_id(point, sample, study.points, study.samples)
            for dump, group in distinct:
                for path, value in drawn.items():
                    dump = _with(dump, split[path], value)
                parameters = _refused(dump, {}, drawn, split, refused, f"world {world}")
                if parameters is None:
                    continue
                for case in group:  # every part was validated: constructed as they are
                    here = World.model_construct(
                        case=case.case_id,
                        point=point,
                        sample=sample,
                        index=point * study.samples + sample,
                        values={**swept, **drawn},
                        store=store,
                    )
                    out.append(
                        WorldCase.model_construct(
                            case_id=world_case_id(case.case_id, world),
                            scenario=case.scenario,
                            knc_neural=case.knc_neural,
                            torque=case.torque,
                            label=case.label,
                            parameters=parameters,
                            world=here,
                        )
                    )
    for key, problems in refused.items():
        section = "sweep" if key in study.sweep else "vary"
        more = len(problems) - MAX_REFUSED_WORLDS
        tail = [f"and in {plural(more, 'more world')}"] if more > 0 else []
        fix = (
            "give values the parameter takes"
            if section == "sweep"
            else "bound the draw (uniform, or normal with truncated: [low, high])"
        )
        head = "; ".join(problems[:MAX_REFUSED_WORLDS] + tail)
        reporter.add(("study", section, key) if key else ("study",), f"{head}; {fix}")
    reporter.raise_if_any()
    return out


def _refused(
    dump: dict[str, Any],
    swept: dict[str, Any],
    drawn: dict[str, Any],
    split: dict[str, list[str]],
    refused: dict[str, list[str]],
    where: str,
) -> Parameters | None:
    """`dump` validated, or None with each problem noted in `refused` under the study key
    path that gave the value (the first one, for a problem of a whole section)."""
    try:
        return Parameters.model_validate(dump)
    except ValidationError as error:
        given = {**swept, **drawn}
        for item in error.errors():
            loc = [str(part) for part in _clean_loc(Parameters, dump, item["loc"])]
            key = next(
                (path for path in given if loc[: len(split[path])] == split[path][: len(loc)]),
                "",
            )
            value = _describe(given[key]) if key else ""
            message = _in_panc_words(item["msg"])
            problem = f"{where} gives {key} = {value}: {message}" if key else f"{where}: {message}"
            if problem not in refused.setdefault(key, []):
                refused[key].append(problem)
        return None
