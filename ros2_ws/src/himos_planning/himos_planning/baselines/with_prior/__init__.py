"""With Prior: the upper-bound baseline of HIMoS Sec. VI (knows the true substrate density).

**Offline route.**  The map is tiled by the global planner's micro regions (2 m, Tab. I): the
:class:`MultiResolutionGraph` with every macro region split.  Each node's reward is Eq. (5) with
the *true* hard-substrate fraction of its region in place of the GP mean and zero sigma
(``calc_info_reward(rho_true, 0, area, ...)`` = rho_true x lambda^area), so it is on the same
scale as HIMoS's rewards.  One budgeted orienteering problem is solved from the start position
under D_rem = T_total / route_c (``with_prior.route_c``, issue 35; ``with_prior_paper`` takes
route_c = c, the paper's literal reading): an open path through the nodes with reward > 0
within D_rem of the start, maximising the collected reward, Euclidean length <= D_rem.

It "computes a global Orienteering Problem (OP) route offline using standard solvers, and executes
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
