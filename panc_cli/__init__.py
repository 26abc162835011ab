"""panc: reproduce and extend the PANC paper's trajectory tracking of a wheeled mobile robot.

The Python API over the results store:

    import panc_cli as panc
    run = panc.open_store("results").latest()
    case = run.case("disturbed-neural-tnc")
    case.signal("e_c"), case.metrics["rms_e_pos_tail"], run.claims()

The house, in the order data flows (each layer imports only the ones before it):

    laws, status, signals, vocabulary   the words: torque laws, case statuses, recorded
                                        signals, case kinds (each declared once)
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

__version__ = "0.2.0"

# After __version__: the store, imported here, reads it from this package.
from panc_cli.api import Case, QueryError, Run, SignalData, Store, open_store
from panc_cli.store import ResultsError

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
