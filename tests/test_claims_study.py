"""The claims over a study's worlds (docs/claims.md, "Claims over a study"): k / N per
sweep point with Wilson intervals, worlds that cannot be evaluated, the worst world,
and the table-only evaluation against the signals."""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, short_text, write_run
from scipy.stats import binomtest
from test_claims import paper_cases

from panc_cli import open_store
from panc_cli.claims import (
    NOT_APPLICABLE,
    QUANTITIES,
    QUANTITIES_ATTRIBUTE,
    REPRODUCED,
    ClaimResult,
    World,
    claim_case,
    evaluate_claims,
    evaluate_worlds,
    summarize,
    wilson_interval,
)
from panc_cli.config import Experiment, parse_experiment
from panc_cli.signals import SIGNALS

# The paper's twelve cases over 1.5 s in 2 points x 3 worlds; a world that draws the
# divergence bound 0.5 m/s sees every case diverge within its first 0.1 s.
STUDY = """
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
  samples: 3
  seed: 5
  vary:
    robot.mass: {uniform: {low: 21.0, high: 25.0}}
    simulation.divergence_bound: {choice: [1000.0, 1000.0, 0.5]}
"""
EVERY_SIGNAL = "study.store=[" + ", ".join(s.name for s in SIGNALS) + "]"


def experiment(*sets: str) -> Experiment:
    return parse_experiment(short_text(1.5) + STUDY, "claims-study.yaml", sets)


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The study with the default `store`: no P_hat_v, P_hat_s nor sigma kept."""
    return write_run(experiment(), tmp_path_factory.mktemp("claims-study"))


@pytest.fixture(scope="module")
def every_signal_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same study keeping every signal."""
    return write_run(experiment(EVERY_SIGNAL), tmp_path_factory.mktemp("claims-all"))


def same_results(got: list[ClaimResult], want: list[ClaimResult]) -> None:
    """Equal outcomes, notes and checks, measured values bit for bit (NaN equal to NaN)."""
    assert [(r.id, r.outcome, r.note) for r in got] == [(r.id, r.outcome, r.note) for r in want]
    for a, b in zip(got, want):
        assert [(c.what, c.op, c.threshold) for c in a.checks] == [
            (c.what, c.op, c.threshold) for c in b.checks
        ]
        np.testing.assert_array_equal(
            [c.measured for c in a.checks], [c.measured for c in b.checks], err_msg=a.id
        )


def test_the_wilson_interval_of_three_of_four_by_hand() -> None:
    # z = 1.959964, z^2 = 3.841459: centre (3 + 1.920729) / 7.841459 = 0.627527,
    # half width 1.959964 / 7.841459 * sqrt(3 * 1 / 4 + 0.960365) = 0.326886.
    low, high = wilson_interval(3, 4)
    assert low == pytest.approx(0.627527 - 0.326886, abs=2e-6)
    assert high == pytest.approx(0.627527 + 0.326886, abs=2e-6)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    # k = 0: the upper bound is z^2 / (n + z^2)
    assert wilson_interval(0, 5)[1] == pytest.approx(3.841459 / 8.841459, rel=1e-6)
    assert all(math.isnan(bound) for bound in wilson_interval(0, 0))
    for k, n in ((0, 1), (1, 1), (7, 20), (199, 200)):
        expected = binomtest(k, n).proportion_ci(method="wilson")
        assert wilson_interval(k, n) == pytest.approx((expected.low, expected.high), rel=1e-12)


def test_a_world_with_a_diverged_case_counts_as_not_applicable_for_its_claims() -> None:
    """Made-up worlds: in the second, disturbed-plain-nnc diverged, so the claims that need
    it (P4, R3, R5) are not applicable there and counted apart, never as reproduced."""
    cases = {i: claim_case(case) for i, case in paper_cases(0.0).items()}
    diverged = dict(cases)
    diverged["disturbed-plain-nnc"] = replace(cases["disturbed-plain-nnc"], status="diverged")
    worlds = [World("p0.s0", 0, 0, cases), World("p0.s1", 0, 1, diverged)]
    summaries = {s.id: s for s in summarize(evaluate_worlds(worlds))}
    for claim in ("P4", "R3", "R5"):
        assert (summaries[claim].worlds, summaries[claim].not_applicable) == (1, 1), claim
        assert "first p0.s1: needs C(disturbed-plain-nnc) (diverged)" in summaries[claim].note
    p1 = summaries["P1"]  # zero errors track, in both worlds
    assert (p1.reproduced, p1.worlds, p1.not_applicable) == (2, 2, 0)
    assert (p1.low, p1.high) == wilson_interval(2, 2)
    p4 = summaries["P4"]  # 0 / 0: NaN, not reproduced in the world that has its cases
    assert (p4.reproduced, p4.worst_world) == (0, "p0.s0")
    assert math.isnan(p4.worst_check.measured) and p4.worst_check.margin == -math.inf


