"""Typed seams of a batch: a specimen's outcome is a :class:`SpecimenResult`, where the tasks run is an
:class:`Executor` (the local pool and Dask are two of them; any other runs a batch the same way), and a table's
name comes from one naming rule."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import pickle
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from ankle_kin.batch import (
    SUMMARY_COLUMNS,
    DaskCluster,
    Executor,
    LocalPool,
    SpecimenResult,
    TrialOutcome,
    run_batch,
    run_one,
)
from ankle_kin.config import load_session, table_name
from ankle_kin.simulate import write_ankle_specimen


class InProcess(Executor):
    """Tasks run at once, in this process: the least an executor has to do."""

    def __init__(self):
        self.workers, self.closed, self.submitted = 1, 0, 0

    def submit(self, fn, arg):
        self.submitted += 1
        done: cf.Future = cf.Future()
        done.set_result(fn(arg))
        return done

    def results(self, futures):
        return ((f, f) for f in futures)

    def close(self):
        self.closed += 1


def test_the_pool_and_dask_are_executors():
    assert issubclass(LocalPool, Executor) and issubclass(DaskCluster, Executor)
    assert {"submit", "results", "close"} <= Executor.__abstractmethods__


def test_any_executor_runs_a_batch_into_specimen_results(tmp_path):
    for i in range(2):
        write_ankle_specimen(tmp_path / f"S{i}", seed=i, frames=30)
    bad = tmp_path / "S1" / "session.yaml"
    bad.write_text(bad.read_text().replace("walk_02.csv", "walk_99.csv"))
    sessions = sorted(tmp_path.glob("S*/session.yaml"))
    executor = InProcess()
    outcome = run_batch(sessions, tmp_path / "out", executor=executor)
    assert executor.submitted == 2 and executor.closed >= 1 and outcome.workers == 1
    good, failed = outcome.results
    assert isinstance(good, SpecimenResult) and good.status == "ok" and good.error == ""
    assert [t.trial for t in good.trials] == ["walk_01", "walk_02"]
    assert all(isinstance(t, TrialOutcome) and t.frames == 30 and 0 < t.valid_frac <= 1 for t in good.trials)
    assert failed.status == "failed" and "walk_99.csv: trial file not found" in failed.error and not failed.trials
    assert outcome.counts == {"ok": 1, "skipped": 0, "failed": 1} and not outcome.ok
    with open(tmp_path / "out" / "batch_summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["session"], r["trial"], r["status"]) for r in rows] == [
        (str(sessions[0]), "walk_01", "ok"), (str(sessions[0]), "walk_02", "ok"), (str(sessions[1]), "", "failed")]


def test_a_specimen_result_travels_to_a_worker_and_back(tmp_path):
    """Results cross process boundaries (the pool, Dask): they pickle to an equal value."""
    write_ankle_specimen(tmp_path / "S", seed=3, frames=20)
    result = run_one(str(tmp_path / "S" / "session.yaml"), str(tmp_path / "out"))
    assert result.status == "ok" and result.out == str(tmp_path / "out") and result.seconds > 0
    assert pickle.loads(pickle.dumps(result)) == result
    missing = run_one(str(tmp_path / "nowhere.yaml"), None)
    assert missing.status == "failed" and missing.specimen == "nowhere" and "not found" in missing.error


names = st.text(st.characters(categories=["L", "N"]), min_size=1, max_size=8)


@given(st.lists(st.tuples(names, st.integers(0, 10**6), st.floats(0, 1)), max_size=5), st.lists(names, max_size=3))
def test_summary_rows_one_per_trial_in_the_summary_columns(trials, warned):
    r = SpecimenResult("a/session.yaml", "S", trials=[TrialOutcome(*t) for t in trials], warnings=warned)
    rows = r.summary_rows()
    assert len(rows) == max(1, len(trials)) and all(list(row) == SUMMARY_COLUMNS for row in rows)
    assert [row["trial"] for row in rows] == ([t[0] for t in trials] or [""])
    assert all(row["warnings"] == " | ".join(warned) and row["session"] == "a/session.yaml" for row in rows)


def test_failed_results_are_built_alike():
    r = SpecimenResult.failed(Path("x/S7.yaml"), "why", Path("out/S7"))
    assert (r.session, r.specimen, r.status, r.error, r.out, r.trials, r.warnings, r.seconds) == (
        str(Path("x/S7.yaml")), "S7", "failed", "why", str(Path("out/S7")), [], [], 0.0)
    assert SpecimenResult.failed("x/S7.yaml", "why", specimen="named").specimen == "named"


@given(names, names)
def test_one_naming_rule_for_tables(trial, joint):
    assert table_name(trial) == trial
    assert Path(table_name(trial, joint)).parts == (joint, trial)


def test_the_session_names_its_tables_by_the_rule():
    root = Path(__file__).resolve().parents[1]
    s = load_session(root / "configs" / "foot_chain_session.yaml")
    assert s.table_names() == [table_name(t.name, j) for j in s.joints for t in s.trials]


def test_the_tables_of_a_run_by_format():
    """One rule for "which tables a run writes": a C3D file per trial (every joint in it), else a table per
    joint and trial; the run record, --skip-existing and the output check all use it."""
    root = Path(__file__).resolve().parents[1]
    s = load_session(root / "configs" / "foot_chain_session.yaml")
    trials = [t.name for t in s.trials]
    assert s.table_names("c3d") == trials and len(s.table_names("csv")) == len(trials) * len(s.joints) > len(trials)
    assert s.table_names("parquet") == s.table_names()


def test_files_read_are_the_inputs_then_the_rig_files(tmp_path):
    data = {"rigid_bodies": {"shank": {"markers": ["S1", "S2", "S3"], "rig": "z.rig"},
                             "foot": {"markers": ["F1", "F2", "F3"], "rig": "a.rig"}},
            "reference": "shank", "moving": "foot", "virtual_points": {"P": [0, 0, 0], "Q": [1, 0, 0], "R": [0, 1, 0]},
            "neutral": {"trial": "static.c3d"}, "trials": ["walk.c3d"]}
    from ankle_kin.config import Session

    s = Session.from_dict(data, base_dir=tmp_path)
    assert s.files_read() == [tmp_path / "static.c3d", tmp_path / "walk.c3d", tmp_path / "a.rig", tmp_path / "z.rig"]


@given(st.integers(1, 99), st.integers(1, 99))
def test_one_naming_rule_for_batch_summaries(k, n):
    from ankle_kin.batch import SUMMARY_NAME, batch_summary_name

    assert batch_summary_name() == SUMMARY_NAME == "batch_summary.csv"
    assert batch_summary_name(f"{k}/{n}") == f"batch_summary_{k}of{n}.csv"
