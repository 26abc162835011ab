"""docs/extending.md walked: every file, symbol and test it names exists, its toy torque
law's snippets are a valid declaration, model, law and test, and, placed where its steps
say in a copy of the package, they run the page's experiment.

A rename or a move that the page does not follow fails here, not a reader.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from conftest import ROOT
from pydantic import BaseModel

from panc_cli.config import Controllers
from panc_cli.engine import kernel
from panc_cli.laws import LAW, LAWS, TorqueLaw

PAGE = ROOT / "docs" / "extending.md"
# The module that declares the torque laws' parameter models, wherever it moves.
SCHEMA = sys.modules[Controllers.__module__]
FENCE = re.compile(r"^( *)```(\w*)\n(.*?)^\1```", re.S | re.M)  # indented in a list item
SPAN = re.compile(r"`([^`\n]+)`")
PATH = re.compile(r"^(?:panc_cli|tests|docs|benchmarks|examples)/[\w./-]+$|^[\w-]+\.(?:md|yaml)$")
DOTTED = re.compile(r"^panc_cli(?:\.\w+)+$")
QUALIFIED = re.compile(r"^([\w/.-]+\.py)::(\w+(?:\.\w+)*)$")
# `NAME` of `path.py`, `NAME` in `path.py`: a symbol named beside its file.
BESIDE = re.compile(r"`(\w+)`(?:,? (?:of|in|there|beside)(?: \w+){0,3})? `([\w/]+\.py)`")


def _sections(text: str) -> dict[str, str]:
    """The page's `## ` sections by title."""
    parts = re.split(r"^## (.+)$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def _prose(text: str) -> str:
    """`text` without its fenced code blocks."""
    return FENCE.sub("", text)


def _resolve(module_path: str, name: str) -> bool:
    """Whether `name` (dotted: `Class.attribute`) is defined by the file `module_path`."""
    if module_path.startswith("panc_cli/"):
        module = module_path.removesuffix(".py").removesuffix("/__init__").replace("/", ".")
        target: object = importlib.import_module(module)
        for part in name.split("."):
            if not hasattr(target, part):
                return False
            target = getattr(target, part)
        return True
    tree = ast.parse((ROOT / module_path).read_text())
    defined = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            defined.add(node.name)
        elif isinstance(node, ast.Assign):
            defined |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            defined.add(node.target.id)
    return name.split(".")[0] in defined


def _dotted(name: str) -> bool:
    """Whether `panc_cli.x.y` is a module, or an attribute of the longest module prefix."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            target: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for part in parts[cut:]:
            if not hasattr(target, part):
                return False
            target = getattr(target, part)
        return True
    return False


def broken_references(text: str) -> list[str]:
    """Every file, module, symbol or test that `text` (markdown) names and that does not
    exist, as `reference: why`."""
    prose = _prose(text)
    broken = []
    for span in SPAN.findall(prose):
        qualified = QUALIFIED.match(span)
        if qualified:
            path, name = qualified.groups()
            if not (ROOT / path).is_file():
                broken.append(f"{span}: no file {path}")
            elif not _resolve(path, name):
                broken.append(f"{span}: {path} defines no {name}")
        elif PATH.match(span) and not (ROOT / span).exists():
            broken.append(f"{span}: no such file")
        elif DOTTED.match(span) and not _dotted(span):
            broken.append(f"{span}: no such module or attribute")
    for name, path in BESIDE.findall(re.sub(r"\s+", " ", prose)):
        if (ROOT / path).is_file() and not _resolve(path, name):
            broken.append(f"`{name}` in `{path}`: not defined there")
    return broken


def test_every_file_symbol_and_test_the_page_names_exists() -> None:
    text = PAGE.read_text()
    assert len(SPAN.findall(_prose(text))) > 100, "the page names next to nothing"
    assert broken_references(text) == []


SECTIONS = (
    "A torque law",
    "A trajectory kind",
    "A signal",
    "A metric",
    "A claim",
    "A report figure",
)


@pytest.mark.parametrize("title", SECTIONS)
def test_every_step_names_its_file_and_every_section_its_tests(title: str) -> None:
    section = _prose(_sections(PAGE.read_text())[title])
    steps = re.split(r"^\d+\. ", section, flags=re.M)[1:]
    assert len(steps) >= 3
    for step in steps:
        assert re.search(r"`(?:panc_cli|tests|docs)/[\w/]+\.(?:py|md)`", step), step[:60]
    assert re.search(r"`tests/\w+\.py::test_\w+`", section)


@pytest.mark.parametrize(
    ("reference", "why"),
    [
        ("`panc_cli/lawz.py`", "no such file"),
        ("`tests/test_declarations.py::test_no_such_test`", "defines no test_no_such_test"),
        ("`panc_cli/laws.py::TorqueLow`", "defines no TorqueLow"),
        ("`panc_cli.laws.LAWZ`", "no such module or attribute"),
        ("`SIGNALZ` in `panc_cli/signals.py`", "not defined there"),
    ],
)
def test_a_misspelt_reference_is_found(reference: str, why: str) -> None:
    """The walk can fail: each kind of reference, misspelt, is reported."""
    (found,) = broken_references(f"Edit {reference} first.")
    assert found.endswith(why)


def _blocks(section: str, language: str) -> list[str]:
    """The section's code blocks in `language`, as the file would hold them: without the
    list item's indent, with their own."""
    return [
        re.sub(rf"^{indent}", "", code, flags=re.M)
        for indent, lang, code in FENCE.findall(section)
        if lang == language
    ]


def _torque_section() -> str:
    return _sections(PAGE.read_text())["A torque law"]


def _block_with(words: str, language: str = "python") -> str:
    (block,) = [code for code in _blocks(_torque_section(), language) if words in code]
    return block


def _rows() -> list[tuple[str, str]]:
    """The page's kernel parameter rows, `("Kd", 2)`: (name, width)."""
    return re.findall(r'`\("(\w+)", (\d+)\)`', _prose(_torque_section()))


def _toy_law() -> TorqueLaw:
    """The page's TorqueLaw, built by the real class (which checks every facet)."""
    call = ast.parse(_block_with("TorqueLaw(")).body[0].value
    assert isinstance(call, ast.Call) and call.func.id == "TorqueLaw"
    return TorqueLaw(**{k.arg: ast.literal_eval(k.value) for k in call.keywords})


def test_the_toy_law_is_a_declaration_with_every_facet_and_none_taken() -> None:
    call = ast.parse(_block_with("TorqueLaw(")).body[0].value
    facets = [field.name for field in dataclasses.fields(TorqueLaw)]
    assert [keyword.arg for keyword in call.keywords] == facets
    law = _toy_law()
    assert law.name not in LAW
    assert law.code == len(LAWS) == max(other.code for other in LAWS) + 1
    assert law.colour not in {other.colour for other in LAWS}
    assert law.label not in {other.label for other in LAWS}


def test_the_toy_laws_model_is_strict_and_its_rows_fit_the_kernel() -> None:
    """The page's config model, defined among config's types, refuses a misspelt key; its
    pack row names a kernel parameter not yet taken, of its pairs' width."""
    namespace = dict(vars(SCHEMA))
    exec(_block_with("(Strict_)"), namespace)
    law = _toy_law()
    (model,) = [
        value
        for name, value in namespace.items()
        if isinstance(value, type) and issubclass(value, BaseModel) and name == law.name.upper()
    ]
    fields = model.model_fields
    defaults = model()
    with pytest.raises(ValueError, match="Extra inputs"):
        model(**{f"{next(iter(fields))}x": 1.0})
    field_line = _block_with(f"{law.name}: {model.__name__} = {model.__name__}()")
    assert field_line.strip() == f"{law.name}: {model.__name__} = {model.__name__}()"
    assert not set(fields) & {name for name, _ in kernel.PARAMETERS}
    rows = _rows()
    assert rows and {name for name, _ in rows} == set(fields)
    for name, width in rows:
        assert len(getattr(defaults, name)) == int(width)
    pack_line = _block_with(f'"{rows[0][0]}": p.controllers.{law.name}')
    assert pack_line.strip() == f'"{rows[0][0]}": p.controllers.{law.name}.{rows[0][0]},'


def test_the_toy_laws_function_passes_the_pages_hand_worked_test() -> None:
    """The page's kernel function, run as Python (numba's `@law` aside), passes the test
    the page writes for it; its branch calls it with the row's columns."""
    law = _toy_law()
    namespace: dict[str, object] = {"law": lambda f: f, "math": math}
    exec(_block_with("@law"), namespace)
    function = namespace[law.name]
    tests: dict[str, object] = {
        "kernel": SimpleNamespace(**{law.name: function}),
        "pytest": pytest,
    }
    exec(_block_with("def test_"), tests)
    (test,) = [value for name, value in tests.items() if name.startswith("test_")]
    test()
    branch = _block_with(f"elif torque == {law.name.upper()}:")
    assert f"{law.name}(e_c1, " in branch and f"{law.name}(e_c2, " in branch
    assert "tau1, tau2 = " in branch and "H_hat1 = H_hat2 = " in branch
    local = set(kernel._robot.py_func.__code__.co_varnames)
    assert {"tau1", "tau2", "H_hat1", "H_hat2", "e_c1", "e_c2", "torque", "p"} <= local


def test_the_toy_laws_experiment_names_the_law_and_its_parameters() -> None:
    law = _toy_law()
    (text,) = _blocks(_torque_section(), "yaml")
    (case,) = yaml.safe_load(text)["cases"].values()
    assert case["torque"] == law.name
    assert set(case) - {"controllers"} <= set(SCHEMA.ExtraCase.model_fields)
    namespace = dict(vars(SCHEMA))
    exec(_block_with("(Strict_)"), namespace)
    namespace[law.name.upper()](**case["controllers"][law.name])


# Where each of the page's torque-law snippets goes, as its steps say: (module, a word of
# the snippet, how, the start of the line it goes by, and the text that line follows).
PLACES = (
    ("panc_cli.laws", "TorqueLaw(", "replaces", "LAWS: tuple[TorqueLaw, ...] = ", ""),
    (Controllers.__module__, "(Strict_)", "before", "class Controllers(", ""),
    (Controllers.__module__, "= PD()", "after", "    tnc: TNC = TNC()\n", ""),
    ("panc_cli.engine.kernel", "@law", "before", "@law\ndef _robot(", ""),
    ("panc_cli.engine.kernel", "BRANCHES = ", "replaces", "BRANCHES = ", ""),
    ("panc_cli.engine.kernel", "elif torque ==", "before", "            else:", "== NNC:"),
    ("panc_cli.engine.kernel", "P_KD", "after", "P = _columns(PARAMETERS)\n", ""),
    ("panc_cli.engine.pack", "p.controllers.", "after", "    values = {\n", "_parameters("),
)
# Run by the copy of the package, numba's compiler off (the kernel runs as Python): the
# page's experiment, its toy law's case simulated, its torques the law's.
RUN = """
import sys
import numpy as np
import panc_cli
from panc_cli.config import parse_experiment
from panc_cli.engine.simulate import run_batch
from panc_cli.laws import LAW

assert panc_cli.__file__.startswith(sys.argv[1]), panc_cli.__file__
law = LAW[sys.argv[2]]
(case,) = parse_experiment(sys.argv[3], "toy.yaml").cases
(result,) = run_batch([case])
assert result.status == "ok", result.message
assert case.label.startswith(law.label) and law.title == f"{law.label} ({law.name.upper()})"
K = np.array(getattr(case.parameters.controllers, law.name).Kd)
np.testing.assert_array_equal(result.signals["tau"], K * result.signals["e_c"])
np.testing.assert_array_equal(result.signals["H_hat"], 0.0)
assert len(result.time) == case.parameters.simulation.steps // 10 + 1
print("ran", case.case_id, len(result.time), "rows")
"""


def _placed(text: str, snippet: str, how: str, anchor: str, after: str = "") -> str:
    """`text` with `snippet` placed by `anchor`, the first line that starts with it (after
    `after`)."""
    start = text.index(after) if after else 0
    found = re.compile(rf"^{re.escape(anchor)}", re.M).search(text, start)
    assert found, f"the page's snippet goes by {anchor!r}, which is no longer there"
    at = found.start()
    if how == "before":
        return text[:at] + snippet + text[at:]
    if how == "after":
        return text[: at + len(anchor)] + snippet + text[at + len(anchor) :]
    end = text.index("\n", at) + 1
    return text[:at] + snippet + text[end:]


def test_the_toy_law_followed_step_by_step_runs_in_a_copy_of_the_package(
    tmp_path: Path,
) -> None:
    """Every snippet of the torque-law section placed where its step says, in a copy of
    panc_cli: the copy imports (each layer's check of the laws passes), expands the
    page's experiment and simulates its case with the page's law."""
    package = Path(importlib.import_module("panc_cli").__file__).parent
    copy = tmp_path / "panc_cli"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    blocks = _blocks(_torque_section(), "python")
    used = []
    for module, word, how, anchor, after in PLACES:
        (snippet,) = [block for block in blocks if word in block and block not in used]
        used.append(snippet)
        path = copy / Path(importlib.import_module(module).__file__).relative_to(package)
        path.write_text(_placed(path.read_text(), snippet, how, anchor, after))
    assert [b for b in blocks if b not in used] == [_block_with("def test_")]
    kernel_file = copy / Path(kernel.__file__).relative_to(package)
    for name, width in _rows():  # each a row at the end of PARAMETERS
        row = f'    ("{name}", {width}),\n'
        text = _placed(kernel_file.read_text(), row, "before", ")\nP = _columns(PARAMETERS)")
        kernel_file.write_text(text)
    (experiment,) = _blocks(_torque_section(), "yaml")
    text = f"name: toy\nsimulation: {{duration: 0.05}}\n{experiment}"
    done = subprocess.run(
        [sys.executable, "-c", RUN, str(copy), _toy_law().name, text],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_DISABLE_JIT": "1"},
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ran ")


@pytest.mark.parametrize("section", ["A torque law", "A metric"])
def test_the_walked_count_is_the_files_the_page_names(section: str) -> None:
    """The count quoted under "Walked" is the number of files it lists in panc_cli/ and
    tests/."""
    text = _sections(PAGE.read_text())[section]
    walked = text.split("**Walked.**")[1]
    listed = set(re.findall(r"`((?:panc_cli|tests)/[\w/]+\.py)`", walked))
    (count,) = re.findall(r"\*\*(\d+) files\*\*", walked)
    assert int(count) == len(listed)
    assert all(said == count for said in re.findall(r"took (\d+) files", text))