def test_the_worst_world_is_the_one_whose_check_is_closest_to_failing() -> None:
    worlds = []
    for sample, error in enumerate((0.001, 0.004, 0.002)):  # m, against 0.005
        cases = paper_cases(0.0)
        cases["disturbed-neural-nnc"].signals["e"][:, 0] = error
        found = {i: claim_case(case) for i, case in cases.items()}
        worlds.append(World(f"p0.s{sample}", 0, sample, found))
    p6 = next(s for s in summarize(evaluate_worlds(worlds)) if s.id == "P6")
    assert (p6.reproduced, p6.worlds, p6.worst_world) == (3, 3, "p0.s1")
    assert p6.worst_check.what == "mean e_pos of C(disturbed-neural-nnc), m"
    assert p6.worst_check.measured == pytest.approx(0.004, rel=1e-12)
    assert p6.worst_check.margin == pytest.approx((0.005 - 0.004) / 0.005, rel=1e-9)


def test_a_signal_neither_kept_nor_summed_up_makes_its_claims_not_applicable() -> None:
    """A case without claim quantities (a plain run) and without P_hat_v: P7 says which."""
    cases = paper_cases(0.0)
    case = cases["disturbed-neural-ctc"]
    case.signals = {k: v for k, v in case.signals.items() if k != "P_hat_v"}
    p7 = next(r for r in evaluate_claims(cases) if r.id == "P7")
    assert p7.outcome == NOT_APPLICABLE
    assert p7.note == "needs the signal P_hat_v, which the run did not keep"


def test_k_of_n_per_point_equals_the_claims_of_each_world(study_run: Path) -> None:
    run = open_store(study_run.parent).run(str(study_run))
    table = run.study_table()
    bounds = {
        case_id.split(".", 1)[1]: bound
        for case_id, bound in zip(table["case_id"], table["simulation.divergence_bound"])
    }
    diverging = {world for world, bound in bounds.items() if bound == 0.5}
    assert 0 < len(diverging) < 6  # the seed draws both kinds of world
    per_world = {world: run.claims(run.world_records(world)[1]) for world in run.worlds()}
    summaries = run.claims()
    assert [(s.point, s.id) for s in summaries] == [
        (point, r.id) for point in (0, 1) for r in per_world["p0.s0"]
    ]
    for s in summaries:
        worlds = [w for w in per_world if w.startswith(f"p{s.point}.")]
        outcomes = {w: next(r for r in per_world[w] if r.id == s.id).outcome for w in worlds}
        assert {w for w, o in outcomes.items() if o == NOT_APPLICABLE} == diverging & set(worlds)
        evaluable = len(worlds) - len(diverging & set(worlds))
        k = sum(o == REPRODUCED for o in outcomes.values())
        assert (s.reproduced, s.worlds, s.not_applicable) == (k, evaluable, 3 - evaluable)
        if evaluable:
            ci = binomtest(k, evaluable).proportion_ci(method="wilson")
            assert (s.low, s.high) == pytest.approx((ci.low, ci.high), rel=1e-12)
            margins = {
                w: next(r for r in per_world[w] if r.id == s.id).worst_check().margin
                for w in worlds
                if w not in diverging
            }
            assert s.worst_check.margin == min(margins.values())
            assert margins[s.worst_world] == s.worst_check.margin


def test_the_table_alone_gives_the_claims_of_every_signal(
    study_run: Path, every_signal_run: Path
) -> None:
    """Claims from the `/study` table of the default store equal the claims computed now
    from every signal of the same study's cases (their kept quantities set aside)."""
    from_table = open_store(study_run.parent).run(str(study_run)).world_claims()
    full = open_store(every_signal_run.parent).run(str(every_signal_run))
    got: dict[str, list[ClaimResult]] = {}
    for item in from_table:
        got.setdefault(item.world, []).append(item.result)
    for world in full.worlds():
        records = full.world_records(world)[1]
        for record in records.values():
            del record.attrs[QUANTITIES_ATTRIBUTE]  # computed from the signals instead
        same_results(got[world], evaluate_claims(records))
    assert any(r.outcome != NOT_APPLICABLE for r in got["p0.s0"] + got["p1.s1"])
    with h5py.File(study_run) as a, h5py.File(every_signal_run) as b:
        for name in QUANTITIES:
            np.testing.assert_array_equal(a["study"][f"claim_{name}"], b["study"][f"claim_{name}"])


