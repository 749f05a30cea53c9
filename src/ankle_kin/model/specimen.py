"""A specimen: its rigid bodies and one or more joints between them (a cadaveric foot may pin several bones:
tibia -> talus -> calcaneus -> metatarsals, one joint per pair, each with its own virtual frame)."""

from __future__ import annotations

from dataclasses import dataclass

from ..table import Table
from ..trial import Trial
from .body import RigidBody
from .joint import Joint, TrialAngles


@dataclass
class Specimen:
    """Bodies and joints; :meth:`angles` computes every joint of a trial.

    Attributes
    ----------
    joints : dict of str to Joint
    probe : RigidBody or None
        The digitizing probe (for the record).
    probe_tip : dict or None
        How the probe tip was obtained (``tip_mm``; from a pivot calibration also ``rms_mm``, ``sweep_deg``).

    Examples
    --------
    >>> result = ak.process("sample_data/session.yaml")
    >>> specimen = result.specimen                         # the session's joints
    >>> list(specimen.joints), list(specimen.bodies)
    (['joint'], ['shank', 'foot', 'probe'])
    >>> sorted(specimen.angles(ak.read_trial("sample_data/walk_02.csv")))
    ['joint']
    """

    joints: dict[str, Joint]
    probe: RigidBody | None = None
    probe_tip: dict | None = None

    def __repr__(self) -> str:
        return (f"Specimen(joints {list(self.joints)}, bodies {list(self.bodies)}"
                + (f", probe {self.probe.name!r})" if self.probe is not None else ")"))

    @property
    def bodies(self) -> dict[str, RigidBody]:
        """Every body of the joints (and the probe), by name, in order of first use."""
        out: dict[str, RigidBody] = {}
        for j in self.joints.values():
            out.setdefault(j.reference.name, j.reference)
            out.setdefault(j.moving.name, j.moving)
        if self.probe is not None:
            out.setdefault(self.probe.name, self.probe)
        return out

    def angles(self, trial: Trial) -> dict[str, TrialAngles]:
        """Joint name -> its :class:`~ankle_kin.model.joint.TrialAngles` for ``trial`` (:meth:`Joint.angles`; a
        session's run computes the same a chunk at a time, :mod:`ankle_kin.engine`)."""
        return {name: joint.angles(trial) for name, joint in self.joints.items()}

    def summary(self, results: dict[tuple[str, str], TrialAngles], nominal_deg: dict[str, float] | None = None,
                with_joint: bool = False) -> Table:
        """One row per (joint, trial) of ``results`` (see :meth:`Joint.summary_row`); ``with_joint`` adds a
        ``joint`` column first."""
        rows = []
        for (joint, trial), res in results.items():
            head = ({"joint": joint} if with_joint else {}) | {"trial": trial}
            nominal = {"nominal_deg": nominal_deg.get(trial, float("nan"))} if nominal_deg else None
            rows.append(head | self.joints[joint].summary_row(res, nominal))
        names = list(dict.fromkeys(k for r in rows for k in r))  # joints with other sequences add columns
        return Table.from_rows([{k: r.get(k, float("nan")) for k in names} for r in rows], names)
