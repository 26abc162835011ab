"""The recorded signals: names, components, units and equations (docs/results.md)."""

from __future__ import annotations

from dataclasses import dataclass

from panc_cli.laws import LAW, LAWS


@dataclass(frozen=True)
class Signal:
    """A recorded signal; `against`: the signal it is drawn against, the reference it
    follows or the true value it estimates ("" for none)."""

    name: str
    long_name: str
    components: tuple[str, ...]
    units: tuple[str, ...]
    equation: str
    against: str = ""


_POSE = ("x", "y", "theta")
_POSE_UNITS = ("m", "m", "rad")
_VEL = ("v", "omega")
_VEL_UNITS = ("m/s", "rad/s")
_CHANNEL = ("1", "2")
_TORQUE_UNITS = ("N", "N m")

SIGNALS: tuple[Signal, ...] = (
    Signal("q", "posture", _POSE, _POSE_UNITS, "(1)", against="q_r"),
    Signal("q_measured", "measured posture", _POSE, _POSE_UNITS, "(23)", against="q"),
    Signal("q_r", "reference posture", _POSE, _POSE_UNITS, "(21)"),
    Signal("e", "posture error, inertial frame", _POSE, _POSE_UNITS, ""),
    Signal("z_tilde", "posture error, robot frame", _POSE, _POSE_UNITS, "(23)"),
    Signal("v_ref", "reference velocities", _VEL, _VEL_UNITS, "(21)"),
    Signal("sigma", "sliding surfaces", _CHANNEL, ("m", "m"), "(26)"),
    Signal("sigma_dot", "sliding surfaces, derivative", _CHANNEL, ("m/s", "m/s"), "(26)"),
    Signal("sigma_star", "new sliding surfaces", _CHANNEL, ("m", "m^2"), "(46)"),
    Signal(
        "sigma_star_dot", "new sliding surfaces, derivative", _CHANNEL, ("m/s", "m^2/s"), "(46)"
    ),
    Signal("v_c", "KNC velocity command", _VEL, _VEL_UNITS, "(52)", against="v_ref"),
    Signal("v", "measured velocity", _VEL, _VEL_UNITS, "(60)", against="v_ref"),
    Signal("e_c", "auxiliary velocity tracking error", _VEL, _VEL_UNITS, "(60)"),
    Signal("tau", "control torques", _CHANNEL, _TORQUE_UNITS, "(62)"),
    Signal("tau_applied", "torques the plant receives", _CHANNEL, _TORQUE_UNITS, "(82)"),
    Signal("H_hat", "inertia estimate", ("11", "22"), ("kg", "kg m^2"), "(62)"),
    Signal("P_hat_v", "KNC neural output", _CHANNEL, _VEL_UNITS, "(52)"),
    Signal("d_v", "kinematic disturbance", _VEL, _VEL_UNITS, "(80)"),
    Signal("tau_p", "friction disturbance", _CHANNEL, _TORQUE_UNITS, "(81)"),
    Signal("s", "filtered tracking error", _CHANNEL, _VEL_UNITS, "(61)"),
    Signal("P_hat_s", "TNC robust-term output", _CHANNEL, _TORQUE_UNITS, "(65)", against="tau_p"),
)
BY_NAME = {signal.name: signal for signal in SIGNALS}
# A law's own signals are recorded by its cases only; every case records the others.
_OWNED = {name for law in LAWS for name in law.own_signals}
if _OWNED - set(BY_NAME):
    raise RuntimeError(f"panc_cli.laws names unknown signals: {sorted(_OWNED - set(BY_NAME))}")


def owner(name: str) -> str | None:
    """The name of the one torque law whose cases alone record signal `name`, or None."""
    return next((law.name for law in LAWS if name in law.own_signals), None)


def records(torque: str, name: str) -> bool:
    """Whether a case of torque law `torque` records signal `name` (a study may still
    not keep it)."""
    return name not in _OWNED or owner(name) == torque


def recorded(torque: str) -> tuple[Signal, ...]:
    """The signals a case of torque law `torque` records, in SIGNALS' order."""
    return tuple(signal for signal in SIGNALS if records(torque, signal.name))


def equation(name: str, torque: str) -> str:
    """The paper's equation number of a signal in a case of torque law `torque`: the
    torque and the inertia estimate come from the law's own equations."""
    law = LAW[torque]
    return {"tau": law.tau_equation, "H_hat": law.H_hat_equation}.get(name, BY_NAME[name].equation)


TIME_UNITS = "s"  # every recorded time, from the start of the run


def component_name(name: str, component: str) -> str:
    """A signal component's own name: its variable in an exported NetCDF file (`e_c_v`,
    `H_hat_22`) and the start of its csv column."""
    return f"{name}_{component}"


def unit_in_name(unit: str) -> str:
    """A unit written as part of a name pandas can type (`df.e_c_v_m_per_s`): `/` as
    `_per_`, a space as `_`, no `^` (`kg m^2` -> `kg_m2`, `m^2/s` -> `m2_per_s`)."""
    return unit.replace("/", "_per_").replace(" ", "_").replace("^", "")


def column_name(name: str, component: str, unit: str) -> str:
    """A signal component's column in a csv file, its unit in its name: `e_c_v_m_per_s`,
    `H_hat_22_kg_m2`; the time is `time_s`."""
    return f"{component_name(name, component)}_{unit_in_name(unit)}"


TIME_COLUMN = f"time_{unit_in_name(TIME_UNITS)}"  # the csv column of the time: `time_s`
