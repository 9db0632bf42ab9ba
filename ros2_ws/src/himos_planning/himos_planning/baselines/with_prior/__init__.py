"""With Prior: the upper-bound baseline of HIMoS Sec. VI (knows the true substrate density).

The map is tiled by the global planner's 2 m micro regions, each rewarded by Eq. (5) with the
*true* hard-substrate fraction of its region; one orienteering route is solved offline from the
start under D_rem = T_total / route_c and flown by HIMoS's local planner: the paper's baseline
"computes a global Orienteering Problem (OP) route offline using standard solvers, and executes
using the same receding-horizon Local Planner as HIMoS" (Sec. VI).  The parts, in that order:

* :mod:`.route`       the offline route: the micro graph, the true rewards, the ILS and then OR-Tools,
  the better route kept (:func:`~.route.plan_prior_route`);
* :mod:`.ortools_op`  the OR-Tools open-path OP the ILS route is improved with;
* :mod:`.cache`       the route cache: a counted route stored under a key of everything it depends on;
* :mod:`.follower`    :class:`~.follower.RouteFollower`, the global planner's interface over the fixed
  route (and the re-solve);
* :mod:`.planner`     :class:`~.planner.WithPriorPlanner`, HIMoS's hierarchy with the follower in
  place of the global planner (the registry's ``with_prior`` and ``with_prior_paper``).
"""
