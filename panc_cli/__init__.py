"""panc: reproduce and extend the PANC paper's trajectory tracking of a wheeled mobile robot.

The Python API over the results store:

    import panc_cli as panc
    run = panc.open_store("results").latest()
    case = run.case("disturbed-neural-tnc")
    case.signal("e_c"), case.metrics["rms_e_pos_tail"], run.claims()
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
