"""What a claim's outcome must be read with: a short run, a tail before e_pos settles."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from panc_cli.claims.quantities import ClaimCase
from panc_cli.metrics import SETTLING_BAND, TAIL_WINDOW
from panc_cli.number import number

PAPER_T = 40 * math.pi  # s, the length of the paper's runs (section 4)
SHORT_BY = 0.1  # s: a run whose t_end is further below PAPER_T is shorter than the paper's


def context(needs: Sequence[str], cases: Mapping[str, ClaimCase], tail: bool = True) -> str:
    """What the outcome of a claim on `needs` must be read with (docs/claims.md, "Read
    with its context"), "" if nothing: that the run is shorter than the paper's T = 40π
    s, and, for a claim that reads the tail (`tail`), that its 25 s tail starts before
    e_pos has settled (`settling_time_e_pos`, within 0.02 m from then on) in some of the
    cases it reads; a case that never settles is not in a transient, and says nothing
    here."""
    read = [(i, cases[i]) for i in needs]
    said = []
    t_end = max(case.t_end for _, case in read)
    if t_end < PAPER_T - SHORT_BY:
        said.append(f"a run of {number(t_end)} s, shorter than the paper's T = 40π s")
    late = [(case.settled, i) for i, case in read if case.settled > case.t_end - TAIL_WINDOW]
    late = late if tail else []
    if late:
        settled, last = max(late)
        start = min(cases[i].t_end for _, i in late) - TAIL_WINDOW
        n = len(read)
        count = f"all {n} of its cases" if len(late) == n else f"{len(late)} of its {n} cases"
        where = (
            f"C({last}), at {number(settled)} s"
            if n == 1
            else f"{count}, the last C({last}) at {number(settled)} s"
        )
        said.append(
            f"the {TAIL_WINDOW:g} s tail starts at t = {number(max(start, 0.0))} s, before "
            f"e_pos settles (within {SETTLING_BAND:g} m) in {where}"
        )
    return "; ".join(said)
