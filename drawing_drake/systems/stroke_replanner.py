"""StrokeReplanner: the stroke re-planned while it is drawn (closed loop).

The paper plans once and draws open loop. This system closes the loop
inside one stroke: it estimates, from the measured force against the
commanded penetration, where the paper really is for the planning model
(a plane ``h(x, y)`` added to the surface map, ``surface_estimate``: it
takes up a surface tilt the map lacks and, at the stroke's force, a wrong
theta or theta0), and every ``replan_every`` plan samples re-plans the
rest of the stroke (or the next ``horizon`` samples) from the estimated
tip (``tool.tip_state_estimated``) on the corrected surface, warm-started
from the plan it holds. A re-plan solves the plan's problem for what is
left: with the lean held (the default) psi stays the one sent and z alone
is planned, from the height last sent (``plan_stroke``'s ``hold_psi``,
``z_before``: on an unchanged model it returns the plan's tail), pulled
to the open-loop plan's force sample by sample (``force_tolerance``).
What is sent departs from the open-loop plan slowly (``z_rate``) and
lifts the tip above it only as far as the estimate is sure of
(``contact_confidence``). It commands joint positions, computed
by IK one sample ahead, so the same diagram drives the simulated station
and the hardware one (servoJ takes joint positions).
"""

import dataclasses as dc
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drawing_drake import frames
from drawing_drake.errors import InputError
from drawing_drake.planning import ur5e_kinematics as kinematics
from drawing_drake.planning.motion import (
    IK_TOLERANCE,
    SPEED_MARGIN,
    quintic_blend,
)
from drawing_drake.planning.ocp import plan_stroke
from drawing_drake.planning.ocp_problem import PlanningError
from drawing_drake.planning.plan import Plan, plan_from_states
from drawing_drake.planning.surface_map import SurfaceMap
from drawing_drake.stroke import ReferenceStroke
from drawing_drake.systems.closed_loop_config import (
    ClosedLoopConfig,
    validate_closed_loop,
)
from drawing_drake.systems.surface_estimate import (
    SurfaceEstimate,
    corrected_map,
    correction_height,
    correction_sd,
    kalman_step,
)
from drawing_drake.systems.witness import witness_free


@dc.dataclass(frozen=True)
class Replan:
    """One re-plan: at plan sample ``sample``, re-planning ``count``
    samples from the next, from tip depth ``d0`` (m), the correction's
    ``offset`` at the next sample (m), in ``wall_time`` (s); ``status``
    is the solver's, or why the held plan was kept."""

    sample: int
    count: int
    d0: float
    offset: float
    wall_time: float
    status: str


@dc.dataclass(frozen=True)
class _Held:
    """The abstract state: the held plan and the run's joint commands."""

    z: np.ndarray  # (N,) commanded tip height in P (m)
    psi: np.ndarray  # (N,) signed psi (rad)
    heading: np.ndarray  # (N,) the pencil's lean heading in P (rad)
    force: np.ndarray  # (N,) the planned force (N)
    d: np.ndarray  # (N,) the planned tip depth (m)
    width: np.ndarray  # (N,) the planned width (m)
    tail_correction: np.ndarray  # (3,) the correction the tail moved with
    q: np.ndarray  # (M, 6) joint commands of the whole run (rad)
    dirty_from: int  # first run sample whose joints must be recomputed
    replans: tuple  # Replan records


