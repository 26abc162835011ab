"""The experiment file (docs/cli.md): its schema, where a problem stands, and its expansion.

An experiment file names the parameters shared by every case at the top level, a `grid`
of scenario x KNC x torque controller, per-case `overrides`, extra named `cases`, and an
optional `study`: sweep points x Monte Carlo samples ("worlds"), every case run in every
world (panc_cli.study, docs/studies.md). `schema` holds the models and limits,
`positions` the YAML positions and the wording of problems, `expand` the cases and
`--set`; what other modules use is imported from here.
"""

from panc_cli.config.expand import (
    change_text,
    changes_from_defaults,
    load_experiment,
    parameter_changes,
    parse_experiment,
)
from panc_cli.config.positions import ConfigError
from panc_cli.config.schema import (
    CTC,
    KNC,
    MAX_CASES,
    MAX_NEURONS,
    MAX_ROWS,
    MAX_STEPS,
    NNC,
    ROW_BYTES,
    TNC,
    Case,
    Circle,
    Controllers,
    Disturbance,
    Experiment,
    FigureEight,
    Line,
    Network,
    Parameters,
    PostureNetwork,
    RelativeStart,
    Robot,
    Simulation,
)

__all__ = [
    "CTC",
    "KNC",
    "MAX_CASES",
    "MAX_NEURONS",
    "MAX_ROWS",
    "MAX_STEPS",
    "NNC",
    "ROW_BYTES",
    "TNC",
    "Case",
    "Circle",
    "ConfigError",
    "Controllers",
    "Disturbance",
    "Experiment",
    "FigureEight",
    "Line",
    "Network",
    "Parameters",
    "PostureNetwork",
    "RelativeStart",
    "Robot",
    "Simulation",
    "change_text",
    "changes_from_defaults",
    "load_experiment",
    "parameter_changes",
    "parse_experiment",
]
