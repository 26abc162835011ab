"""Studies (docs/studies.md): worlds from the experiment file, their draws, what a study
run stores, and the table that queries and the API read."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, write_run
from test_reliability_crash import assert_same_case

from panc_cli import open_store
from panc_cli.config import ConfigError, parse_experiment
from panc_cli.keypaths import flat
from panc_cli.signals import SIGNALS
from panc_cli.store import PARTIAL, ResultsFile
from panc_cli.study.expand import WorldCase
from panc_cli.study.spec import STUDY_STORE
from panc_cli.study.table import columns

# The issue's example, on the paper's twelve cases.
ISSUE_STUDY = """\
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
    disturbance.f_s: [[1.5, 1.5], [3.0, 3.0]]
  samples: 100
  seed: 2026
  vary:
    robot.q0: {uniform: {low: [0.0, -0.5, 0.5], high: [0.4, -0.1, 1.5]}}
    robot.mass: {normal: {mean: 22.9644, std: 2.3}}
    disturbance.d_v.offset: {uniform: {low: [0.3, 0.6], high: [0.7, 1.0]}}
  store: [e, e_c, tau, H_hat]
"""

# A small study: two cases, two sweep points, three samples, one second each.
SMALL = """\
name: small
simulation: {duration: 1.0}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
  samples: 3
  seed: 7
  vary:
    robot.q0: {uniform: {low: [0.0, -0.5, 0.5], high: [0.4, -0.1, 1.5]}}
    robot.mass: {normal: {mean: 22.9644, std: 2.3, truncated: [20.0, 26.0]}}
