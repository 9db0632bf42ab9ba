"""``SolveOP`` (HIMoS Sec. IV-C, Alg. 1 line 11): the budgeted orienteering problem of the global planner.

An open path from the vehicle through the nodes of V_opt that collects the most reward within the
distance budget D_rem, found by the Iterated Local Search the paper uses, initialised by randomised
greedy construction (GRASP, Feo & Resende 1995).  One module per stage:

* :mod:`.problem`       the problem, its result and the search state (the distance matrix with the
  vehicle position S and a virtual path end T);
* :mod:`.construction`  GRASP construction: insertion by reward / insertion-cost ratio;
* :mod:`.moves`         the local search's moves: 2-opt, relocate, replace;
* :mod:`.ils`           the Iterated Local Search that drives them, with its perturbation:
  :func:`~.ils.solve_op`;
* :mod:`.compiled`      the same construction and moves compiled with numba (issue 23), move for move
  the numpy methods above, which stay as the reference (``solve_op(..., compiled=False)``);
* :mod:`.exact`         the exact solvers the tests hold the ILS against.
"""
