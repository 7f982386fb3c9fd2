"""GaitModel: the planar gait model's dynamics as CasADi Functions, built once from a URDF.

Pinocchio (through pinid's compiled bridge) gives ``aba`` and ``rnea``; this module adds the
heel/toe contact model and the actuation: τ (6) acts on the leg joints, the root (pelvis x, z,
trunk) is unactuated. Like a Pinocchio ``Model``, a GaitModel is immutable; every Function can be
evaluated numerically or called on CasADi symbols.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .contact import ContactParameters, contact_force
from .conventions import CONTACT_FRAMES, COORDINATES, LEG_JOINTS
from .errors import InputError
from .kinematics import contact_point_kinematics

if TYPE_CHECKING:
    from .bridge import ModelFunctions

NQ = len(COORDINATES)
NU = len(LEG_JOINTS)
ANKLE_FRAMES: tuple[str, ...] = ("r_foot", "l_foot")
MODEL_FRAMES: tuple[str, ...] = (*CONTACT_FRAMES, *ANKLE_FRAMES, "pelvis")


def actuation_matrix() -> np.ndarray:
    """S (6 × 9): joint torques τ map to generalised forces Sᵀ τ; root rows are zero."""
    selection = np.zeros((NU, NQ))
    selection[:, 3:] = np.eye(NU)
    return selection


@dataclass(frozen=True)
class GaitModel:
    """Dynamics of one participant's gait model.

    Attributes ``aba(q, v, tau9) → a`` and ``rnea(q, v, a) → tau9`` are Pinocchio's, as CasADi
    Functions; :meth:`residual` and :meth:`forward_dynamics` add actuation and contact.
    ``gravity=False`` or ``contact=None`` switch those effects off (for energy checks).
    """

    urdf_xml: str
    functions: ModelFunctions = field(repr=False, compare=False)
    contact: ContactParameters | None = field(default_factory=ContactParameters)
    gravity: bool = True

    @classmethod
    def from_urdf(cls, urdf: str | os.PathLike, contact: ContactParameters | None = None,
                  *, with_contact: bool = True, gravity: bool = True) -> GaitModel:
        """Build all Functions from a URDF: a file path or the XML text itself (≈ 0.1 s).

        The model keeps the XML, not the path: it is a value that pickles by its XML.
        """
        if isinstance(urdf, str) and urdf.lstrip().startswith("<"):
            xml = urdf
        else:
            path = Path(urdf)
            if not path.is_file():
                raise InputError("urdf", f"{path} does not exist or is not a regular file",
                                 "a URDF file written by pinid")
            try:
                xml = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as error:
                raise InputError("urdf", f"{path} cannot be read ({error})",
                                 "a readable URDF file") from None
        return cls.from_xml(xml, contact, with_contact=with_contact, gravity=gravity)

    @classmethod
    def from_participant(cls, participant, contact: ContactParameters | None = None,
                         *, with_contact: bool = True, gravity: bool = True) -> GaitModel:
        """The gait model of a :class:`~pinid.anthropometry.Participant`, built in memory."""
        from .urdf import urdf_string

        return cls.from_xml(urdf_string(participant), contact, with_contact=with_contact,
                            gravity=gravity)

    @classmethod
    def from_xml(cls, xml: str, contact: ContactParameters | None = None,
                 *, with_contact: bool = True, gravity: bool = True) -> GaitModel:
        """Build all Functions from URDF XML text."""
        from .bridge import build_functions  # loads Pinocchio and the compiled bridge

        functions = build_functions(xml, MODEL_FRAMES)
        if tuple(functions.joint_names[-NQ:]) != COORDINATES:
            raise InputError("urdf", f"the model has joints {functions.joint_names}",
                             f"the pinid gait model's joints {COORDINATES}")
        if with_contact and contact is None:
            contact = ContactParameters()
        return cls(xml, functions, contact if with_contact else None, gravity)

    def __reduce__(self):
        # Pickle by the XML: a worker process rebuilds the Functions (≈ 0.1 s) instead of
        # receiving a dozen serialized CasADi graphs.
        return (_rebuild, (self.urdf_xml, self.contact, self.gravity))

    # --- Pinocchio's Functions -------------------------------------------------------------
    @property
    def aba(self) -> ca.Function:
        return self.functions.aba

    @property
    def rnea(self) -> ca.Function:
        return self.functions.rnea

    @cached_property
    def _symbols(self):
        return ca.SX.sym("q", NQ), ca.SX.sym("v", NQ), ca.SX.sym("a", NQ), ca.SX.sym(
            "tau", NU), ca.SX.sym("belt_speed")

    @cached_property
    def segment_lengths_m(self) -> dict[str, float]:
        """Thigh and shank lengths and ankle height (m), read from the model at q = 0."""
        q = np.zeros(NQ)
        positions = np.array(self.functions.frame_translation(q))
        index = self.functions.frame_index
        ankle = positions[:, index("r_foot")]
        heel = positions[:, index("r_heel")]
        body = self._pinocchio_model
        knee_z = body.jointPlacements[body.getJointId("r_knee")].translation[2]
        thigh = -float(knee_z)
        return {"thigh": thigh, "shank": float(-ankle[2] - thigh),
                "ankle_height": float(ankle[2] - heel[2])}

    @cached_property
    def _pinocchio_model(self):
        import pinocchio

        return pinocchio.buildModelFromXML(self.urdf_xml)

    @property
    def leg_length_m(self) -> float:
        """L_leg = thigh + shank + ankle height (m)."""
        return sum(self.segment_lengths_m.values())

    @property
    def mass_kg(self) -> float:
        import pinocchio

        return float(pinocchio.computeTotalMass(self._pinocchio_model))

    # --- contact ---------------------------------------------------------------------------
    @cached_property
    def contact_kinematics(self) -> ca.Function:
        """(q, v) → (position 2 × 4, velocity 2 × 4) of the contact points, rows x, z (m, m/s)."""
        q, v, *_ = self._symbols
        positions, velocities = contact_point_kinematics(self.functions.frame_translation,
                                                         self.functions.frame_index, q, v)
        return ca.Function("contact_kinematics", [q, v], [positions, velocities], ["q", "v"],
                           ["position", "velocity"])

    @cached_property
    def contact_forces(self) -> ca.Function:
        """(q, v, belt_speed) → F (2 × 4): rows F_x, F_z (N) on heel/toe, right then left."""
        q, v, _, _, belt = self._symbols
        positions, velocities = self.contact_kinematics(q, v)
        if self.contact is None:
            forces = ca.SX.zeros(2, len(CONTACT_FRAMES))
        else:
            columns = [ca.vertcat(*contact_force(positions[1, i], velocities[1, i],
                                                  velocities[0, i], belt, self.contact))
                       for i in range(len(CONTACT_FRAMES))]
            forces = ca.horzcat(*columns)
        return ca.Function("contact_forces", [q, v, belt], [forces], ["q", "v", "belt_speed"],
                           ["F"])

    @cached_property
    def contact_generalized_force(self) -> ca.Function:
        """(q, v, belt_speed) → Σ Jᵀ F (9): generalised force of the contact forces."""
        q, v, _, _, belt = self._symbols
        positions, _ = self.contact_kinematics(q, v)
        forces = self.contact_forces(q, v, belt)
        generalized = ca.jtimes(ca.vec(positions), q, ca.vec(forces), True)
        return ca.Function("contact_generalized_force", [q, v, belt], [generalized])

    # --- full dynamics ---------------------------------------------------------------------
    @cached_property
    def _gravity_torque(self) -> ca.Function:
        q = self._symbols[0]
        zero = ca.SX.zeros(NQ)
        return ca.Function("gravity_torque", [q], [self.rnea(q, zero, zero)])

    def _applied(self, q, v, tau, belt):
        applied = ca.mtimes(actuation_matrix().T, tau) + self.contact_generalized_force(q, v, belt)
        if not self.gravity:
            applied = applied + self._gravity_torque(q)
        return applied

    @cached_property
    def residual(self) -> ca.Function:
        """(q, v, a, tau, belt_speed) → rnea(q, v, a) − Sᵀτ − Σ Jᵀ F (9, N and N m)."""
        q, v, a, tau, belt = self._symbols
        value = self.rnea(q, v, a) - self._applied(q, v, tau, belt)
        return ca.Function("residual", [q, v, a, tau, belt], [value],
                           ["q", "v", "a", "tau", "belt_speed"], ["residual"])

    @cached_property
    def forward_dynamics(self) -> ca.Function:
        """(q, v, tau, belt_speed) → a = aba(q, v, Sᵀτ + Σ Jᵀ F) (9)."""
        q, v, _, tau, belt = self._symbols
        value = self.aba(q, v, self._applied(q, v, tau, belt))
        return ca.Function("forward_dynamics", [q, v, tau, belt], [value],
                           ["q", "v", "tau", "belt_speed"], ["a"])

    @cached_property
    def energy(self) -> ca.Function:
        """(q, v) → kinetic + potential energy (J); potential only when gravity is on."""
        q, v, *_ = self._symbols
        value = self.functions.kinetic_energy(q, v)
        if self.gravity:
            value = value + self.functions.potential_energy(q)
        return ca.Function("energy", [q, v], [value])


def _rebuild(xml: str, contact: ContactParameters | None, gravity: bool) -> GaitModel:
    return GaitModel.from_xml(xml, contact, with_contact=contact is not None, gravity=gravity)
