"""The Python API round trip: what it returns equals what the results file holds."""

from __future__ import annotations

import math
import re
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import panc_cli as panc
from panc_cli.api import ANALYSIS
from panc_cli.metrics import METRIC_NAMES
from panc_cli.store import ResultsFile


@pytest.fixture
def run(short_run: Path) -> panc.Run:
    return panc.open_store(short_run.parent).latest()


def grid_of(file: h5py.File, case_id: str) -> tuple[str, int]:
    """The name of a case's grid group and its row there, from its row of /cases."""
    table = file["cases"]
    at = [value.decode() for value in table["case_id"][()]].index(case_id)
    return f"grids/{table['grid'][at]}", int(table["grid_row"][at])


def test_store_finds_the_run_by_latest_id_and_path(short_run: Path, run: panc.Run) -> None:
    store = panc.open_store(short_run.parent)
    with ResultsFile(short_run) as results:
        run_id = results.attrs["run_id"]
    assert run.id == run_id == short_run.name[: -len(".h5")]
    assert [r.id for r in store.runs()] == [run_id]
    assert store.run(run_id).path == store.run(short_run).path == short_run
    assert run.attrs["schema"] == "panc-results/2"
    with pytest.raises(panc.ResultsError, match="no such run"):
        store.run("20990101T000000Z-nothing")
    with pytest.raises(panc.ResultsError, match="no runs yet"):
        panc.open_store(short_run.parent / "empty").latest()


def test_cases_filter_with_globs(run: panc.Run) -> None:
    assert [c.id for c in run.cases(torque="tnc")] == [
        i for i in run.case_ids() if i.endswith("-tnc")
    ]
    assert [c.id for c in run.cases(scenario="dist*", knc="neural", torque="[cn]*")] == [
        "disturbed-neural-ctc",
        "disturbed-neural-nnc",
    ]
    assert run.cases(knc_neural=True) == run.cases(knc="neural")
    assert len(run.cases(knc_neural=False)) == len(run.cases()) // 2 == 6
    assert run.cases(status="diverged") == []
    with pytest.raises(panc.QueryError, match=r"closest first\): torque,"):
        run.cases(torq="tnc")
    with pytest.raises(panc.QueryError, match=r"closest first\): nominal-plain-ctc,"):
        run.case("nominal-plain-ctx")


def test_case_attributes_and_metrics_equal_the_file(short_run: Path, run: panc.Run) -> None:
    with ResultsFile(short_run) as results:
        assert run.case_ids() == results.case_ids()
        for case_id in results.case_ids():
            case = run.case(case_id)
            assert case.attrs == results.case_attrs(case_id)
            assert list(case.metrics) == list(METRIC_NAMES)  # in docs/results.md's order
            for name, value in results.metrics(case_id).items():
                assert value == case.metrics[name] or (
                    math.isnan(value) and math.isnan(case.metrics[name])
                )
            assert case.config["case_id"] == case_id


def test_signal_equals_the_dataset(short_run: Path, run: panc.Run) -> None:
    case = run.case("disturbed-neural-tnc")
    e_c = case.signal("e_c")
    with h5py.File(short_run, "r") as file:
        name, row = grid_of(file, "disturbed-neural-tnc")
        group = file[name]
        np.testing.assert_array_equal(e_c.time, group["time"][()])
        np.testing.assert_array_equal(e_c.values, group["e_c"][row])
        assert e_c.values.shape == (len(e_c.time), 2) == (301, 2)
        assert e_c.components == ["v", "omega"]
        assert e_c.units == [
            u.decode() if isinstance(u, bytes) else u for u in group["e_c"].attrs["units"]
        ]
    time, values, components, *_ = case.signal("q")
    assert components == ["x", "y", "theta"] and values.shape == (len(time), 3)
    assert "P_hat_s" in case.signal_names()
    with pytest.raises(panc.QueryError, match="TNC cases only"):
        run.case("nominal-plain-ctc").signal("P_hat_s")
    with pytest.raises(panc.QueryError, match=r"closest first\): e_c,"):
        case.signal("e_cc")


