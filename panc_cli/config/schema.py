"""The experiment file's models: every parameter of a case, at its paper value, and limits.

Every parameter of the model (docs/model.md) has a field here, at its paper value by
default, with its unit in the field's description; the file's top level (`ExperimentFile`)
holds the shared sections, a `grid`, `overrides`, extra `cases` and an optional `study`
(panc_cli.study.spec), and `Experiment` is the file expanded into resolved cases.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import unicodedata
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    AfterValidator,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails

from panc_cli.laws import LAWS
from panc_cli.metrics import TAIL_WINDOW
from panc_cli.signals import SIGNALS
from panc_cli.strict import (
    Count,
    NonNegative,
    NonNegativePair,
    Positive,
    PositivePair,
    Real,
    RealPair,
    RealTriple,
    Strict_,
)
from panc_cli.study.spec import Study
from panc_cli.vocabulary import (
    KNC_VARIANTS,
    PAPER_TORQUES,
    SCENARIOS,
    KncVariant,
    Scenario,
    Torque,
)

CASE_ID = re.compile(r"[a-z0-9_-]+")  # a whole case id (fullmatch)

# The limits of one run (docs/cli.md, "Limits"), checked from the definition before
# anything is expanded or allocated: each is far above what the paper needs, and at each
# the run still fits this 24 GiB machine.
MAX_CASES = 1_000_000  # runs of a study (points x samples x cases): ~3.5 GB expanded
MAX_STEPS = 1_000_000_000  # steps of a case, duration / dt: 8,000 x the paper's
MAX_NEURONS = 10_000  # a network's neurons: 400 x the paper's; ~0.5 MB of state a robot
MAX_ROWS = 10_000_000  # recorded rows of a case, held in memory while it runs
# controllers.sample_time is a multiple of simulation.dt to this share of itself.
SAMPLE_TOLERANCE = 1e-9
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


class Simulation(Strict_):
    dt: Positive = Field(0.001, description="Euler step, s")
    duration: Positive = Field(40 * math.pi, description="simulated time T, s")
    record_every: Count = Field(10, description="record the signals every N steps")
    integrator: Literal["euler", "rk4"] = Field(
        "euler",
        description="the plant's integrator over dt: explicit Euler (paper) or classical RK4",
    )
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
# type, so a bad value is reported against the one form it meant (see clean_loc).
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
    torque_limit: PositivePair | None = Field(
        None,
        description="tau_1,max, tau_2,max (N, N m): the plant receives tau clipped to "
        "[-tau_max, tau_max] (82)-(84); none (null): unlimited, the paper's",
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


# A noise seed: a whole number of 64 bits, as the generator's key takes it (docs/model.md).
NoiseSeed = Annotated[int, Strict(), Field(ge=0, lt=2**64)]


class SensorNoise(Strict_):
    """Zero-mean Gaussian white noise on what the controller measures, drawn at each
    control sample and held until the next: the standard deviations (docs/model.md)."""

    velocity: NonNegativePair = Field(
        (0.0, 0.0), description="sigma_v, sigma_omega of the measured velocity, m/s, rad/s"
    )
    posture: tuple[NonNegative, NonNegative, NonNegative] = Field(
        (0.0, 0.0, 0.0), description="sigma_x, sigma_y, sigma_theta of the posture, m, m, rad"
    )

    @property
    def deviations(self) -> tuple[float, float, float, float, float]:
        """(sigma_v, sigma_omega, sigma_x, sigma_y, sigma_theta) in m/s, rad/s, m, m, rad:
        the noise's channels, in the kernel's order."""
        return (*self.velocity, *self.posture)


class Sensors(Strict_):
    """What the controller's sensors add to the true velocity and posture."""

    noise: SensorNoise = SensorNoise()
    seed: NoiseSeed = Field(
        0,
        description="the noise's seed, 0 <= seed < 2^64: the same seed, the same noise; "
        "in a study each world's is drawn from study.seed",
    )

    @property
    def noisy(self) -> bool:
        """Whether any standard deviation is above 0 (none by default: exact sensors)."""
        return any(std > 0 for std in self.noise.deviations)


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
    sample_time: Positive | None = Field(
        None,
        description="the controller's sample time Ts, s, a multiple of simulation.dt: it "
        "runs at t = j Ts and holds tau between; none (null): dt, every step, the paper's",
    )


# Each torque law's parameters are the model of its field: controllers.<name>.
if tuple(Controllers.model_fields) != ("knc", *(law.name for law in LAWS), "sample_time"):
    raise RuntimeError(
        "config.Controllers needs knc, then one field per torque law of panc_cli.laws "
        "named as the law, in its order, whose model holds the law's parameters, then "
        "sample_time"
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
    sensors: Sensors = Sensors()
    controllers: Controllers = Controllers()
    metrics: Metrics = Metrics()

    @property
    def sample_every(self) -> int:
        """m = Ts / dt: the controller runs at every m-th step (1, every step, by default)."""
        Ts = self.controllers.sample_time
        return 1 if Ts is None else round(Ts / self.simulation.dt)

    @model_validator(mode="after")
    def _sample_time_fits(self) -> Parameters:
        Ts, dt = self.controllers.sample_time, self.simulation.dt
        if Ts is None:
            return self
        m = round(Ts / dt)
        if Ts > self.simulation.duration:
            problem = (
                f"{Ts:.12g} s is longer than simulation.duration = "
                f"{self.simulation.duration:.12g} s; make it at most the duration"
            )
        elif m >= 1 and abs(Ts - m * dt) <= SAMPLE_TOLERANCE * Ts:
            return self
        elif Ts < dt:
            problem = (
                f"{Ts:.12g} s is shorter than simulation.dt = {dt:.12g} s; use "
                f"{dt:.12g} (every step) or a multiple of it"
            )
        else:
            below = math.floor(Ts / dt)
            problem = (
                f"{Ts:.12g} s is not a multiple of simulation.dt = {dt:.12g} s; use "
                f"{below * dt:.12g} or {(below + 1) * dt:.12g}"
            )
        # An error of its own location: a ValueError here would be reported at the
        # parameters' top, not at the key.
        error = InitErrorDetails(
            type="value_error",
            loc=("controllers", "sample_time"),
            input=Ts,
            ctx={"error": ValueError(problem)},
        )
        raise ValidationError.from_exception_data("Parameters", [error])


PARAMETER_SECTIONS = tuple(Parameters.model_fields)


class Grid(Strict_):
    scenario: list[Scenario] = Field(list(SCENARIOS))
    knc: list[KncVariant] = Field(list(KNC_VARIANTS))
    torque: list[Torque] = Field(list(PAPER_TORQUES))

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
    sensors: dict[str, Any] | None = None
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
    sensors: dict[str, Any] | None = None
    controllers: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None
    grid: Grid | None = None
    overrides: dict[str, dict[str, Any]] = Field({})
    cases: dict[str, ExtraCase] = Field({})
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


def merge(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge `patch` over `base`; a trajectory of another kind replaces the whole."""
    out = dict(base)
    for key, value in patch.items():
        old = out.get(key)
        if (
            isinstance(old, dict)
            and isinstance(value, dict)
            and old.get("kind", value.get("kind")) == value.get("kind", old.get("kind"))
        ):
            out[key] = merge(old, value)
        else:
            out[key] = value
    return out