@witness_free
class StrokeReplanner(LeafSystem):
    """Joint commands for a run whose stroke is re-planned as it is drawn.

    .. pydrake_system::

        name: StrokeReplanner
        input_ports:
        - tcp_pose_measured
        - tcp_force_measured
        - tip_state_estimated
        output_ports:
        - position_commanded
        - surface_correction

    - tcp_pose_measured: the TCP in B, ``[x, y, z, rx, ry, rz]`` (m, rad);
      the estimate reads only samples with the tip within 2 mm of the map.
    - tcp_force_measured: the wrench at the TCP in B (N, N m); its
      component along P's normal is the measured force (positive pressing).
    - tip_state_estimated: ``[d, alpha, beta]`` (m); d is where a re-plan
      starts the tip.
    - position_commanded: joint targets (rad), the run's samples linearly
      interpolated, plus ``feedforward`` times their rate.
    - surface_correction: ``[c0, c1, c2]``, the estimated plane
      ``h = c0 + c1 (x - x0) + c2 (y - y0)`` (m) added to the surface map,
      (x0, y0) the plan's first point in P.

    The estimate is a Kalman filter updated every ``estimate_period`` while
    the stroke is drawn: each measured force F at the commanded tip height
    z (the held plan's, interpolated) reads as a height ``z - z_map -
    (F - theta0) / theta``. The re-plans are periodic unrestricted updates
    at the plan samples (``Replan`` records in the state, ``replans``).

    Args:
      reference, plan: the stroke and its open-loop plan (P).
      trajectory: the run's open-loop ``JointTrajectory``.
      layout: the run's ``ArmLayout``.
      tool_config, model, surface, planner: what ``plan_stroke`` plans with.
      X_BP: the paper frame P in B.
      feedforward: T (s) of the commands q + T dq/dt.
      config: a ``ClosedLoopConfig``.
    """

    def __init__(
        self,
        reference: ReferenceStroke,
        plan: Plan,
        trajectory,
        layout,
        tool_config,
        model,
        surface: SurfaceMap,
        planner,
        X_BP,
        *,
        feedforward: float = 0.0,
        config: ClosedLoopConfig | None = None,
    ):
        super().__init__()
        config = config or ClosedLoopConfig()
        validate_closed_loop(config)
        if len(plan) != len(reference) or len(plan) != trajectory.draw_count:
            raise InputError(
                f"plan of {len(plan)} samples for a reference of "
                f"{len(reference)} and a trajectory drawing "
                f"{trajectory.draw_count}: they must be the same stroke."
            )
        self._config = config
        self._reference = reference
        self._trajectory = trajectory
        self._layout = layout
        self._tool = tool_config
        self._model = model
        self._surface = surface
        self._planner = dc.replace(
            planner, max_iterations=config.iterations, on_unreachable="warn"
        )
        self._X_PB = X_BP.inverse()
        self._normal_B = X_BP.rotation().matrix()[:, 2]
        self._feedforward = float(feedforward)
        # Whether the re-plans turn the lean (else psi is held).
        self._turns = layout.gamma != 0 and config.heading_rate > 0
        self._dt = trajectory.dt
        self._start = trajectory.draw_start
        self._return_start = trajectory.return_start
        self._origin = (float(plan.x[0]), float(plan.y[0]))
        held_heading = _headings(plan, layout.gamma) + trajectory.lean_offset
        # The open-loop plan, which the sent plan departs from gradually.
        self._open = (plan.z.copy(), plan.psi.copy(), held_heading)
        self._open_force = plan.force.copy()
        held = _Held(
            z=plan.z.copy(),
            psi=plan.psi.copy(),
            heading=held_heading.copy(),
            force=plan.force.copy(),
            d=plan.d.copy(),
            width=plan.width.copy(),
            tail_correction=np.zeros(3),
            q=trajectory.q.copy(),
            dirty_from=len(trajectory.q),
            replans=(),
        )
        self._pose_port = self.DeclareVectorInputPort("tcp_pose_measured", 6)
        self._force_port = self.DeclareVectorInputPort("tcp_force_measured", 6)
        self._tip_port = self.DeclareVectorInputPort("tip_state_estimated", 3)
        if config.prior is None:
            mean = np.zeros(3)
            prior = np.diag(
                [config.offset_prior**2] + [config.slope_prior**2] * 2
            )
        else:
            mean = np.asarray(config.prior.mean, float)
            prior = np.asarray(config.prior.covariance, float)
        self._estimate_index = self.DeclareDiscreteState(
            np.concatenate([mean, prior.ravel()])
        )
        self._held_index = self.DeclareAbstractState(AbstractValue.Make(held))
        self.DeclarePeriodicDiscreteUpdateEvent(
            config.estimate_period, 0.0, self._estimate
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._dt, 0.0, self._step)
        self.DeclareVectorOutputPort(
            "position_commanded",
            BasicVector(6),
            self._calc_command,
            prerequisites_of_calc={
                self.time_ticket(),
                self.abstract_state_ticket(self._held_index),
            },
        )
        self.DeclareVectorOutputPort(
            "surface_correction",
            BasicVector(3),
            self._calc_correction,
            prerequisites_of_calc={
                self.discrete_state_ticket(self._estimate_index)
            },
        )

    # --- Reading the state ------------------------------------------------

    def replans(self, context) -> list[Replan]:
        """The re-plans made so far."""
        return list(self._held(context).replans)

    def commanded_plan(self, context) -> Plan:
        """The stroke as commanded so far (the held plan): ``plan.csv``'s
        columns, z and psi as sent, the predictions of the plan that set
        each sample."""
        held = self._held(context)
        ref = self._reference
        return plan_from_states(
            ref.t, ref.x, ref.y, held.z, held.psi, held.force, held.d,
            np.maximum(held.width, 0.0),
        )  # fmt: skip

    def estimate(self, context) -> SurfaceEstimate:
        """The plane's estimate so far, mean and covariance."""
        vector = context.get_discrete_state(self._estimate_index).value()
        return SurfaceEstimate(
            mean=tuple(vector[:3]),
            covariance=tuple(map(tuple, vector[3:].reshape(3, 3))),
        )

    def correction(self, context) -> np.ndarray:
        """[c0, c1, c2] (m, -, -); see the class docstring."""
        return context.get_discrete_state(self._estimate_index).value()[:3]

    def _held(self, context) -> _Held:
        return context.get_abstract_state(self._held_index).get_value()

    # --- The estimate -------------------------------------------------------

    def _estimate(self, context, discrete_state) -> None:
        t = context.get_time()
        first = self._trajectory.draw_time
        last = first + (len(self._reference) - 1) * self._dt
        if not (first + self._config.settle_time <= t <= last):
            return
        held = self._held(context)
        ref = self._reference
        tau = t - first
        x = np.interp(tau, ref.t - ref.t[0], ref.x)
        y = np.interp(tau, ref.t - ref.t[0], ref.y)
        z = np.interp(tau, ref.t - ref.t[0], held.z)
        p_PT = self._X_PB @ self._pose_port.Eval(context)[:3]
        z_map = float(self._surface.height(x, y))
        if abs(p_PT[2] - z_map) > 2e-3:
            return
        wrench = self._force_port.Eval(context)
        force = float(wrench[:3] @ self._normal_B)
        theta, theta0 = self._model.theta, self._model.theta0
        measurement = z - z_map - (force - theta0) / theta
        config = self._config
        vector = context.get_discrete_state(self._estimate_index).value()
        mean, covariance = kalman_step(
            vector[:3],
            vector[3:].reshape(3, 3),
            [1.0, x - self._origin[0], y - self._origin[1]],
            measurement,
            config.force_noise / abs(theta),
            config.offset_drift * math.sqrt(config.estimate_period),
        )
        discrete_state.get_mutable_vector(self._estimate_index).SetFromVector(
            np.concatenate([mean, covariance.ravel()])
        )

    def _calc_correction(self, context, output) -> None:
        output.SetFromVector(self.correction(context))

    # --- Re-planning and the joints -----------------------------------------

    def _step(self, context, state) -> None:
        j = int(round(context.get_time() / self._dt))
        i = j - self._start
        held = self._held(context)
        k = self._config.replan_every
        settle = self._config.settle_time / self._dt
        if settle < i < len(self._reference) - 1 and i % k == 0:
            held = self._replan(context, held, i)
        if held.dirty_from <= j + 1 < len(held.q):
            held = self._joints_at(held, j + 1)
        state.get_mutable_abstract_state(self._held_index).set_value(held)

    def _replan(self, context, held: _Held, i: int) -> _Held:
        """Re-plan from plan sample i + 1 on (the commands up to it sent)."""
        start = time.perf_counter()
        config = self._config
        n = len(self._reference)
        s = i + 1
        e = n if config.horizon == 0 else min(n, s + config.horizon)
        ref = self._reference
        correction = self._clipped(self.correction(context))
        shift = correction_height(
            correction, self._origin, ref.x[i:], ref.y[i:]
        ) - correction_height(
            held.tail_correction, self._origin, ref.x[i:], ref.y[i:]
        )
        # Targets: the held plan moved with the correction, the window's
        # solution over it; what is sent ramps towards them (``_ramp``).
        z = held.z.copy()
        z[s:] += shift[1:]
        psi = held.psi.copy()
        force, d, width = held.force.copy(), held.d.copy(), held.width.copy()
        depth = float(self._tip_port.Eval(context)[0])
        d0 = depth + float(held.d[s] - held.d[i])
        status = "held plan moved with the correction"
        if e - s >= 2:
            window = ReferenceStroke(
                ref.t[s:e], ref.x[s:e], ref.y[s:e], ref.width[s:e]
            )
            warm = plan_from_states(
                window.t, window.x, window.y, z[s:e], psi[s:e],
                force[s:e], d[s:e], width[s:e],
            )  # fmt: skip
            planner = self._planner
            try:
                result = plan_stroke(
                    window,
                    dc.replace(self._tool, d0=max(d0, 0.0)),
                    self._model,
                    surface=corrected_map(
                        self._surface, correction, self._origin
                    ),
                    config=dc.replace(
                        planner,
                        force_tolerance=(
                            planner.force_tolerance
                            if config.force_tolerance is None
                            else config.force_tolerance
                        ),
                    ),
                    warm_start=warm,
                    log_unreachable=False,
                    # A window short of the stroke's end is pulled to the
                    # open-loop plan's force, sample by sample: that plan
                    # chose it for the wear beyond the window.
                    nominal_force=None
                    if e == n and config.force_tolerance is None
                    else np.clip(
                        self._open_force[s:e],
                        planner.min_force,
                        planner.max_force,
                    ),
                    # A held lean: z is planned for the psi that is sent.
                    hold_psi=not self._turns,
                    # From the height last sent, moved with the
                    # correction: the force it pressed with.
                    z_before=float(held.z[i] + shift[0]),
                    deadline=None
                    if config.budget is None
                    else start + config.budget,
                )
            except PlanningError as error:
                status = f"kept the held plan: {error}"
            else:
                z[s:e] = result.plan.z
                # psi keeps the held plan's sign: the width is the same.
                sign = np.where(psi[s:e] < 0, -1.0, 1.0)
                psi[s:e] = sign * np.abs(result.plan.psi)
                force[s:e] = result.plan.force
                d[s:e] = result.plan.d
                width[s:e] = result.plan.width
                status = str(result.stats["status"])
        z[s:] = self._in_contact(context, correction, s, z[s:])
        z, psi, heading = self._ramp(held, s, z, psi)
        record = Replan(
            sample=i,
            count=e - s,
            d0=d0,
            offset=float(
                correction_height(correction, self._origin, ref.x[s], ref.y[s])
            ),
            wall_time=time.perf_counter() - start,
            status=status,
        )
        return dc.replace(
            held,
            z=z,
            psi=psi,
            heading=heading,
            force=force,
            d=d,
            width=width,
            tail_correction=correction,
            dirty_from=min(held.dirty_from, self._start + s),
            replans=(*held.replans, record),
        )

    def _ramp(self, held, s, z, psi):
        """(z, psi, heading) sent from sample s on: their departure from
        the open-loop plan moves towards the targets' (``z``, ``psi``) from
        the last sample sent's at most ``z_rate`` and ``heading_rate`` (0:
        the heading held), and z and the heading no faster than the
        planner's bounds: a lean turned fast throws the tip sideways."""
        config, planner, dt = self._config, self._planner, self._dt
        open_z, open_psi, open_heading = self._open
        sent_z = held.z.copy()
        sent_z[s:] = open_z[s:] + _rate_limited(
            z[s:] - open_z[s:],
            held.z[s - 1] - open_z[s - 1],
            config.z_rate * dt,
            planner.max_z_speed * dt,
            open_z[s - 1 :],
        )
        sent_psi, heading = held.psi.copy(), held.heading.copy()
        if self._turns:
            turn = _rate_limited(
                psi[s:] - open_psi[s:],
                held.psi[s - 1] - open_psi[s - 1],
                config.heading_rate * dt,
                planner.max_psi_rate * dt,
                open_heading[s - 1 :],
            )
            sent_psi[s:] = open_psi[s:] + turn
            heading[s:] = open_heading[s:] + turn
        return sent_z, sent_psi, heading

    def _in_contact(self, context, correction, s, z) -> np.ndarray:
        """Targets ``z`` (m, samples s on) no higher than the open-loop
        plan's or the paper's lower confidence bound (the corrected map
        less ``contact_confidence`` SDs of the estimate), whichever is
        higher: the loop lifts the tip only as far as it is sure of."""
        ref = self._reference
        x, y = ref.x[s:], ref.y[s:]
        covariance = (
            context.get_discrete_state(self._estimate_index)
            .value()[3:]
            .reshape(3, 3)
        )
        sd = correction_sd(covariance, self._origin, x, y)
        lowest = (
            self._surface.height(x, y)
            + correction_height(correction, self._origin, x, y)
            - self._config.contact_confidence * sd
        )
        return np.minimum(z, np.maximum(lowest, self._open[0][s:]))

    def _clipped(self, correction) -> np.ndarray:
        """The correction, scaled so |h| <= max_correction on the stroke."""
        ref = self._reference
        h = correction_height(correction, self._origin, ref.x, ref.y)
        peak = float(np.max(np.abs(h)))
        limit = self._config.max_correction
        return correction * (limit / peak if peak > limit else 1.0)

    def _joints_at(self, held: _Held, j: int) -> _Held:
        """Run sample j's joints by IK from sample j - 1's."""
        n = len(self._reference)
        i = j - self._start
        layout = self._layout
        back = self._return_start
        if j >= back:
            # The return home, from where the lift-off ended.
            blend = quintic_blend((j - back + 1) / (len(held.q) - back))
            joints = held.q.copy()
            lifted = held.q[back - 1]
            joints[j] = lifted + blend * (layout.home - lifted)
            return dc.replace(held, q=joints, dirty_from=j + 1)
        if i < n:
            ref = self._reference
            p = np.array([ref.x[i], ref.y[i], held.z[i]])
            heading = held.heading[i]
            label = f"closed-loop plan sample {i} (t = {ref.t[i]:.3f} s)"
        else:
            # The lift-off: straight up from where the stroke ended.
            up = self._return_start - self._start - n
            rise = (i - n + 1) / up * layout.motion.hover_height
            last = n - 1
            p = np.array(
                [self._reference.x[last], self._reference.y[last], 0.0]
            )
            p[2] = held.z[last] + rise
            heading = held.heading[last]
            label = f"closed-loop lift-off sample {i - n}"
        X = layout.X_BP @ frames.X_P_tool0_for_tip(p, heading, layout.X_tool0_T)
        q, error = kinematics.solve_ik(X.GetAsMatrix4(), held.q[j - 1])
        if error > IK_TOLERANCE:
            raise InputError(
                f"{label} is unreachable for the UR5e (IK error {error:.3g})."
            )
        kinematics.check_joint_limits(q, label)
        speed = np.abs(q - held.q[j - 1]) / self._dt
        limit = SPEED_MARGIN * kinematics.VELOCITY_LIMIT
        if np.any(speed > limit):
            k = int(np.argmax(speed - limit))
            raise InputError(
                f"{label}: {kinematics.JOINT_NAMES[k]} at {speed[k]:.3f} "
                f"rad/s, over {limit:.3f} rad/s."
            )
        joints = held.q.copy()
        joints[j] = q
        return dc.replace(held, q=joints, dirty_from=j + 1)

    def _calc_command(self, context, output) -> None:
        q = self._held(context).q
        s = context.get_time() / self._dt
        j = min(max(int(math.floor(s + 1e-9)), 0), len(q) - 2)
        rate = (q[j + 1] - q[j]) / self._dt
        fraction = min(max(s - j, 0.0), 1.0)
        command = q[j] + fraction * (q[j + 1] - q[j])
        if self._feedforward > 0 and s < len(q) - 1:
            command = command + self._feedforward * rate
        output.SetFromVector(command)


def _rate_limited(target, start: float, step: float, bound: float, base):
    """``target`` followed from ``start`` (the sample already sent) moving
    at most ``step`` per sample, and no more than keeps ``base[1:]`` plus
    it within ``bound`` of the sample before (``base`` starts at the sample
    sent)."""
    room = np.clip(bound - np.abs(np.diff(base)), 0.0, step)
    out = np.empty(len(target))
    previous = float(start)
    for m, value in enumerate(target):
        low, high = previous - room[m], previous + room[m]
        previous = min(max(float(value), low), high)
        out[m] = previous
    return out


def _headings(plan: Plan, gamma: float) -> np.ndarray:
    from drawing_drake.planning.motion import plan_headings

    return plan_headings(plan, gamma)
