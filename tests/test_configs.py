"""The documented example sessions parse (their trials need not exist to be validated)."""

from pathlib import Path

import pytest

from ankle_kin.config import load_session

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_example_sessions_validate(path, recwarn):
    s = load_session(path)
    assert s.joints and all(j.reference in s.rigid_bodies and j.moving in s.rigid_bodies for j in s.joints.values())
    assert not recwarn.list, [str(w.message) for w in recwarn]


def test_example_uses_every_point_form():
    s = load_session(ROOT / "configs" / "example_session.yaml")
    assert [s.virtual_points[k].kind for k in "PQR"] == ["digitize", "marker", "fixed"]


def test_the_foot_chain_example_has_two_joints_with_their_own_settings():
    s = load_session(ROOT / "configs" / "foot_chain_session.yaml")
    assert list(s.joints) == ["talocrural", "subtalar"] and s.joints_given
    assert [j.decomposition for j in s.joints.values()] == ["XZY", "xyz"]
    assert {j.side for j in s.joints.values()} == {"left"}
    assert s.probe.tip is None and s.probe.tip_from.name == "pivot.c3d"
    assert s.table_names()[:2] == ["talocrural/loading_01", "talocrural/loading_02"]
