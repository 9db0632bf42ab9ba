"""The ``himos_msgs/action/Survey`` action of ``himos mission --serve`` (issue 25): each goal a
mission flown by :meth:`himos_sim.mission_control.MissionControl.run` with the server's settings."""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

from himos_core.ros import topics as T
from himos_core.ros.common import StopRequest
from himos_sim.mission_control import POLL, MissionControl, MissionSpec, Outcome


class SurveyServer:
    """``himos_msgs/action/Survey`` on ``<namespace>/himos/survey``: one goal at a time (another
    is rejected while a mission flies), each flown by :meth:`MissionControl.run` with the server's
    planner, map, seed and mode; feedback at 1 Hz; a cancel is a graceful stop (outcome CANCELED,
    the bag complete).  ``template`` holds the server's settings; each goal gets its own bag
    ``<bag root>/survey_<n>`` and log folder.

    rclpy's single-threaded executor cannot wait inside an execute callback and still take a
    cancel request, and a coroutine that awaits re-runs in a busy loop (ros2/rclpy#1452), so the
    goal is deferred as rclpy's examples do (server_defer.py): the accept callback marks it
    executing and hands it to a worker thread, which flies the mission and finally lets rclpy run
    a short execute callback that returns the result.
    """

    def __init__(self, control: MissionControl, template: MissionSpec, bag_root: Path, stop: StopRequest):
        from rclpy.action import ActionServer, CancelResponse, GoalResponse

        from himos_msgs.action import Survey

        self.control, self.template, self.bag_root, self.stop = control, template, Path(bag_root), stop
        self.Survey = Survey
        self._busy = threading.Lock()
        self._count = 0
        self._current: tuple | None = None             # (goal handle, StopRequest) of the running goal
        self._threads: list[threading.Thread] = []
        self._GoalResponse, self._CancelResponse = GoalResponse, CancelResponse
        self.server = ActionServer(control.follower.node, Survey, T.SURVEY.rel, execute_callback=self._conclude,
                                   goal_callback=self._on_goal, cancel_callback=self._on_cancel,
                                   handle_accepted_callback=self._on_accepted)

    def _on_goal(self, goal):
        if not self._busy.acquire(blocking=False):
            return self._GoalResponse.REJECT          # one mission at a time
        if self.stop:
            self._busy.release()
            return self._GoalResponse.REJECT
        return self._GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle):
        return self._CancelResponse.ACCEPT

    def _on_accepted(self, goal_handle) -> None:
        from rclpy.action.server import GoalEvent

        goal_handle._update_state(GoalEvent.EXECUTE)   # executing from now on (class docstring)
        thread = threading.Thread(target=self._fly, args=(goal_handle,), name="survey", daemon=True)
        self._threads.append(thread)
        thread.start()

    def _fly(self, goal_handle) -> None:
        Survey = self.Survey
        goal = goal_handle.request
        result = Survey.Result(outcome=Survey.Result.OUTCOME_FAILED)
        try:
            self._count += 1
            bag = self.bag_root / f"survey_{self._count:03d}_{time.strftime('%Y%m%d-%H%M%S')}"
            spec = MissionSpec(**{**self.template.__dict__, "budget": float(goal.budget),
                                  "start": list(goal.start) or None, "area": list(goal.area) or None,
                                  "bag": str(bag), "log_dir": None})
            stop = StopRequest()
            self._current = (goal_handle, stop)
            watcher = threading.Thread(target=self._watch_cancel, args=(goal_handle, stop), daemon=True)
            watcher.start()

            def feedback(st, directive) -> None:
                fb = Survey.Feedback()
                if st is not None:
                    fb.t, fb.budget, fb.sampled = float(st.elapsed), float(st.budget), int(st.sampled)
                    fb.total_targets, fb.late_plans = int(st.total_targets), int(st.late_plans)
                else:
                    fb.budget = float(goal.budget)
                if directive is not None:
                    fb.has_directive, fb.directive = True, directive
                goal_handle.publish_feedback(fb)

            try:
                out = self.control.run(spec, stop, feedback=feedback,
                                       log=lambda line: print(line, file=sys.stderr, flush=True))
            except ValueError as exc:
                out = Outcome("failed", f"invalid goal: {exc}")
            code = {"finished": Survey.Result.OUTCOME_FINISHED, "stopped": Survey.Result.OUTCOME_CANCELED}
            result = Survey.Result(outcome=code.get(out.outcome, Survey.Result.OUTCOME_FAILED), message=out.reason,
                                   elapsed=out.elapsed, sampled=out.sampled, total_targets=out.total,
                                   ratio=out.ratio, late_plans=out.late, bag=out.bag)
            print(f"himos mission: goal {self._count}: {out.outcome}{': ' + out.reason if out.reason else ''}; "
                  f"sampled {out.sampled} / {out.total}; bag {out.bag}", file=sys.stderr, flush=True)
        except Exception as exc:  # noqa: BLE001 - the goal must still get its result
            result.message = f"server error: {exc!r}"
        finally:
            self._current = None
            goal_handle._himos_result = result
            # The result goes out through rclpy's own execute path, now quick (class docstring).
            self.server.notify_execute(goal_handle, None)
            self._busy.release()

    def _watch_cancel(self, goal_handle, stop: StopRequest) -> None:
        while not stop.event.wait(POLL):
            if goal_handle.is_cancel_requested:
                stop.request("goal cancelled")
            elif self.stop:
                stop.request(f"server {self.stop.reason}", self.stop.signal)

    def _conclude(self, goal_handle):
        result = getattr(goal_handle, "_himos_result", None) or self.Survey.Result(
            outcome=self.Survey.Result.OUTCOME_FAILED, message="no result")
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.outcome == self.Survey.Result.OUTCOME_FINISHED:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    @property
    def busy(self) -> bool:
        return self._current is not None

    def wait(self, timeout: float) -> None:
        for thread in self._threads:
            thread.join(timeout)

    def destroy(self) -> None:
        self.server.destroy()