def test_to_xarray_equals_the_file_opened_by_xarray(short_run: Path, run: panc.Run) -> None:
    import xarray as xr

    case = run.case("disturbed-plain-tnc")
    dataset = case.to_xarray()
    names = set(case.signal_names())
    # h5py refuses to open one file twice in a process with different locking flags, so
    # xarray's copy is loaded and closed before the API reads the file again.
    with h5py.File(short_run, "r") as file:
        group = grid_of(file, "disturbed-plain-tnc")[0]
    with xr.open_dataset(short_run, group=group, engine="h5netcdf") as opened:
        on_disk = opened.sel(case="disturbed-plain-tnc").load()
    assert names == {name for name in on_disk.data_vars if on_disk[name].dims[0] == "time"}
    assert len(names) == 21
    # each component of each signal is a variable of its own over time (CF: one units
    # string a variable), named <signal>_<component>; each metric a scalar variable
    components = {}
    for name in names:
        axis = on_disk[name].dims[1]
        for component in on_disk[axis].values.tolist():
            components[f"{name}_{component}"] = (component, on_disk[name].sel({axis: component}))
    assert set(dataset.data_vars) == {*components, *METRIC_NAMES}
    assert len(components) == 47
    for name, (component, expected) in components.items():
        assert dataset[name].dims == ("t",), name
        np.testing.assert_array_equal(dataset[name].values, expected.values)
        assert dataset[name].attrs["component"] == component, name
    for name in METRIC_NAMES:
        assert dataset[name].dims == ()
        np.testing.assert_array_equal(dataset[name].values, case.metrics[name])
    np.testing.assert_array_equal(dataset["t"].values, on_disk["time"].values)
    assert dataset["t"].attrs == {
        "long_name": "time from the start of the simulation",
        "units": "s",
    }
    assert [dataset[f"q_{c}"].attrs["units"] for c in ("x", "y", "theta")] == ["m", "m", "rad"]
    assert (dataset["tau_1"].attrs["units"], dataset["tau_2"].attrs["units"]) == ("N", "N m")
    assert dataset["rms_e_pos_tail"].attrs["units"] == "m"
    assert dataset.attrs["case_id"] == "disturbed-plain-tnc"
    assert dataset.attrs["Conventions"] == "CF-1.10"
    assert float(dataset["e_c_omega"][-1]) == case.signal("e_c").values[-1, 1]


def test_to_xarray_gives_each_signal_the_equation_the_file_gives_it(
    short_run: Path, run: panc.Run
) -> None:
    """tau is (85) in a CTC case and (88) in an NNC one, as the results file says."""
    for case_id in ("nominal-plain-ctc", "nominal-plain-nnc"):
        dataset = run.case(case_id).to_xarray()
        with h5py.File(short_run, "r") as results:
            group = results[grid_of(results, case_id)[0]]
            components = [name for name in dataset.data_vars if dataset[name].dims]
            assert len(components) == 43  # no s, no P_hat_s
            for name in components:
                signal = dataset[name].attrs["signal"]
                assert dataset[name].attrs["equation"] == group[signal].attrs["equation"], name
        assert dataset["tau_1"].attrs["equation"] == dataset["tau_2"].attrs["equation"]
        assert dataset["tau_1"].attrs["equation"] == {"nominal-plain-ctc": "(85)"}.get(
            case_id, "(88)"
        )


def test_metrics_frame_equals_the_metrics(run: panc.Run) -> None:
    frame = run.metrics_frame()
    assert list(frame.index) == run.case_ids()
    assert list(frame.columns) == ["scenario", "knc", "torque", "label", "status", *METRIC_NAMES]
    for case in run.cases():
        for name in METRIC_NAMES:
            got = frame.loc[case.id, name]
            assert got == case.metrics[name] or (
                math.isnan(got) and math.isnan(case.metrics[name])
            )
    tnc = run.metrics_frame(run.cases(torque="tnc"))
    assert list(tnc.index) == [c.id for c in run.cases(torque="tnc")]
    assert frame.groupby("torque")["effort"].count().to_dict() == {"ctc": 4, "nnc": 4, "tnc": 4}


# docs/claims.md, "The claims": each claim's kind and number of checks, in order; and what
# the 3 s run gives each (its outcome and which checks hold), all read with their context.
CLAIM_CHECKS = {
    "P1": ("asserted", 12), "P2": ("asserted", 10), "P3": ("asserted", 4),
    "P4": ("asserted", 2), "P5": ("asserted", 1), "P6": ("asserted", 3),
    "P7": ("asserted", 1), "P8": ("asserted", 4), "R1": ("reported", 2),
    "R2": ("reported", 4), "R3": ("reported", 2), "R4": ("reported", 2),
    "R5": ("reported", 2),
}  # fmt: skip
SHORT_RUN_HOLDS = {
    "P2": [False] * 7 + [True, False, True],
    "P3": [True, True, False, False],
    "R2": [False, True, False, True],
    "R4": [False, True],
}
NOMINAL = [f"nominal-{knc}-{law}" for knc in ("plain", "neural") for law in ("ctc", "nnc", "tnc")]


