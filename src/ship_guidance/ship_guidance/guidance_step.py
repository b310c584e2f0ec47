"""Guidance as one pure step object (no rclpy): pose at t_k -> reference at t_k, twist at
t_k -> mission state.

Per-step rules owned here (the node only converts messages):

* a pose with the stamp already answered gets the same reference again (a lockstep repeat);
* a pose is rejected and counted when its stamp is outside the ``Time`` range, older than
  the last step, or newer than the clock by more than the tolerance (it never becomes the
  last step), when it is not finite, or in the wrong frame;
* the switcher advances at most once per accepted pose; the reference is the active
  waypoint or a lookahead point on its leg;
* the twist of the same step decides docked (thesis 1.3 criterion held ``hold_s``); the
  mission state (``underway`` -> ``docked``) is stamped with the sim time at which the
  criterion was met; a twist that comes before its step's pose is held and judged right
  after that pose (:meth:`GuidanceBlock.step_held_twist`), never against another step;
* the MPC's thrust need of step t_k is judged against guidance's own state *of step t_k*
  (pose and active waypoint as that step's pose left them, kept for :data:`STEPS_KEPT`
  steps), whichever step guidance is at when it arrives; a need stamped with a step guidance
  did not answer is refused and counted (``thrust_need_no_step``);
* output guard: a reference that is not finite (a finite but huge pose overflows the
  lookahead arithmetic) is replaced by the active waypoint itself and counted; diagnostics
  carry only finite numbers;
* the speed schedule (:mod:`ship_guidance.speed_schedule`) at the ship's distance along the
  route places the lookahead point (the ship following it keeps the schedule) and gives the
  step's ``guidance/speed_limit`` (contract 4: surge the least limit over the preview, sway
  capped by it).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common import frames
from ship_gnc_common.stamps import NS_PER_S, StampCheck, all_finite, finite_diagnostics
from ship_guidance.mission import Mission
from ship_guidance.reference_trajectory import ReferenceTrajectory
from ship_guidance.safety import SafetyMonitor
from ship_guidance.switcher import lookahead_reference

UNDERWAY, HOLDING, DOCKED, ABORTED = "underway", "holding", "docked", "aborted"
MISSION_STATES = (UNDERWAY, HOLDING, DOCKED, ABORTED)


@dataclass(frozen=True, slots=True)
class PoseInput:
    """``ship/pose``: stamp, frame and ``eta = [N, E, psi]`` (NED)."""

    stamp_ns: int
    frame_id: str
    eta: np.ndarray


@dataclass(frozen=True, slots=True)
class TwistInput:
    """``ship/twist``: stamp, frame and ``nu = [u, v, r]`` (FRD)."""

    stamp_ns: int
    frame_id: str
    nu: np.ndarray


@dataclass(frozen=True, slots=True)
class MissionState:
    """TEAM contract 3: the state, the sim time it was reached, why."""

    state: str
    stamp_ns: int
    reason: str

    @property
    def since_s(self) -> float:
        """Sim time (s) at which the state was reached."""
        return self.stamp_ns / NS_PER_S


@dataclass(frozen=True, slots=True)
class ReferenceOutput:
    """``guidance/reference`` for one step: ``eta_ref`` (NED), stamped t_k."""

    stamp_ns: int
    eta_ref: np.ndarray
    repeat: bool = False  # the answer to a repeated stamp (nothing advanced)
    switched: bool = False  # the active waypoint changed on this step
    speed_limit_mps: tuple[float, float] = (math.inf, math.inf)  # |surge|, |sway| (contract 4)
    path_step_ns: int = 0  # guidance/reference_path's spacing in time (its poses: GuidanceBlock.reference_path)


NEED_MAX_AGE_NS = 30 * NS_PER_S  # a thrust need older than guidance's step by more is stale (sim s)
NEED_MAX_SHARE = 100.0  # a need beyond this many thrust limits is malformed, not a need
STEPS_KEPT = 64  # steps whose pose and active waypoint are kept to judge their thrust needs by


@dataclass
class GuidanceBlock:
    """Switcher, reference mode and docked judgement behind one ``step`` per input."""

    mission: Mission
    future_tolerance_ns: int
    base_frame: str = "base_link"
    rejected: Counter = field(default_factory=Counter)
    non_finite_outputs: int = 0
    safety: SafetyMonitor | None = None  # corridor each step and the thrust-authority abort

    def __post_init__(self) -> None:
        self.cfg = self.mission.settings
        self.switcher = self.mission.switcher()
        self._stamps = StampCheck(self.future_tolerance_ns, self.rejected)
        self.last_stamp_ns: int | None = None
        self.last_reference: ReferenceOutput | None = None
        start = self.mission.scenario.start
        self.last_pose: tuple[float, float, float] = (float(start[0]), float(start[1]), float(start[2]))
        self.mission_state = MissionState(UNDERWAY, 0, "on the route")
        self.last_corridor: np.ndarray | None = None  # vertices (ENU) of this step's corridor
        self.trajectory = ReferenceTrajectory(self.mission.speed_schedule, self.mission.route.waypoints,
                                              self.cfg.trajectory)
        self._path_step_ns = round(self.cfg.trajectory.step_s * NS_PER_S)
        self._speed_mps = 0.0  # the ship's speed over ground at the last twist (the trajectory starts from it)
        self._steps: dict[int, tuple[float, float, int]] = {}  # stamp -> (x, y, active) after that step's pose
        self._need_verdicts: dict[int, bool] = {}  # stamp -> every thrust need of that step asked for the abort
        self._held_twist: TwistInput | None = None  # a twist that came before its step's pose
        self._path_of_step: tuple | None = None  # what the last step's reference path is computed from
        self._path: np.ndarray | None = None  # that path, once computed
        self._turn_leg: int | None = None  # the leg at whose end the ship has begun a turn in place
        self._start_turn: bool | None = None  # turning in place onto the first leg (None: no pose yet)
        self._start_turn_m = 0.0  # where along the route that turn is held (the first pose's projection)

    # --- inputs -------------------------------------------------------------------------
    def step_pose(self, pose: PoseInput, now_ns: int | None) -> ReferenceOutput | None:
        """The reference for ``pose``'s step, or None when the pose is rejected (counted)."""
        if pose.stamp_ns == self.last_stamp_ns and self.last_reference is not None:
            last = self.last_reference
            return ReferenceOutput(last.stamp_ns, last.eta_ref, repeat=True, speed_limit_mps=last.speed_limit_mps,
                                   path_step_ns=last.path_step_ns)
        reason = self._stamps.check(pose.stamp_ns, self.last_stamp_ns, now_ns)
        if reason is None and not all_finite(pose.eta):
            reason = "non_finite"
        if reason is None and pose.frame_id != self.cfg.map_frame:
            reason = "wrong_frame"
        if reason is not None:
            self.rejected[f"pose_{reason}"] += 1
            return None
        x, y, yaw = frames.pose_ned_to_enu(pose.eta)
        aborted = self.safety.aborted if self.safety is not None else None
        switched = self.switcher.advance(x, y, yaw) if aborted is None else False
        wp = self.switcher.active_waypoint
        schedule = self.mission.speed_schedule
        along = schedule.along(x, y, self.switcher.active)  # leg k of the route runs to waypoint k
        speed_limit = schedule.limits(along)
        surge = schedule.along_limit(along)  # the speed along the leg (sideways on an alongside's last leg)
        if self.safety is not None:
            self.last_corridor = self.safety.corridor(x, y, yaw, self.switcher.active, speed_limit[0])
        if aborted is not None:  # hold station at the stand-off point
            rx, ry, ryaw = aborted.stand_off
        elif self.cfg.reference_mode == "lookahead":
            rx, ry, ryaw = lookahead_reference(self.switcher.previous_xy, wp, x, y, self.cfg.lookahead_m,
                                               speed_limit_mps=surge, lead_s=self.cfg.reference_lead_s)
        else:
            rx, ry, ryaw = wp.x_m, wp.y_m, wp.yaw_rad
        eta_ref = frames.pose_enu_to_ned(rx, ry, ryaw)
        if not all_finite(eta_ref):  # output guard: the waypoint itself is finite by construction
            self.non_finite_outputs += 1
            eta_ref = frames.pose_enu_to_ned(wp.x_m, wp.y_m, wp.yaw_rad)
        if not all_finite(speed_limit):  # output guard: the schedule is finite by construction
            self.non_finite_outputs += 1
            speed_limit = (self.cfg.speed.arrival_mps, self.cfg.speed.arrival_mps)
        # the step's reference path, computed when asked for (reference_path): after the reference
        # has gone out, off the lockstep loop's critical path, and not at all where nobody follows it
        # a turn in place, once begun at the active leg's end, goes on until the leg is left
        # (the reference waits for the ship: a current setting it back does not restart the turn)
        if self._turn_leg != self.switcher.active:
            self._turn_leg = self.switcher.active if self.trajectory.at_turn(along, self.switcher.active) else None
        # a ship that starts headed far off its first leg turns onto it in place first, as the route
        # check sweeps it (the hull rotated about the start), until less than one step's turn is left
        # (held where it began: a current that sets the turning ship along the leg is worked back)
        if self._start_turn is None:
            self._start_turn = self.switcher.active == 0 and self.trajectory.needs_start_turn(yaw, 0)
            self._start_turn_m = along
        elif self._start_turn and (self.switcher.active != 0 or self.trajectory.start_turn_done(yaw, 0)):
            self._start_turn = False
        path_from = self._start_turn_m if self._start_turn else along
        self._path_of_step = (aborted, path_from, self.switcher.active, self._speed_mps, yaw, eta_ref,
                              self._turn_leg == self.switcher.active, surge, self._start_turn)
        self._path: np.ndarray | None = None
        out = ReferenceOutput(pose.stamp_ns, eta_ref, switched=switched, speed_limit_mps=speed_limit,
                              path_step_ns=self._path_step_ns)
        self.last_stamp_ns, self.last_reference, self.last_pose = pose.stamp_ns, out, (x, y, yaw)
        self._steps[pose.stamp_ns] = (x, y, self.switcher.active)
        while len(self._steps) > STEPS_KEPT:
            del self._steps[min(self._steps)]
        return out

    def reference_path(self) -> np.ndarray | None:
        """``guidance/reference_path`` of the step last answered: (steps + 1, 3) poses NED at
        ``t_k + j step_s`` (the stand-off point held after an abort); None before any step.
        Output guard: a path that is not finite becomes the step's set-point held (counted)."""
        if self._path is None and self._path_of_step is not None:
            aborted, along, active, speed_mps, yaw, eta_ref, turn_begun, cap, start_turn = self._path_of_step
            if aborted is not None:
                path = np.tile(frames.pose_enu_to_ned(*aborted.stand_off), (self.trajectory.steps + 1, 1))
            else:  # never faster along the route than the step's speed limit, which the MPC's rows hold
                path = frames.poses_enu_to_ned(self.trajectory.poses(along, active, speed_mps, yaw, turn_begun, cap,
                                                                     bool(start_turn)))
            if not all_finite(path):  # output guard: the set-point held instead
                self.non_finite_outputs += 1
                path = np.tile(eta_ref, (self.trajectory.steps + 1, 1))
            self._path = path
        return self._path

    def step_twist(self, twist: TwistInput) -> MissionState | None:
        """Judge docked on the twist of the step just answered; the new mission state when it
        changed, else None.  A twist of any other step is ignored (not an error: the pose of
        that step was rejected or has not come yet: one stamped after the last step answered
        is held for :meth:`step_held_twist`); a non-finite one is counted."""
        if twist.stamp_ns != self.last_stamp_ns or self.last_reference is None:
            if self.last_stamp_ns is None or twist.stamp_ns > self.last_stamp_ns:
                self._held_twist = twist  # its pose has not come yet (DDS orders no two topics)
            return None
        if not all_finite(twist.nu):
            self.rejected["twist_non_finite"] += 1
            return None
        if twist.frame_id != self.base_frame:
            self.rejected["twist_wrong_frame"] += 1
            return None
        x, y, yaw = self.last_pose
        self._speed_mps = math.hypot(twist.nu[0], twist.nu[1])
        was_docked = self.switcher.docked
        self.switcher.check_docked(twist.stamp_ns / NS_PER_S, x, y, yaw, math.hypot(twist.nu[0], twist.nu[1]))
        if self.switcher.docked and not was_docked:
            c = self.switcher.docking
            self.mission_state = MissionState(
                DOCKED, twist.stamp_ns,
                f"within {c.position_m:g} m and {math.degrees(c.heading_rad):g} deg of the berth below "
                f"{c.speed_mps:g} m/s for {c.hold_s:g} s")
            return self.mission_state
        return None

    def step_held_twist(self) -> MissionState | None:
        """Judge a held twist (one that came before its pose) once that pose is answered: as
        :meth:`step_twist`; None when none is held for the step answered."""
        twist = self._held_twist
        if twist is None or twist.stamp_ns != self.last_stamp_ns:
            return None
        self._held_twist = None
        return self.step_twist(twist)

    def step_thrust_need(self, need_frd: np.ndarray, stamp_ns: int) -> MissionState | None:
        """Compare the MPC's thrust need of step ``stamp_ns`` with the limits, at guidance's
        pose and active waypoint of that step; the new mission state on an abort."""
        if self.safety is None or self.mission_state.state in (DOCKED, ABORTED):
            return None
        problem = self._need_problem(need_frd, stamp_ns)
        if problem is None and stamp_ns not in self._steps:
            problem = "no_step"  # not a step guidance answered: nothing to judge it by
        if problem is not None:  # a need that is not this ship's, now: counted, never an abort
            self.rejected[f"thrust_need_{problem}"] += 1
            return None
        x, y, active = self._steps[stamp_ns]
        reason = self.safety.need_beyond_share(need_frd, active)
        # a step asks for the abort only while every need it got does (two needs for one step
        # that disagree: another process publishes them too, and neither is believed)
        self._need_verdicts[stamp_ns] = self._need_verdicts.get(stamp_ns, True) and reason is not None
        while len(self._need_verdicts) > STEPS_KEPT:
            del self._need_verdicts[min(self._need_verdicts)]
        if reason is None or self._beyond_share_streak(stamp_ns) < self.safety.settings.abort_confirm_steps:
            return None
        abort = self.safety.abort(reason, need_frd, active, x, y)
        self.mission_state = MissionState(ABORTED, stamp_ns, abort.reason)
        return self.mission_state

    def _beyond_share_streak(self, stamp_ns: int) -> int:
        """The steps guidance answered up to ``stamp_ns``, newest first, whose needs all asked
        for the abort, counted until one did not or got no need (``abort.confirm_steps``: one
        message of another process stamped with a step cannot abort)."""
        count = 0
        for stamp in sorted((s for s in self._steps if s <= stamp_ns), reverse=True):
            if not self._need_verdicts.get(stamp, False):
                break
            count += 1
        return count

    def _need_problem(self, need_frd: np.ndarray, stamp_ns: int) -> str | None:
        """``stale`` for a need not stamped near the step guidance is at (within
        :data:`NEED_MAX_AGE_NS` before it, :attr:`future_tolerance_ns` after it: a need stamped 0
        would start the abort hold 57 years early), ``out_of_range`` for one beyond
        :data:`NEED_MAX_SHARE` times the thrust limit (no current or wind in the plant's ranges
        needs that), else None."""
        if self.last_stamp_ns is None or not (self.last_stamp_ns - NEED_MAX_AGE_NS <= stamp_ns
                                              <= self.last_stamp_ns + self.future_tolerance_ns):
            return "stale"
        limit = np.maximum(np.abs(self.safety.u_max), np.abs(self.safety.u_min))
        if not np.all(np.abs(np.asarray(need_frd, dtype=float)) <= NEED_MAX_SHARE * limit):
            return "out_of_range"
        return None

    def abort_held(self, now_ns: int) -> bool:
        """Aborted and the stand-off point held for ``abort.hold_s``: the run may end."""
        return (self.mission_state.state == ABORTED and self.safety is not None
                and now_ns - self.mission_state.stamp_ns >= round(self.safety.settings.abort_hold_s * NS_PER_S))

    # --- outputs ------------------------------------------------------------------------
    def diagnostics(self) -> dict[str, str]:
        """Counters and progress as diagnostic values, every number finite (output guard)."""
        x, y, _ = self.last_pose
        values = {"active_index": str(self.switcher.active), "waypoints": str(len(self.switcher.waypoints)),
                  "switches": str(self.switcher.switches), "docked": str(self.switcher.docked).lower(),
                  "mission_state": self.mission_state.state,
                  "distance_to_go_m": f"{self.switcher.distance_to_go(x, y):.1f}",
                  "route_min_clearance_m": f"{self.mission.route.min_clearance_m:.2f}",
                  "rejected": str(sum(self.rejected.values())),
                  "non_finite_outputs": str(self.non_finite_outputs)}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        if self.safety is not None:  # corridors that could not be grown, and steps answered by the last one
            values["corridor_failures"] = str(self.safety.corridor_failures)
            values["corridor_reused"] = str(self.safety.corridor_reused)
        kept, dropped = finite_diagnostics(values)
        if dropped:
            kept["non_finite_values_dropped"] = str(dropped)
        return kept
