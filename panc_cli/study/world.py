"""The world id of a study (docs/studies.md): `p<point>.s<sample>`, and a world case's id.

A world is one (sweep point, sample). Its id is `p1.s017`, the numbers zero-padded to
the largest of the study so that ids sort as the worlds do; a case of a study is the
experiment's case id, a dot, then the world id: `disturbed-neural-tnc.p1.s017`. Every
module makes and reads them here, and every frame, dataset and command gives the world
as this id, with the integer `point` and `sample` beside it.
"""

from __future__ import annotations

import re

# A world id: `p`, the sweep point, `.s`, the sample (decimal digits, padded or not).
WORLD_ID = re.compile(r"p(?P<point>[0-9]+)\.s(?P<sample>[0-9]+)")
FORM = "p<point>.s<sample>, e.g. p0.s017"


def world_id(point: int, sample: int, points: int, samples: int) -> str:
    """`p<point>.s<sample>` of a study of `points` sweep points x `samples` samples, each
    number zero-padded to the width of the study's largest."""
    p_width, s_width = len(str(points - 1)), len(str(samples - 1))
    return f"p{point:0{p_width}d}.s{sample:0{s_width}d}"


def point_id(point: int) -> str:
    """A sweep point as the report and its figures label it, unpadded: `p1`."""
    return f"p{point}"


def parse_world(text: str) -> tuple[int, int]:
    """The sweep point and sample of a world id (`p1.s017` -> (1, 17)); ValueError,
    saying the form, for text that is not one."""
    found = WORLD_ID.fullmatch(text)
    if found is None:
        raise ValueError(f"{text!r} is not a world id: a world is {FORM}")
    return int(found["point"]), int(found["sample"])


def world_case_id(case: str, world: str) -> str:
    """The id of the experiment's case `case` in world `world`: `<case>.<world>`; a glob
    of either part gives a glob of world cases (`*.p0.s017`)."""
    return f"{case}.{world}"


def split_world_case_id(case_id: str) -> tuple[str, str]:
    """The experiment's case id and the world id of a world case's id (a case id has no
    dot: docs/results.md); ValueError for an id that is not a world case's."""
    case, _, world = case_id.partition(".")
    if not case or WORLD_ID.fullmatch(world) is None:
        raise ValueError(f"{case_id!r} is not the id of a study's case: <case>.{FORM}")
    return case, world
