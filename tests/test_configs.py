"""The documented example sessions parse (their trials need not exist to be validated)."""

from pathlib import Path

import pytest

from ankle_kin.config import load_session

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_example_sessions_validate(path, recwarn):
    s = load_session(path)
    assert s.reference in s.rigid_bodies and s.moving in s.rigid_bodies
    assert not [w for w in recwarn if "unknown key" in str(w.message)]


def test_example_uses_every_point_form():
    s = load_session(ROOT / "configs" / "example_session.yaml")
    assert [s.virtual_points[k].kind for k in "PQR"] == ["digitize", "marker", "fixed"]
