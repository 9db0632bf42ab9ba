"""How the ``himos`` commands word an operating-system error in their one error line.

A command that cannot read or write a file ends with one ``<prog>: error: ...`` line and a non-zero
exit code, never a traceback; :func:`os_reason` is the part of that line that says why.  It lives
here, beside no command, because the ``himos maps`` command (:mod:`himos_sim.world.suite_cli`) and
its ``import`` sub-command (:mod:`himos_sim.world.import_cli`) both use it and the first registers
the second.
"""
from __future__ import annotations


def os_reason(exc: OSError) -> str:
    """The reason of ``exc`` and the file it names: ``"Permission denied 'out/x.png'"``."""
    where = f" '{exc.filename}'" if getattr(exc, "filename", None) else ""
    return f"{exc.strerror or exc.__class__.__name__}{where}"
