"""panc: reproduce and extend the PANC paper's trajectory tracking of a wheeled mobile robot.

The Python API over the results store:

    import panc_cli as panc
    run = panc.open_store("results").latest()
    case = run.case("disturbed-neural-tnc")
    case.signal("e_c"), case.metrics["rms_e_pos_tail"], run.claims()

The house, in the order data flows (each layer imports only the ones before it):

    laws, status, signals, vocabulary   the words: torque laws, case statuses, recorded
                                        signals, case kinds (each declared once)
    errors                              the errors the command line turns into exit
                                        codes, declared where they cost nothing to import
    config/  study/                     the experiment file: schema, positions and errors,
                                        expansion and --set; a study's draws and worlds
    runner, executors                   cases in batches, here or on a Dask cluster
    engine/                             the compiled kernel, its packed inputs, statuses
    store/                              the HDF5 results files: written safely, read back
    record, metrics, claims/            a case as read; its metrics; the paper's claims
    api, query/, report/, cli/          the Python API, tables for people, the report,
                                        the command line
    number, keypaths, outputs,          one rule each: numbers as text, key paths of a
    interrupts, machine                 configuration, files kept whole, signals, cores

docs/extending.md says where a new torque law, trajectory, signal, metric, claim or
figure goes.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.2.0"

# The API is imported when a name of it is first used (PEP 562): `panc --version` and
# `--help`, which import this package, then load neither numpy nor h5py.
_API = {
    "Case": "panc_cli.api",
    "QueryError": "panc_cli.api",
    "ResultsError": "panc_cli.errors",
    "Run": "panc_cli.api",
    "SignalData": "panc_cli.api",
    "Store": "panc_cli.api",
    "open_store": "panc_cli.api",
}

if TYPE_CHECKING:
    from panc_cli.api import Case, QueryError, Run, SignalData, Store, open_store
    from panc_cli.errors import ResultsError

__all__ = [
    "Case",
    "QueryError",
    "ResultsError",
    "Run",
    "SignalData",
    "Store",
    "__version__",
    "open_store",
]


def __getattr__(name: str) -> object:
    """A name of the API, imported from its module the first time it is asked for."""
    if name not in _API:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_API[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
