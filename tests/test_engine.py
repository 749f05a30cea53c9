"""The engine and its seams: one Result whether the tables were kept or streamed into a folder, the model
reached only through public names, signals recognised by their type."""

from __future__ import annotations

import ast
import json

import pandas as pd
import pytest

import ankle_kin as ak

from conftest import ROOT

SRC = ROOT / "src" / "ankle_kin"


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_run_into_a_folder_gives_the_result_a_kept_run_gives(specimen, tmp_path, fmt):
    kept = ak.process(specimen / "session.yaml")
    streamed = ak.process(specimen / "session.yaml", out=tmp_path / "out", format=fmt)
    assert type(streamed) is type(kept) and streamed.out_dir == tmp_path / "out" and streamed.columns == {}
    assert sorted(streamed.tables) == sorted(kept.tables)
    for name, table in kept.tables.items():  # read back from the written files: the same values and dtypes
        pd.testing.assert_frame_equal(streamed.tables[name], table, check_exact=True, check_categorical=False)
    pd.testing.assert_frame_equal(streamed.summary, kept.summary, check_exact=True)
    assert streamed.warnings == kept.warnings
    on_disk = json.loads((tmp_path / "out" / "run.json").read_text())
    assert on_disk == streamed.record and on_disk["trials"] == kept.record["trials"]
    assert sorted(on_disk["outputs"]) == sorted(p.name for p in (tmp_path / "out").iterdir())


def _private_methods_of_model_classes() -> set[str]:
    names = set()
    for path in (SRC / "model").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                names |= {f.name for f in node.body if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
                          and f.name.startswith("_") and not f.name.startswith("__")}
    return names


def test_no_module_reaches_into_the_private_members_of_the_models_classes():
    """``x._piece``, ``joint._gimbal``: only ``self`` (or ``cls``) may use a private method of its class."""
    private = _private_methods_of_model_classes()
    assert private  # (the scan sees them)
    reaches = []
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in private and not (
                    isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                reaches.append(f"{path.relative_to(SRC)}:{node.lineno} .{node.attr}")
    assert reaches == []


def test_the_model_imports_neither_the_engine_nor_io_nor_config():
    banned = ("engine", "io", "config", "pipeline", "persistence", "build", "record")
    found = []
    for path in (SRC / "model").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2 and (node.module or "").split(".")[0] in banned:
                found.append(f"{path.name}: from ..{node.module}")
    assert found == []


@pytest.mark.parametrize("raised, code", [("subclass", 143), ("lookalike", 130)])
def test_the_command_line_knows_a_sigterm_by_its_type_not_its_name(monkeypatch, raised, code):
    import typer

    from ankle_kin import cli
    from ankle_kin.signals import Terminated

    class Stopped(Terminated):  # a SIGTERM, under another name
        pass

    class Lookalike(KeyboardInterrupt):  # a Ctrl-C that happens to be called Terminated
        pass

    Lookalike.__name__ = "Terminated"
    error = Stopped() if raised == "subclass" else Lookalike()

    def job():
        raise error

    monkeypatch.setattr(cli, "_LEAVE", [])
    with pytest.raises(typer.Exit) as exit_:
        cli._guarded(job)
    assert exit_.value.exit_code == code and cli._LEAVE == [code]