def test_claims_equal_what_docs_claims_md_defines(run: panc.Run) -> None:
    """Run.claims() against the definitions of docs/claims.md, worked here from the
    signals with numpy: the tail means of P1, the final H_hat of R1-R4, the total
    variation of R5."""
    got = run.claims()
    assert [(c.id, c.kind, len(c.checks)) for c in got] == [
        (claim_id, kind, checks) for claim_id, (kind, checks) in CLAIM_CHECKS.items()
    ]
    reproduced = {"R3", "R5"}  # over 3 s; the others fail every check but those listed
    for claim in got:
        holds = SHORT_RUN_HOLDS.get(claim.id, [claim.id in reproduced] * len(claim.checks))
        assert [check.holds for check in claim.checks] == holds, claim.id
        assert claim.outcome == ("reproduced" if all(holds) else "not reproduced")
        assert claim.context == "a run of 3 s, shorter than the paper's T = 40π s"
    claims = {c.id: c for c in got}

    def tail(case_id: str, name: str) -> np.ndarray:
        signal = run.case(case_id).signal(name)
        return signal.values[signal.time >= signal.time[-1] - 25.0]  # the 25 s tail

    p1 = []
    for case_id in NOMINAL:
        e = tail(case_id, "e")
        e_theta = np.angle(np.exp(1j * e[:, 2]))  # wrapped to (-pi, pi]
        p1 += [np.mean(np.hypot(e[:, 0], e[:, 1])), np.mean(np.abs(e_theta))]
    measured = [check.measured for check in claims["P1"].checks]
    np.testing.assert_allclose(measured, p1, rtol=1e-12)  # one mean, summed in another order

    def relative(case_id: str) -> list[float]:
        H_hat = run.case(case_id).signal("H_hat").values[-1]
        robot = run.case(case_id).config["parameters"]["robot"]
        return [abs(H_hat[0] - robot["mass"]) / robot["mass"],
                abs(H_hat[1] - robot["inertia"]) / robot["inertia"]]  # fmt: skip

    for claim_id, case_ids in (
        ("R1", ["nominal-plain-nnc"]),
        ("R2", ["nominal-plain-tnc", "nominal-neural-tnc"]),
        ("R3", ["disturbed-plain-nnc"]),
        ("R4", ["disturbed-plain-tnc"]),
    ):
        want = [error for case_id in case_ids for error in relative(case_id)]
        measured = [check.measured for check in claims[claim_id].checks]
        np.testing.assert_allclose(measured, want, rtol=1e-12)

    def variation(case_id: str) -> float:
        tau = run.case(case_id).signal("tau")
        span = tau.time[-1] - tau.time[0]
        return float(np.sum(np.abs(np.diff(tau.values, axis=0))) / span)

    nnc = variation("disturbed-plain-nnc")
    want = [nnc / variation("disturbed-plain-ctc"), nnc / variation("disturbed-plain-tnc")]
    np.testing.assert_allclose([c.measured for c in claims["R5"].checks], want, rtol=1e-12)


def test_optional_libraries_say_how_to_install_them(
    run: panc.Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)
    monkeypatch.setitem(sys.modules, "xarray", None)
    extra = re.escape("pip install 'panc[analysis]'")
    with pytest.raises(ImportError, match=rf"Run.metrics_frame needs pandas.*{extra}"):
        run.metrics_frame()
    with pytest.raises(ImportError, match=rf"Case.to_xarray needs xarray.*{extra}"):
        run.case("nominal-plain-ctc").to_xarray()
    for needs in ("study_frame", "study_dataset", "world_claims_frame"):
        with pytest.raises(ImportError, match=rf"Run.{needs} needs (pandas|xarray).*{extra}"):
            getattr(run, needs)()
    # the extra is what the messages say it is, and holds what they need
    pyproject = (Path(__file__).parent.parent / "pyproject.toml").read_text()
    analysis = re.search(r"^analysis = \[(.*)\]$", pyproject, re.M)
    assert analysis is not None
    assert set(re.findall(r'"([\w-]+)[^"]*"', analysis[1])) == set(ANALYSIS)
    assert '"panc[dask,analysis]"' in pyproject
    # everything else works without them
    assert run.case("nominal-plain-ctc").signal("e").values.shape[1] == 3


def test_scan_skips_foreign_files(short_run: Path, tmp_path: Path) -> None:
    shutil.copy(short_run, tmp_path / short_run.name)
    (tmp_path / "notes.h5").write_text("not hdf5")
    store = panc.open_store(tmp_path)
    runs, refused = store.scan()
    assert [r.path.name for r in runs] == [short_run.name]
    assert len(refused) == 1 and "not a panc results file" in str(refused[0])
    assert [r.id for r in store.runs()] == [runs[0].id]
