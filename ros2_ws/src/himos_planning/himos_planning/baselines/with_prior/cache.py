"""With Prior's route cache: a counted route, stored under a key of everything it is a function of.

**Route cache.**  A counted route is stored, and found again, under a key of everything it is
a function of: the map's substrate and grid (SHA-256 of the bits), the graph's split state, the
start position, the mission budget, the with_prior values the counted solve reads (all but
``time_limit_s``, ``ils_share`` and ``safety_limit_s``, which only matter when the clock binds -
such routes are not stored), the global-planner values that shape the graph, the rewards and
the ILS (``macro_size, micro_size, split_threshold, beta, c, seed, grasp_rcl_size,
perturb_max``), the source text of the code that computes it (:func:`route_sources`: the route
solve, :mod:`.route` and :mod:`.ortools_op`, and every module of the global planner package,
subpackages included: graph, node statistics, reward, the ILS and its compiled moves) and the
OR-Tools, numpy and numba versions.  The cache's own code, the follower and the planner are not in
the key: they do not change a route (a change to the files' layout or key bumps
:data:`CACHE_VERSION`).  One JSON file per key in ``$HIMOS_CACHE_DIR/with_prior/``; without
``HIMOS_CACHE_DIR``, ``$XDG_CACHE_HOME/himos/with_prior/``, by default ``~/.cache/himos/with_prior/``.
``HIMOS_CACHE_DIR=off`` (or empty) disables the cache.  Deleting the folder is always safe.  A file that cannot be read, or whose key, checksum, node ids, reward
or length do not match what the current inputs give, prints one warning line and the route is
solved again (and the file rewritten); a file that cannot be written prints one warning line.
:class:`~.planner.WithPriorPlanner` uses the cache; :func:`~.route.plan_prior_route` only with
``cache=True``.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from himos_core.params import Params
from himos_core.world.grid import SeabedWorld
from himos_planning.global_planner import MultiResolutionGraph
from himos_planning.global_planner.op.problem import path_length

#: Version of the cache files' layout and key; bump it when either changes.
CACHE_VERSION = 2
#: The with_prior / global_planner values a counted route depends on (module docstring).
ROUTE_WITH_PRIOR_KEYS = ("ortools_solution_limit", "ils_grasp_starts", "ils_max_iterations", "ils_patience",
                         "ils_work_budget", "route_c")
ROUTE_GLOBAL_KEYS = ("macro_size", "micro_size", "split_threshold", "beta", "seed", "grasp_rcl_size",
                     "perturb_max")
#: The code a counted route is a function of, whose text keys the cache (an edit invalidates it):
#: the route solve (the rewards, the ILS call, OR-Tools and the choice between their routes) ...
ROUTE_MODULES = ("route.py", "ortools_op.py")
#: ... and every module of the global planner package (graph, node statistics, reward, the ILS and
#: its compiled moves, and any added), subpackages included.
ROUTE_PACKAGES = ("himos_planning.global_planner",)


def route_cache_dir() -> Path | None:
    """Folder of the cached routes: ``$HIMOS_CACHE_DIR/with_prior``, else
    ``${XDG_CACHE_HOME:-~/.cache}/himos/with_prior``; None when ``HIMOS_CACHE_DIR`` is ``off``,
    ``none``, ``0`` or empty (no cache)."""
    env = os.environ.get("HIMOS_CACHE_DIR")
    if env is not None:
        if env.strip().lower() in ("", "off", "none", "0"):
            return None
        return Path(env).expanduser() / "with_prior"
    base = os.environ.get("XDG_CACHE_HOME") or "~/.cache"
    return Path(base).expanduser() / "himos" / "with_prior"


def route_sources() -> list[tuple[str, Path]]:
    """``(name, file)`` of every source file whose text keys the cache: :data:`ROUTE_MODULES`
    (beside this file, named ``with_prior/<file>``) and every module of :data:`ROUTE_PACKAGES`,
    its subpackages included (named by the path below the package's parent, e.g.
    ``global_planner/op/ils.py``)."""
    import importlib

    here = Path(__file__).parent
    files = [(f"{here.name}/{name}", here / name) for name in ROUTE_MODULES]
    for package in ROUTE_PACKAGES:
        root = Path(importlib.import_module(package).__file__).parent
        files += [(f.relative_to(root.parent).as_posix(), f) for f in sorted(root.rglob("*.py"))]
    return files


@functools.lru_cache(maxsize=1)
def _code_sha256() -> str:
    h = hashlib.sha256()
    for name, f in route_sources():
        h.update(name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def _sha256_bits(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a, dtype=bool)
    return hashlib.sha256(repr(a.shape).encode() + np.packbits(a).tobytes()).hexdigest()


def route_key_inputs(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params, start: np.ndarray,
                     budget: float, exclude=()) -> dict:
    """Everything a counted route is a function of (module docstring), as a JSON-able mapping."""
    import ortools

    g = graph.grid
    xy = np.asarray(start, dtype=float).reshape(-1)[:2]
    return {
        "version": CACHE_VERSION,
        "substrate_sha256": _sha256_bits(truth.substrate),
        "grid": [int(g.width), int(g.height), float(g.resolution), float(g.origin_x), float(g.origin_y)],
        "split_sha256": _sha256_bits(graph.split),
        "start_xy": [float(xy[0]), float(xy[1])],
        "budget_s": float(budget),
        "exclude": sorted(int(i) for i in exclude),
        "with_prior": {k: getattr(params.with_prior, k) for k in ROUTE_WITH_PRIOR_KEYS},
        "global_planner": {k: getattr(params.global_planner, k) for k in ROUTE_GLOBAL_KEYS},
        "code_sha256": _code_sha256(),
        "ortools": ortools.__version__,
        "numpy": np.__version__,
        "numba": _version("numba"),               # the ILS's compiled moves
    }


def digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True).encode()).hexdigest()


def route_key(graph: MultiResolutionGraph, truth: SeabedWorld, params: Params, start: np.ndarray,
              budget: float, exclude=()) -> str:
    """The cache key of a counted route: SHA-256 of :func:`route_key_inputs`."""
    return digest(route_key_inputs(graph, truth, params, start, budget, exclude))


#: The :class:`~.route.PriorRoute` fields a cache file keeps beside the route's node ids.
STORED = ("reward", "length", "d_rem", "n_nodes", "solver", "ils_reward", "ortools_reward", "mode", "clock_bound",
          "ils_s", "ils_iterations", "ils_work", "ortools_s", "ortools_solutions", "first_solve_s")


def warn(message: str) -> None:
    """One warning line on stderr (the cache's, and the route solve's when its safety net binds)."""
    print(f"with_prior: warning: {message}", file=sys.stderr, flush=True)


def store(path: Path, key: str, inputs: dict, route) -> None:
    """Write ``route`` (a :class:`~.route.PriorRoute`: its node ids and :data:`STORED` fields) under
    ``key`` to ``path``, atomically; one warning line if it cannot be written."""
    body = {"ids": [int(i) for i in route.ids], **{k: getattr(route, k) for k in STORED}}
    doc = {"version": CACHE_VERSION, "key": key, "inputs": inputs, "route": body, "route_sha256": digest(body)}
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem[:16]}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh, indent=1)
        os.replace(tmp, path)            # atomic: a reader never sees half a file
    except OSError as exc:
        warn(f"route cache {path}: not written ({exc.strerror or exc}); the route is solved each time")
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def load(path: Path, key: str, ids: np.ndarray, r: np.ndarray, xy: np.ndarray, pts_all: np.ndarray,
          d_rem: float) -> dict | None:
    """The stored route, checked against the current inputs; None (and one warning line) if the file
    is unreadable or does not match; None without a word if there is none."""
    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        warn(f"route cache {path}: unreadable ({exc.strerror or exc}); solving the route again")
        return None
    try:
        doc = json.loads(raw_bytes.decode("utf-8"))
        body = doc["route"]
        if doc.get("version") != CACHE_VERSION or doc.get("key") != key:
            raise ValueError("its key is not this route's")
        if doc.get("route_sha256") != digest(body):
            raise ValueError("checksum mismatch")
        raw = body["ids"]
        if not all(isinstance(i, int) and not isinstance(i, bool) for i in raw):
            raise ValueError("node ids are not integers")
        route_ids = np.asarray(raw, dtype=np.int64)
        pos = np.searchsorted(ids, route_ids)
        if (route_ids.size and (pos.max() >= ids.size or np.any(ids[np.minimum(pos, ids.size - 1)] != route_ids))
                or np.unique(route_ids).size != route_ids.size):
            raise ValueError("node ids are not distinct micro regions of this graph")
        reward = float(r[pos].sum())
        length = path_length(xy, pts_all[pos], np.arange(pos.size))
        if reward != body["reward"] or length != body["length"] or length > d_rem + 1e-6 or np.any(r[pos] <= 0):
            raise ValueError("its reward or length is not what the map gives")
        for k in STORED:
            body[k]                                           # noqa: B018  (present)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        warn(f"route cache {path}: corrupt ({exc}); solving the route again")
        return None
    return {**body, "pos": pos}