def test_one_world_reads_its_kept_quantities_not_only_its_kept_signals(study_run: Path) -> None:
    run = open_store(study_run.parent).run(str(study_run))
    world = next(w for w in run.worlds() if w.startswith("p1."))
    done = panc_here("claims", str(study_run), "--world", world, "--format", "json")
    assert done.returncode == 0, done.stderr
    shown = {claim["id"]: claim for claim in json.loads(done.stdout)}
    from_table = [item.result for item in run.world_claims() if item.world == world]
    for result in from_table:  # P7 needs P_hat_v, which this study did not keep
        assert shown[result.id]["outcome"] == result.outcome
        assert [c["measured"] for c in shown[result.id]["checks"]] == [
            None if not math.isfinite(c.measured) else c.measured for c in result.checks
        ]


def test_panc_claims_prints_each_point_in_80_columns_and_as_data(
    study_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    shown = panc_here("claims", str(study_run))
    assert shown.returncode == 0, shown.stderr
    assert "a study of 6 worlds: each claim over its worlds" in shown.stderr
    lines = shown.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80
    said = " ".join(shown.stdout.split())
    assert "point 1: controllers.tnc.Ks = [30.0, 12.0]" in said
    assert "id kind k / N 95 % interval n/a" in said
    summaries = open_store(study_run.parent).run(str(study_run)).claims()
    done = panc_here("claims", str(study_run), "--format", "json")
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert len(rows) == len(summaries) == 2 * 13
    for row, s in zip(rows, summaries):
        assert (row["point"], row["id"], row["reproduced"], row["worlds"]) == (
            s.point,
            s.id,
            s.reproduced,
            s.worlds,
        )
        assert f"{s.id}  {s.kind}" in shown.stdout
        if s.worst_check is not None:
            assert row["worst"]["world"] == s.worst_world
            assert row["wilson_95"] == [s.low, s.high]
    done = panc_here("claims", str(study_run), "--format", "csv")
    assert done.returncode == 0, done.stderr
    header, *body = done.stdout.splitlines()
    assert header.startswith("point,id,kind,reproduced,worlds,not_applicable,share,wilson_low")
    assert header.endswith(",note,context,controllers.tnc.Ks")  # the swept values last
    assert len(body) == 26
    assert [line.endswith(',"[20.0, 12.0]"') for line in (body[0], body[-1])] == [True, False]
    assert body[-1].endswith(',"[30.0, 12.0]"')
    assert [row["sweep"] for row in rows[:: len(rows) - 1]] == [
        {"controllers.tnc.Ks": [20.0, 12.0]},
        {"controllers.tnc.Ks": [30.0, 12.0]},
    ]


def test_the_long_table_has_a_row_per_world_and_claim(study_run: Path) -> None:
    run = open_store(study_run.parent).run(str(study_run))
    frame = run.world_claims_frame()
    assert len(frame) == 6 * 13
    assert list(frame.columns[:6]) == ["world", "point", "sample", "claim", "kind", "outcome"]
    reproduced = frame[frame.outcome == REPRODUCED].groupby(["point", "claim"]).size()
    for s in run.claims():
        assert reproduced.get((s.point, s.id), 0) == s.reproduced


def test_a_table_without_claim_quantities_is_refused_but_one_world_still_works(
    study_run: Path, tmp_path: Path
) -> None:
    """A study written without claim quantities (as the runner wrote before it kept
    them): its case table and study table lack their columns. The claims over its worlds
    are refused with what to do; one world's claims are computed from the signals it kept
    (P7 needs P_hat_v, which it did not keep)."""
    old = tmp_path / study_run.name
    shutil.copy(study_run, old)
    with h5py.File(old, "r+") as file:
        # /study: claim_<quantity> and claim_options; /cases: claim_quantities, claim_options
        for table in file["study"], file["cases"]:
            columns = json.loads(table.attrs["columns"])
            kept = [c for c in columns if not c.startswith("claim_")]
            assert len(kept) < len(columns)
            for column in set(columns) - set(kept):
                del table[column]
            table.attrs["columns"] = json.dumps(kept)
    refused = panc_here("claims", str(old))
    assert refused.returncode == 2, refused.stderr
    assert "has no claim quantities" in refused.stderr and "--world" in refused.stderr
    table = open_store(study_run.parent).run(str(study_run)).study_table()
    ok = next(
        case_id.split(".", 1)[1]
        for case_id, bound in zip(table["case_id"], table["simulation.divergence_bound"])
        if bound == 1000.0
    )
    done = panc_here("claims", str(old), "--world", ok, "--format", "json")
    assert done.returncode == 0, done.stderr
    shown = {claim["id"]: claim for claim in json.loads(done.stdout)}
    assert shown["P7"]["note"] == "needs the signal P_hat_v, which the run did not keep"
    assert shown["P1"]["outcome"] != NOT_APPLICABLE
