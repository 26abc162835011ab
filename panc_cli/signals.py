"""The recorded signals: names, components, units and equations (docs/results.md)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    name: str
    long_name: str
    components: tuple[str, ...]
    units: tuple[str, ...]
    equation: str
    tnc_only: bool = False


_POSE = ("x", "y", "theta")
_POSE_UNITS = ("m", "m", "rad")
_VEL = ("v", "omega")
_VEL_UNITS = ("m/s", "rad/s")
_CHANNEL = ("1", "2")
_TORQUE_UNITS = ("N", "N m")

SIGNALS: tuple[Signal, ...] = (
    Signal("q", "posture", _POSE, _POSE_UNITS, "(1)"),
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
    Signal("v_c", "KNC velocity command", _VEL, _VEL_UNITS, "(52)"),
    Signal("v", "measured velocity", _VEL, _VEL_UNITS, "(60)"),
    Signal("e_c", "auxiliary velocity tracking error", _VEL, _VEL_UNITS, "(60)"),
    Signal("tau", "control torques", _CHANNEL, _TORQUE_UNITS, "(62)"),
    Signal("H_hat", "inertia estimate", ("11", "22"), ("kg", "kg m^2"), "(62)"),
    Signal("P_hat_v", "KNC neural output", _CHANNEL, _VEL_UNITS, "(52)"),
    Signal("d_v", "kinematic disturbance", _VEL, _VEL_UNITS, "(80)"),
    Signal("tau_p", "friction disturbance", _CHANNEL, _TORQUE_UNITS, "(81)"),
    Signal("s", "filtered tracking error", _CHANNEL, _VEL_UNITS, "(61)", tnc_only=True),
    Signal("P_hat_s", "TNC robust-term output", _CHANNEL, _TORQUE_UNITS, "(65)", tnc_only=True),
)
BY_NAME = {signal.name: signal for signal in SIGNALS}

# The torque and the inertia estimate come from the case's own torque law.
_BY_TORQUE = {
    "tau": {"ctc": "(85)", "nnc": "(88)", "tnc": "(62)"},
    "H_hat": {"ctc": "(85)", "nnc": "(89)", "tnc": "(62)"},
}


def equation(name: str, torque: str) -> str:
    """The paper's equation number of a signal in a case of torque law `torque`."""
    return _BY_TORQUE.get(name, {}).get(torque, BY_NAME[name].equation)


def column_name(name: str, component: str, unit: str) -> str:
    """A signal component's column in a csv file, its unit in its name: `H_hat_22_kg_m^2`,
    `e_c_v_m/s`; the time is `time_s`."""
    return f"{name}_{component}_{unit.replace(' ', '_')}"
