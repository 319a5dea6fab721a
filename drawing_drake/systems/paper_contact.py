"""PaperContact: the world's paper pushing back on the pencil tip."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem, ValueProducer

from drawing_drake import frames
from drawing_drake.world import WorldConfig, normal_force, surface_height

# Cache layout.
_FORCE, _FX, _FY, _FZ, _CONTACT, _PX, _PY, _PZ, _HEADING = range(9)


class PaperContact(LeafSystem):
    """The paper's normal force on the pencil tip, by the world's law.

    .. pydrake_system::

        name: PaperContact
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - applied_spatial_force
        - contact_force
        - force_W
        - in_contact
        - tip_position
        - contact_pose

    - body_poses, body_spatial_velocities: the plant's outputs (abstract).
    - applied_spatial_force: the force on the pencil body at the TCP, for
      the plant's ``applied_spatial_force`` input (abstract).
    - contact_force: normal force (N), >= 0.
    - force_W: the force the paper applies on the tip, in W (N).
    - in_contact: 1 while the tip presses the paper, else 0.
    - tip_position: the TCP in the paper frame P (m).
    - contact_pose: [x, y, heading]: the tip in P (m) and the heading of
      the pencil's lean (rad), along which the contact ellipse's major
      axis lies.

    Penetration is ``z_surface(x, y) - z`` of the TCP in P, with the world's
    surface (DESIGN.md's ``surface_height`` effect); the force is the
    world's law of it (``force_nonlinearity``) less ``contact_damping``
    times the tip's speed out of the paper, never negative, along P's z.
    Wear does not shorten the pencil here: the TCP stays where the
    sharpened tip was.

    Args:
      plant: the MultibodyPlant (its body indices are read once).
      tcp_frame: the TCP frame, fixed on the pencil's body.
      X_WP: the paper frame in W.
      world: the world's truth and effects.
    """

    def __init__(
        self, plant, tcp_frame, X_WP: RigidTransform, world: WorldConfig
    ):
        super().__init__()
        self._body_index = tcp_frame.body().index()
        self._X_BT = tcp_frame.GetFixedPoseInBodyFrame()
        self._X_WP = X_WP
        self._X_PW = X_WP.inverse()
        self._normal_W = X_WP.rotation().matrix()[:, 2].copy()
        self._theta = world.theta
        self._theta0 = world.theta0
        self._damping = world.contact_damping
        self._surface = world.effects.surface_height
        self._nonlinearity = world.effects.force_nonlinearity

        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities",
            plant.get_body_spatial_velocities_output_port().Allocate(),
        )
        self._cache = self.DeclareCacheEntry(
            "contact",
            ValueProducer(
                allocate=AbstractValue.Make(np.zeros(9)).Clone,
                calc=self._calc_contact,
            ),
            {self._poses_port.ticket(), self._velocities_port.ticket()},
        )
        after = {self._cache.ticket()}
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_applied,
            prerequisites_of_calc=after,
        )
        for name, rows in [
            ("contact_force", [_FORCE]),
            ("force_W", [_FX, _FY, _FZ]),
            ("in_contact", [_CONTACT]),
            ("tip_position", [_PX, _PY, _PZ]),
            ("contact_pose", [_PX, _PY, _HEADING]),
        ]:
            self.DeclareVectorOutputPort(
                name,
                len(rows),
                self._copier(rows),
                prerequisites_of_calc=after,
            )

    def _copier(self, rows):
        def calc(context, output):
            output.SetFromVector(self._cache.Eval(context)[rows])

        return calc

    def _calc_contact(self, context, value) -> None:
        X_WB = self._poses_port.Eval(context)[self._body_index]
        X_WT = X_WB @ self._X_BT
        X_PT = self._X_PW @ X_WT
        p = X_PT.translation()
        penetration = float(surface_height(p[0], p[1], self._surface)) - p[2]
        force = 0.0
        if penetration > 0:
            V_WB = self._velocities_port.Eval(context)[self._body_index]
            p_BT_W = X_WB.rotation().multiply(self._X_BT.translation())
            v_WT = V_WB.translational() + np.cross(V_WB.rotational(), p_BT_W)
            outward = float(self._normal_W @ v_WT)
            force = float(
                normal_force(
                    penetration, self._theta, self._theta0, self._nonlinearity
                )
            )
            force = max(force - self._damping * outward, 0.0)
        f_W = force * self._normal_W
        heading = frames.lean_heading(X_PT.rotation())
        contact = 1.0 if penetration > 0 else 0.0
        value.set_value(
            np.array([force, *f_W, contact, p[0], p[1], p[2], heading])
        )

    def _calc_applied(self, context, output) -> None:
        values = self._cache.Eval(context)
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._body_index
        applied.p_BoBq_B = self._X_BT.translation()
        applied.F_Bq_W = SpatialForce(np.zeros(3), values[[_FX, _FY, _FZ]])
        output.set_value([applied])


def penetration_at(world: WorldConfig, p_PT) -> float:
    """Penetration (m) of a tip at ``p_PT`` into the world's paper."""
    surface = float(
        surface_height(p_PT[0], p_PT[1], world.effects.surface_height)
    )
    return surface - float(p_PT[2])


__all__ = ["PaperContact", "penetration_at"]
