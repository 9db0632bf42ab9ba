"""The experiment harness of HIMoS Sec. VI: ``himos bench`` (run the protocol) and ``himos report``.

* :mod:`.bench`   planners x maps x start poses x budgets, one seeded run per key, in parallel
  worker processes (or on a Dask cluster), one JSON file per finished run, resumable.
* :mod:`.report`  reads a results folder and writes ``report.md`` with the paper's figures, one
  module per figure (the drawing they share: :mod:`.figures`; planner names and colours:
  :mod:`.labels`), the final-ratio tables, the paired statistics against HIMoS and the paper's
  claims (:mod:`.stats` and :mod:`.paper_claims` compute, :mod:`.claims` writes the markdown).
* :mod:`.tuning`  ``himos tune``: one tuning procedure for every planner, on the tuning maps only.
* :mod:`.compare` ``himos compare``: one planner's runs in two folders (an option against a reference);
  the candidates' figure of both commands: :mod:`.candidates`.
* :mod:`.verify`  ``himos verify``: re-fly runs of a folder here and compare them bit for bit.
* :mod:`.fleet_report` ``himos fleet-report``: a fleet's team against one vehicle with N times the time.
"""


def add_subcommands(sub) -> None:
    """Register ``himos bench``, ``himos report``, ``himos tune``, ``himos compare`` and ``himos
    verify`` (called by :mod:`himos_sim.cli`)."""
    from himos_sim.experiments import bench, compare, fleet_report, report, tuning, verify

    bench.add_subcommand(sub)
    report.add_subcommand(sub)
    tuning.add_subcommand(sub)
    compare.add_subcommand(sub)
    verify.add_subcommand(sub)
    fleet_report.add_subcommand(sub)