"""


def study(text: str, sets: tuple[str, ...] = ()) -> list[WorldCase]:
    cases = parse_experiment(text, "study.yaml", sets).cases
    assert all(isinstance(case, WorldCase) for case in cases)
    return list(cases)  # type: ignore[arg-type]


def worlds(cases: list[WorldCase]) -> dict[str, dict[str, object]]:
    """The values of each world, by world id (`p0.s00`), checked equal over its cases."""
    found: dict[str, dict[str, object]] = {}
    for case in cases:
        world = case.case_id.split(".", 1)[1]
        assert found.setdefault(world, case.world.values) == case.world.values, case.case_id
    return found


def test_the_issue_study_gives_every_case_in_every_world() -> None:
    text = Path(__file__).parent.parent.joinpath("experiments.yaml").read_text() + ISSUE_STUDY
    cases = study(text)
    assert len(cases) == 12 * 4 * 100
    assert cases[0].case_id == "nominal-plain-ctc.p0.s00"
    assert cases[-1].case_id == "disturbed-neural-tnc.p3.s99"
    found = worlds(cases)  # common random numbers: one world's draws for all its cases
    assert len(found) == 400
    last = cases[-1]
    assert last.world.point == 3 and last.world.sample == 99 and last.world.index == 399
    assert last.parameters.controllers.tnc.Ks == (30.0, 12.0)
    assert last.parameters.disturbance.f_s == (3.0, 3.0)
    assert last.parameters.robot.mass == last.world.values["robot.mass"]
    assert list(last.parameters.robot.q0) == last.world.values["robot.q0"]
    assert last.world.store == ("e", "e_c", "tau", "H_hat")
    q0 = np.array([c.world.values["robot.q0"] for c in cases])
    assert np.all(q0 >= [0.0, -0.5, 0.5]) and np.all(q0 <= [0.4, -0.1, 1.5])
    masses = np.array([v["robot.mass"] for v in found.values()])
    assert abs(masses.mean() - 22.9644) < 3 * 2.3 / np.sqrt(400)  # a real normal
    assert 1.8 < masses.std() < 2.8


def test_more_samples_points_or_draws_leave_each_world_as_it_was() -> None:
    before = worlds(study(SMALL))
    more_samples = worlds(study(SMALL, ("study.samples=5",)))
    assert {world: more_samples[world] for world in before} == before
    more_points = worlds(
        study(SMALL, ("study.sweep={controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0], [9, 9]]}",))
    )
    for world, values in before.items():
        assert more_points[world] == values
    more_draws = worlds(
        study(SMALL, ("study.vary.robot.inertia={uniform: {low: 0.4, high: 0.5}}",))
    )
    for world, values in before.items():
        assert {k: v for k, v in more_draws[world].items() if k != "robot.inertia"} == values
    other_seed = worlds(study(SMALL, ("study.seed=8",)))
    assert other_seed["p0.s0"]["robot.mass"] != before["p0.s0"]["robot.mass"]
    again = worlds(study(SMALL))
    assert again == before  # the same file draws the same numbers


def test_distributions_take_the_parameters_shape() -> None:
    draws = (
        "study.vary={robot.q0: {uniform: {low: 0.0, high: 0.1}}, "
        "robot.mass: {lognormal: {mean: 3.0, sigma: 0.1}}, "
        "robot.v0: {normal: {mean: [0.1, 0.0], std: 0.0}}, "
        "disturbance.f_s: {normal: {mean: 1.5, std: 1.0, truncated: [[1.0, 1.4], [2.0, 1.6]]}}, "
        "controllers.knc.network.layout: {choice: [diagonal, grid]}}"
    )
    cases = study(SMALL, (draws, "study.samples=60", "controllers.knc.network.neurons=25"))
    values = list(worlds(cases).values())
    q0 = np.array([v["robot.q0"] for v in values])
    assert q0.shape == (120, 3) and np.all((q0 >= 0) & (q0 <= 0.1))
    assert len(np.unique(q0[:, 0])) == 120  # each component drawn, not one repeated
    mass = np.array([v["robot.mass"] for v in values])
    assert np.all(mass > 0) and abs(np.median(np.log(mass)) - 3.0) < 0.05
    assert all(v["robot.v0"] == [0.1, 0.0] for v in values)  # std 0: the mean
    f_s = np.array([v["disturbance.f_s"] for v in values])
    assert np.all((f_s >= [1.0, 1.4]) & (f_s <= [2.0, 1.6]))
    layouts = [v["controllers.knc.network.layout"] for v in values]
    assert set(layouts) == {"diagonal", "grid"}
    assert {c.parameters.controllers.knc.network.layout for c in cases} == {"diagonal", "grid"}


def test_a_swept_mapping_is_merged_over_the_section() -> None:
    cases = study(SMALL, ("study.vary={}", "study.sweep={robot: [{mass: 30.0}]}"))
    assert {c.parameters.robot.mass for c in cases} == {30.0}
    assert {c.parameters.robot.q0 for c in cases} == {(0.2, -0.3, 1.0471975511965976)}


REFUSALS = [
    ("study.sweep={controllers.tnc.Kz: [[1, 2]]}", 'study.sweep."controllers.tnc.Kz"', "Ks"),
    ("study.vary={robot.mas: {uniform: {low: 1, high: 2}}}", '"robot.mas"', 'did you mean "mass"'),
    ("study.vary={robts.mass: {uniform: {low: 1, high: 2}}}", '"robts.mass"', "robot"),
    ("study.vary={robot.mass: {uniform: {low: 3, high: 2}}}", "uniform", "low <= high"),
    ("study.vary={robot.mass: {normal: {mean: 3, std: -2}}}", "normal", "std >= 0"),
    ("study.vary={robot.mass: {lognormal: {mean: 3, sigma: -1}}}", "lognormal", "sigma >= 0"),
    ("study.vary={robot.mass: {normal: {mean: 3, std: 1, truncated: [4, 2]}}}", "", "low < high"),
    ("study.vary={robot.q0: {uniform: {low: [0, 0], high: [1, 1]}}}", "", "one or 3 numbers"),
    ("study.vary={robot.mass: {uniform: {low: [0, 0], high: [1, 1]}}}", "", "one number"),
    ("study.vary={robot.mass: {uniform: {low: [1, 2, 3], high: [4, 5]}}}", "", "same"),
    ("study.vary={robot.mass: {normal: {mean: 1, std: 2}}}", "gives robot.mass = -", "truncated"),
    ("study.vary={robot.mass: {}}", '"robot.mass"', "exactly one of"),
    ("study.vary={robot.mass: {choice: []}}", "choice", "at least 1"),
    ("study.vary={robot.mass: {uniform: {low: 1, high: 2}, choice: [1]}}", "", "exactly one"),
    ("study.vary={controllers.knc.network.layout: {uniform: {low: 0, high: 1}}}", "", "choice"),
    ("study.vary={controllers.knc.network.layout: {choice: [diagonl]}}", "layout", "grid"),
    ("study.vary={robot.mass: {gaussian: {mean: 1, std: 1}}}", "gaussian", "normal"),
    ("study.sweep={robot.inertia: [0.5, -1]}", "point 1 gives robot.inertia = -1", "than 0"),
    ("study.sweep={robot.mass: []}", "robot.mass", "at least 1"),
    ("study.sweep={robot.mass: [20]}", "overlaps study.vary robot.mass", "once"),
    ("study.sweep={robot: [{mass: 20}]}", "overlaps study.vary robot.q0", "once"),
    ("study.sweep={simulation.duration: [0.0001]}", "point 0", "longer than duration"),
    ("study.sweep={trajectory.radius: [2]}", "no parameter radius", "amplitude"),
    ("study.samples=0", "study.samples", "greater than or equal to 1"),
    ("study.seed=-1", "study.seed", "greater than or equal to 0"),
    ("study.seed=1.5", "study.seed", "integer"),
    ("study.store=[e, x]", "study.store", "'e_c'"),
    ("study.store=[e, e]", "study.store", "once"),
    ("study.stor=[e]", "study.stor", 'did you mean "store"'),
]


@pytest.mark.parametrize(("given", "where", "fix"), REFUSALS)
def test_a_bad_study_is_refused_with_where_and_a_fix(given: str, where: str, fix: str) -> None:
    with pytest.raises(ConfigError) as refused:
        parse_experiment(SMALL, "study.yaml", (given,))
    text = str(refused.value)
    assert where in text and fix in text, text


# A truncated normal whose bounds hold no probability a float64 can hold: scipy drew inf
# (or failed with "Domain error"); refused from the definition, at its key path.
NO_MASS = {
    "std: 1e-300, truncated: [22.97, 23.0]": "lies 5.6e+297 standard deviations from the mean",
    "std: 1e-10, truncated: [30.0, 40.0]": "lies 7.04e+10 standard deviations from the mean",
    "std: 1.0, truncated: [62.0, 63.0]": "lies 39 standard deviations from the mean",
}


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("normal", list(NO_MASS))
def test_a_truncated_normal_without_probability_is_refused(
    normal: str, command: str, tmp_path: Path
) -> None:
    experiments = tmp_path / "study.yaml"
    experiments.write_text(SMALL.replace("std: 2.3, truncated: [20.0, 26.0]", normal))
    results = tmp_path / "results"
    args = ["--results-dir", str(results)] if command == "run" else []
    refused = panc_here(command, str(experiments), *args)
    assert refused.returncode == 2, refused.stderr
    assert (
        f'study.yaml:11:18: study.vary."robot.mass".normal: truncated: [low, high] '
        f"{NO_MASS[normal]}: the normal has no probability there that a float64 can hold; "
        "widen the bounds, bring the mean nearer or raise std"
    ) in refused.stderr
    assert "Traceback" not in refused.stderr and refused.stdout == ""
    assert not results.exists()


def test_a_far_but_representable_tail_is_drawn() -> None:
    """38 std beyond the mean the normal still has 2.9e-316 to draw from: kept."""
    text = SMALL.replace("std: 2.3, truncated: [20.0, 26.0]", "std: 1.0, truncated: [61, 62]")
    masses = [case.world.values["robot.mass"] for case in study(text)]
    assert all(61.0 <= mass <= 62.0 for mass in masses)


def test_a_refusal_in_the_file_names_its_line(tmp_path: Path) -> None:
    text = SMALL.replace("std: 2.3, truncated: [20.0, 26.0]", "std: -2.3")
    experiments = tmp_path / "study.yaml"
    experiments.write_text(text)
    refused = panc_here("run", str(experiments), "--results-dir", str(tmp_path / "results"))
    assert refused.returncode == 2
    assert 'study.yaml:11:18: study.vary."robot.mass".normal: std is negative' in refused.stderr
    assert "Traceback" not in refused.stderr
    assert not (tmp_path / "results").exists()  # nothing written


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_run(parse_experiment(SMALL, "small.yaml"), tmp_path_factory.mktemp("small"))


def test_a_study_run_stores_its_signals_worlds_and_table(small_run: Path) -> None:
    experiment = parse_experiment(SMALL, "small.yaml")
    with h5py.File(small_run) as file:
        cases = file["cases"]
        ids = cases["case_id"].asstr()[()].tolist()
        assert ids == [c.case_id for c in experiment.cases]  # in the order written
        at = ids.index("disturbed-neural-tnc.p1.s2")
        grid = file["grids"][str(cases["grid"][at])]
        kept = {s.name for s in SIGNALS if s.name in grid}
        assert kept == set(STUDY_STORE)
        assert grid["case"].asstr()[cases["grid_row"][at]] == "disturbed-neural-tnc.p1.s2"
        assert (
            cases["study_case"].asstr()[at],
            cases["study_point"][at],
            cases["study_sample"][at],
        ) == ("disturbed-neural-tnc", 1, 2)
        assert cases["study_world"][at] == 5
        case = next(c for c in experiment.cases if c.case_id == "disturbed-neural-tnc.p1.s2")
        assert json.loads(cases["study_values"].asstr()[at]) == case.world.values
    absent = panc_here(
        "query", "signal", str(small_run), "--case", "disturbed-neural-tnc.p1.s2", "--signal", "s"
    )
    assert absent.returncode == 2
    assert "signal 's' was not kept for case disturbed-neural-tnc.p1.s2" in absent.stderr
    with h5py.File(small_run) as file:
        cases, table = file["cases"], file["study"]
        ids = cases["case_id"].asstr()[()].tolist()
        metrics = json.loads(cases.attrs["metrics"])
        assert metrics and all(name in cases for name in metrics)
        assert table["case_id"].asstr()[()].tolist() == [c.case_id for c in experiment.cases]
        assert json.loads(table.attrs["points"]) == [
            {"controllers.tnc.Ks": [20.0, 12.0]},
            {"controllers.tnc.Ks": [30.0, 12.0]},
        ]
        assert json.loads(table.attrs["definition"])["seed"] == 7
        for index, case in enumerate(experiment.cases):
            at = ids.index(case.case_id)
            assert table["robot.q0[2]"][index] == case.world.values["robot.q0"][2]
            assert table["robot.mass"][index] == case.parameters.robot.mass
            assert table["point"][index] == case.world.point
            assert table["status"].asstr()[index] == cases["status"].asstr()[at]
            for name in metrics:
                value = cases[name][at]
                assert table[name][index] == value or np.isnan(value), name


def test_the_metrics_of_a_study_come_from_its_table_and_match_its_groups(
    small_run: Path,
) -> None:
    run = open_store(small_run.parent).run(str(small_run))
    assert run.is_study
    with ResultsFile(small_run) as results:
        for case in run.cases():
            assert case.metrics == pytest.approx(results.metrics(case.id), nan_ok=True)
            assert case.attrs["config_json"]  # from /configs, read when asked
    heavy = run.cases(torque="tnc")
    assert [c.id for c in heavy] == [c.id for c in run.cases() if c.id.startswith("disturbed-ne")][
        1::2
    ]


def test_where_compares_numbers(small_run: Path) -> None:
    def ids(*where: str) -> list[str]:
        done = panc_here(
            "query",
            "metrics",
            str(small_run),
            "--format",
            "json",
            *(a for w in where for a in ("--where", w)),
        )
        assert done.returncode == 0, done.stderr
        return [row["case_id"] for row in json.loads(done.stdout)]

    run = open_store(small_run.parent).run(str(small_run))
    heavy = [c.id for c in run.cases() if c.value("robot.mass") > 23]
    assert 0 < len(heavy) < 12
    assert ids("robot.mass>23") == heavy
    assert ids("sample<1", "point==1") == [
        "disturbed-neural-ctc.p1.s0",
        "disturbed-neural-tnc.p1.s0",
    ]
    assert ids("torque=tnc", "robot.q0[2]>=0.5") == [c for c in ids("torque=tnc")]
    tail = {c.id: c.metrics["rms_e_pos_tail"] for c in run.cases()}
    assert ids("rms_e_pos_tail<0.1") == [k for k, v in tail.items() if v < 0.1]
    refused = panc_here("query", "metrics", str(small_run), "--where", "robot.mas>1")
    assert refused.returncode == 2 and "robot.mass" in refused.stderr
    refused = panc_here("query", "metrics", str(small_run), "--where", "sample<one")
    assert refused.returncode == 2 and "compares numbers" in refused.stderr


def test_query_study_gives_quantiles_per_point_and_case(
    small_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    done = panc_here("query", "study", str(small_run), "-m", "effort", "--format", "json")
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)
    assert [(r["point"], r["case"]) for r in rows] == [
        (0, "disturbed-neural-ctc"),
        (0, "disturbed-neural-tnc"),
        (1, "disturbed-neural-ctc"),
        (1, "disturbed-neural-tnc"),
    ]
    run = open_store(small_run.parent).run(str(small_run))
    for row in rows:
        chosen = [c for c in run.cases(case=row["case"]) if c.value("point") == row["point"]]
        effort = np.array([c.metrics["effort"] for c in chosen])
        assert row["worlds"] == 3 and row["missing"] == 0
        assert row["median"] == np.median(effort)
        assert row["q05"] == np.quantile(effort, 0.05)
        assert row["q95"] == np.quantile(effort, 0.95)
        assert row["worst"] == effort.max()
        assert f"{row['case']}.{row['worst_world']}" == chosen[int(np.argmax(effort))].id
    monkeypatch.setenv("COLUMNS", "80")
    shown = panc_here("query", "study", str(small_run))
    assert shown.returncode == 0, shown.stderr
    assert "rms_e_pos_tail" in shown.stdout and "point 1: controllers.tnc.Ks = [30.0, 12.0]" in (
        " ".join(shown.stdout.split())
    )
    assert max(len(line) for line in shown.stdout.splitlines()) <= 80
    unknown = panc_here("query", "study", str(small_run), "-m", "nope")
    assert unknown.returncode == 2 and "rms_e_pos_tail" in unknown.stderr


def test_the_api_gives_the_study_as_a_frame_and_a_dataset(small_run: Path) -> None:
    run = open_store(small_run.parent).run(str(small_run))
    frame = run.study_frame()
    assert len(frame) == 12 and frame.loc["disturbed-neural-ctc.p0.s1", "sample"] == 1
    assert frame["robot.mass"].between(20.0, 26.0).all()
    dataset = run.study_dataset()
    assert dict(dataset.sizes) == {"point": 2, "sample": 3, "case": 2}
    tail = dataset["rms_e_pos_tail"].sel(point=1, sample=2, case="disturbed-neural-tnc")
    assert tail.item() == run.case("disturbed-neural-tnc.p1.s2").metrics["rms_e_pos_tail"]
    # the world's draws are the same for both cases of a world
    mass = dataset["robot.mass"]
    np.testing.assert_array_equal(mass.isel(case=0), mass.isel(case=1))


def test_the_claims_of_a_study_are_those_of_one_world(small_run: Path) -> None:
    done = panc_here("claims", str(small_run), "--world", "p1.s2", "--format", "json")
    assert done.returncode == 0, done.stderr
    assert "a study of 6 worlds: the claims of world p1.s2" in done.stderr
    p7 = next(claim for claim in json.loads(done.stdout) if claim["id"] == "P7")
    # P_hat_v is not in the default store, but its tail means were kept when recorded
    assert p7["outcome"] in ("reproduced", "not reproduced") and len(p7["checks"]) == 1
    run = open_store(small_run.parent).run(str(small_run))
    world, records = run.world_records("p1.s2")
    assert world == "p1.s2" and sorted(records) == ["disturbed-neural-ctc", "disturbed-neural-tnc"]
    with ResultsFile(small_run) as results:
        e = results.signal("disturbed-neural-tnc.p1.s2", "e")[1]
    np.testing.assert_array_equal(records["disturbed-neural-tnc"].signals["e"], e)
    assert run.world_records()[0] == "p0.s0"
    refused = panc_here("claims", str(small_run), "--world", "p9.s0")
    assert refused.returncode == 2 and "p0.s0" in refused.stderr


def test_the_report_of_a_study_that_kept_few_signals_shows_every_world_and_no_figure(
    small_run: Path, tmp_path: Path
) -> None:
    """The study's own section reads its table; the paper figures of its world need every
    signal, which the default store does not keep: the report says so, and how to rerun
    that world with them."""
    done = panc_here("report", str(small_run), "--format", "html", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    html = (tmp_path / "report.html").read_text()
    said = " ".join(html.split())
    assert "The figures of world p0.s0 are not drawn" in said
    assert "did not keep q_measured, z_tilde, v_ref, sigma," in said
    assert (
        "panc run small.yaml --only &#x27;*.p0.s0&#x27; --set "
        "&#x27;study.store=[q, q_measured, q_r," in said
    )
    assert 'id="study"' in html and "fig-study-rms-e-pos-tail" in html
    assert "fig-xy-" not in html  # no figure of the world
    refused = panc_here("report", str(small_run), "--world", "p5.s0")
    assert refused.returncode == 2 and "p1.s2" in refused.stderr


def test_a_study_of_one_world_equals_the_plain_run_bit_for_bit(tmp_path: Path) -> None:
    every = "[" + ", ".join(s.name for s in SIGNALS) + "]"
    experiment = parse_experiment(SMALL, "small.yaml", ("study.samples=1", f"study.store={every}"))
    values = next(c.world.values for c in experiment.cases if c.world.point == 1)
    sets = tuple(f"{path}={json.dumps(value)}" for path, value in values.items())
    plain_text = SMALL[: SMALL.index("study:")]
    plain = parse_experiment(plain_text, "plain.yaml", sets)
    world_run = write_run(experiment, tmp_path / "study")
    plain_run = write_run(plain, tmp_path / "plain")
    with ResultsFile(world_run) as got, ResultsFile(plain_run) as want:
        for case in plain.cases:
            study_id = f"{case.case_id}.p1.s0"
            assert got.signal_names(study_id) == want.signal_names(case.case_id)
            for name in want.signal_names(case.case_id):
                np.testing.assert_array_equal(
                    got.signal(study_id, name)[1], want.signal(case.case_id, name)[1]
                )
            assert got.metrics(study_id) == pytest.approx(
                want.metrics(case.case_id), rel=0, abs=0, nan_ok=True
            )


STUDY_TO_KILL = """\
name: killed
simulation: {duration: 1.0, record_every: 10}
grid: {scenario: [nominal, disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    simulation.record_every: [10, 11, 12, 13]
  samples: 2
  seed: 3
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}
"""
# `panc run` that kills itself (SIGKILL) when it starts writing its N-th case, or its
# study table (N = 0). Its batches are of one case each, so that the kill lands between
# two cases (a batch is written whole or not at all).
KILL_SCRIPT = textwrap.dedent(
    """
    import os, signal, sys
    from panc_cli import runner, store
    from panc_cli.cli import main
    target, written = int(sys.argv[1]), []
    runner.MAX_BATCH = 1
    write_batch, write_table = store.RunWriter.write_batch, store.RunWriter.write_table
    def batch(self, cases):
        written.extend(cases)
        if len(written) == target:
            os.kill(os.getpid(), signal.SIGKILL)
        return write_batch(self, cases)
    def table(self, *args):
        if target == 0:
            os.kill(os.getpid(), signal.SIGKILL)
        return write_table(self, *args)
    store.RunWriter.write_batch, store.RunWriter.write_table = batch, table
    sys.argv = ["panc", "run", *sys.argv[2:]]
    main()
    """
)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """STUDY_TO_KILL's experiment file and its run without a kill, made once for both
    kills: each kill runs the same file and is compared with the same reference."""
    folder = tmp_path_factory.mktemp("killed")
    experiments = folder / "killed.yaml"
    experiments.write_text(STUDY_TO_KILL)
    return experiments, write_run(
        parse_experiment(STUDY_TO_KILL, str(experiments)), folder / "ref"
    )


@pytest.mark.parametrize("target", [11, 0])
def test_a_killed_study_resumes_to_the_uninterrupted_results(
    tmp_path: Path, target: int, uninterrupted: tuple[Path, Path]
) -> None:
    experiments, reference = uninterrupted
    results_dir = tmp_path / "results"
    killed = subprocess.run(
        [
            sys.executable,
            "-c",
            KILL_SCRIPT,
            str(target),
            str(experiments),
            "--results-dir",
            str(results_dir),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    (partial,) = results_dir.glob(f"*{PARTIAL}")
    with h5py.File(partial) as file:
        assert "study" not in file  # the table is written as the run completes
    with ResultsFile(partial) as file:
        assert len(file.case_ids()) == (target - 1 if target else 32)
    resumed = panc_here(
        "run", str(experiments), "--results-dir", str(results_dir), "--resume", str(partial)
    )
    assert resumed.returncode == 0, resumed.stderr
    with ResultsFile(Path(resumed.stdout.strip())) as got, ResultsFile(reference) as want:
        assert got.case_ids() == want.case_ids()
        for case_id in want.case_ids():
            assert_same_case(got, want, case_id)
        table_got, _ = got.table("study")  # type: ignore[misc]
        table_want, _ = want.table("study")  # type: ignore[misc]
        assert list(table_got) == list(table_want)
        assert "claim_mean_e_pos" in table_want and "claim_options" in table_want
        for column, values in table_want.items():
            if column != "wall_time_s":
                np.testing.assert_array_equal(table_got[column], values, err_msg=column)


def test_validate_tells_a_studys_size_before_it_runs(tmp_path: Path) -> None:
    experiments = tmp_path / "study.yaml"
    text = Path(__file__).parent.parent.joinpath("experiments.yaml").read_text() + ISSUE_STUDY
    experiments.write_text(text)
    done = panc_here("validate", str(experiments))
    assert done.returncode == 0, done.stderr
    said = " ".join(done.stdout.split())
    assert "a study of 400 worlds (4 sweep points x 100 samples), 12 cases in each: 4,800" in said
    assert f"{4800 * 125664:,} robot-steps: about" in said
    assert "results about" in said and "GB" in said
    assert "signals kept: e, e_c, tau, H_hat" in said
    rows = 125664 // 10 + 2  # every 10th step of 40 pi / 1 ms, and the last
    assert f"memory: up to {rows:,} recorded rows a case ({rows * 48 * 8 / 1e6:.3g} MB" in said
    assert done.stdout.count("\n") < 30  # the file's cases, not every run


def test_a_value_swept_over_two_forms_keeps_both_in_the_table() -> None:
    """`robot.v0` swept over [[0.1, 0.0], reference]: numbers in robot.v0[0] and [1]
    (NaN where the point says reference), the text in robot.v0 ("" where it is numbers)."""
    rows = [
        {"case_id": "a", **flat({"robot.v0": [0.1, 0.0]}, components=True)},
        {"case_id": "b", **flat({"robot.v0": "reference"}, components=True)},
    ]
    table, _ = columns(rows)
    np.testing.assert_array_equal(table["robot.v0[0]"], [0.1, np.nan])
    np.testing.assert_array_equal(table["robot.v0[1]"], [0.0, np.nan])
    assert table["robot.v0"].tolist() == ["", "reference"]
