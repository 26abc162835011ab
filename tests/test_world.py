"""The world id (panc_cli/study/world.py): made and read in one place, and the same text in
every frame, dataset and command of a study run (docs/studies.md)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, short_text
from hypothesis import given
from hypothesis import strategies as st

from panc_cli import open_store
from panc_cli.study.world import parse_world, split_world_case_id, world_case_id, world_id

# The paper's twelve cases over 1 s in 2 sweep points x 11 samples: sample ids padded
# to two digits (s00 ... s10).
STUDY = """
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
  samples: 11
  seed: 3
  vary:
    robot.mass: {uniform: {low: 21.0, high: 25.0}}
    robot.q0: {uniform: {low: [0.0, -0.5, 0.5], high: [0.4, -0.1, 1.5]}}
"""
WORLDS = [f"p{point}.s{sample:02d}" for point in range(2) for sample in range(11)]


@st.composite
def worlds(draw: st.DrawFn) -> tuple[int, int, int, int]:
    """A study's size (points, samples) and one of its worlds (point, sample)."""
    points = draw(st.integers(1, 10_000))
    samples = draw(st.integers(1, 10_000))
    return draw(st.integers(0, points - 1)), draw(st.integers(0, samples - 1)), points, samples


@given(worlds(), worlds())
def test_a_world_id_reads_back_and_sorts_as_the_worlds_do(
    one: tuple[int, int, int, int], other: tuple[int, int, int, int]
) -> None:
    point, sample, points, samples = one
    made = world_id(point, sample, points, samples)
    assert parse_world(made) == (point, sample)
    case, world = split_world_case_id(world_case_id("disturbed-neural-tnc", made))
    assert (case, world) == ("disturbed-neural-tnc", made)
    # two worlds of one study: the ids sort as (point, sample) does
    point_b, sample_b = other[0] % points, other[1] % samples
    made_b = world_id(point_b, sample_b, points, samples)
    assert (made < made_b) == ((point, sample) < (point_b, sample_b))


def test_the_ids_are_padded_to_the_studys_largest_numbers() -> None:
    assert world_id(1, 17, 2, 100) == "p1.s17"
    assert world_id(1, 7, 2, 100) == "p1.s07"
    assert world_id(3, 7, 11, 1000) == "p03.s007"
    assert world_id(0, 0, 1, 1) == "p0.s0"
    assert world_case_id("*", "p0.s017") == "*.p0.s017"


@pytest.mark.parametrize(
    "text", ["", "p0", "p0.s", "p.s0", "0.0", "p0.s0.x", "P0.S0", "p-1.s0", "p0.s0 ", "p0_s0"]
)
def test_text_that_is_not_a_world_id_is_refused_with_its_form(text: str) -> None:
    with pytest.raises(ValueError, match=r"is not a world id: a world is p<point>\.s<sample>"):
        parse_world(text)


@pytest.mark.parametrize(
    "case_id", ["nominal-plain-ctc", ".p0.s0", "nominal-plain-ctc.p0.s0x", "a.b.p0.s0", "a."]
)
def test_a_case_id_without_a_world_is_refused(case_id: str) -> None:
    with pytest.raises(ValueError, match="is not the id of a study's case"):
        split_world_case_id(case_id)


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The study run through the command's entry point (`panc run`)."""
    folder = tmp_path_factory.mktemp("worlds")
    (folder / "study.yaml").write_text(short_text(1.0) + STUDY)
    done = panc_here("run", "study.yaml", "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    (path,) = (folder / "results").glob("*.h5")
    return path


def test_every_frame_and_dataset_gives_the_world_as_its_id(study_run: Path) -> None:
    run = open_store(study_run.parent).run(str(study_run))
    assert run.worlds() == WORLDS
    frame = run.study_frame()
    assert sorted(set(frame["world"])) == WORLDS
    assert frame["point"].dtype == np.int64 and frame["sample"].dtype == np.int64
    for case_id, row in frame.iterrows():
        assert row["world"] == f"p{row['point']}.s{row['sample']:02d}"
        assert case_id == world_case_id(row["case"], row["world"])
    dataset = run.study_dataset()
    assert dataset["world"].dims == ("point", "sample")
    assert dataset["world"].sel(point=1, sample=7).item() == "p1.s07"
    claims = run.world_claims_frame()
    assert list(dict.fromkeys(claims["world"])) == WORLDS
    assert claims["point"].dtype == np.int64 and claims["sample"].dtype == np.int64
    # the README's join: no conversion between the two frames
    starts = frame[frame["case"] == "nominal-neural-tnc"][["world", "robot.q0[1]"]]
    joined = claims[claims["claim"] == "P2"].merge(starts, on="world", validate="one_to_one")
    assert len(joined) == len(WORLDS) and joined["robot.q0[1]"].notna().all()
    assert [s.worst_world for s in run.claims() if s.worst_world is not None]
    assert {s.worst_world for s in run.claims()} - {None} <= set(WORLDS)


def test_every_command_gives_the_world_as_its_id(study_run: Path) -> None:
    done = panc_here("query", "study", str(study_run), "--format", "json")
    assert done.returncode == 0, done.stderr
    assert {row["worst_world"] for row in json.loads(done.stdout)} <= set(WORLDS)
    done = panc_here("claims", str(study_run), "--format", "json")
    assert done.returncode == 0, done.stderr
    worst = {row["worst"]["world"] for row in json.loads(done.stdout) if row["worst"]}
    assert worst and worst <= set(WORLDS)
    done = panc_here(
        "query", "metrics", str(study_run), "--where", "world=p1.s07", "--format", "json"
    )
    assert done.returncode == 0, done.stderr
    chosen = [split_world_case_id(row["case_id"])[1] for row in json.loads(done.stdout)]
    assert chosen == ["p1.s07"] * 12
    # a world padded otherwise is the same world; text that is not a world id is refused
    done = panc_here("claims", str(study_run), "--world", "p1.s7", "--format", "json")
    assert done.returncode == 0, done.stderr
    assert "the claims of world p1.s07" in done.stderr
    refused = panc_here("claims", str(study_run), "--world", "1.7")
    assert refused.returncode == 2
    assert "'1.7' is not a world id: a world is p<point>.s<sample>" in refused.stderr
    assert "p0.s00 ... p1.s10" in refused.stderr and "Traceback" not in refused.stderr


def test_a_study_table_whose_case_id_has_no_world_is_refused_as_damaged(
    study_run: Path, tmp_path: Path
) -> None:
    crafted = tmp_path / study_run.name
    shutil.copy(study_run, crafted)
    with h5py.File(crafted, "r+") as file:
        ids = file["study/case_id"].asstr()[()].tolist()
        ids[3] = "nominal-plain-ctc"
        del file["study/case_id"]
        file["study"].create_dataset("case_id", data=ids, dtype=h5py.string_dtype())
    done = panc_here("query", "metrics", str(crafted))
    assert done.returncode == 2, done.stderr
    assert "the study table is damaged" in done.stderr and "Traceback" not in done.stderr
