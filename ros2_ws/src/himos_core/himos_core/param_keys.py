"""The parameter file as flat, documented keys: what the ROS parameters of the nodes are made of.

``local_planner.w_terminal`` for each value (:func:`flatten` / :func:`unflatten`), its comment in
the shipped file as description (:func:`param_docs`), the bounds of the two-sided values
(:data:`BOUNDS`), and the file as a ROS 2 params file (:func:`ros_params_file`).
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import fields
from pathlib import Path
from typing import Any, Mapping

from himos_core.params import Params, default_params_path

#: Two-sided bounds of the values that have them, as check() enforces them (the open or closed
#: ends are check()'s; a ROS descriptor gets the closed hull).  tests/test_ros_params.py checks that
#: a value outside each bound is rejected naming its key.
BOUNDS: dict[str, tuple[float, float]] = {
    "sensors.fls.fov_deg": (0.0, 360.0), "sensors.flc.fov_deg": (0.0, 360.0),
    "sensors.fls.error_slope": (0.0, 0.5), "sensors.flc.error_slope": (0.0, 0.5),
    "belief.prior": (0.0, 1.0), "local_planner.delta": (0.0, 1.0),
    "global_planner.split_threshold": (0.0, 0.25), "global_planner.gp_prior_mean": (0.0, 1.0),
    "mcts.discount": (0.0, 1.0), "mcts.rollout_forward": (0.0, 1.0), "with_prior.ils_share": (0.0, 1.0),
    "fleet.route_discount": (0.0, 1.0),
}


def flatten(params: Params) -> dict[str, float | int | str]:
    """Every value of ``params`` under its dotted key (``local_planner.w_terminal``), in file order."""
    out: dict[str, float | int | str] = {}

    def walk(obj: Any, prefix: str) -> None:
        for f in fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value, f"{prefix}{f.name}.")
            else:
                out[prefix + f.name] = value

    walk(params, "")
    return out


def unflatten(values: Mapping[str, Any]) -> dict:
    """The nested mapping of dotted keys, as :func:`params_from_dict` reads it."""
    out: dict = {}
    for key, value in values.items():
        node = out
        *path, last = key.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[last] = value
    return out


@functools.lru_cache(maxsize=8)
def param_docs(path: str | Path | None = None) -> dict[str, str]:
    """The description of each dotted key: its comment in the parameter file (the inline comment,
    else the comment lines just above it, else its section's comment)."""
    path = Path(path) if path is not None else default_params_path()
    docs: dict[str, str] = {}
    stack: list[tuple[int, str]] = []          # (indent, key) of the open mappings
    pending: list[str] = []                    # the comment block being read
    block = ""                                 # the last block, for the run of keys below it
    for raw in path.read_text().splitlines():
        text = raw.strip()
        if not text:
            pending, block = [], ""
            continue
        indent = len(raw) - len(raw.lstrip())
        if text.startswith("#"):
            pending.append(text.lstrip("# ").strip())
            continue
        body, _, comment = raw.partition("#")
        key, sep, value = body.strip().partition(":")
        if not sep:
            continue
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if pending:
            block, pending = " ".join(pending), []
        dotted = ".".join([k for _, k in stack] + [key.strip()])
        parent = ".".join(k for _, k in stack)
        docs[dotted] = comment.strip() or block or docs.get(parent, "")
        value = value.strip()
        if value.startswith("{"):                 # a flow mapping: its keys share the comment
            for item in value.strip("{}").split(","):
                sub = item.split(":")[0].strip()
                if sub:
                    docs[f"{dotted}.{sub}"] = docs[dotted]
        elif not value:
            stack.append((indent, key.strip()))
            block = ""
    return docs


def ros_params_file(params: Params, nodes: str = "/**") -> dict:
    """The values of ``params`` as a ROS 2 params file (``--ros-args --params-file``): every key
    dotted, under ``ros__parameters`` of ``nodes`` (``/**`` = every node)."""
    return {nodes: {"ros__parameters": flatten(params)}}


@functools.lru_cache(maxsize=1)
def param_ranges() -> dict[str, tuple[float, float]]:
    """The range of every value that has one: :data:`BOUNDS`, and ``[0, max]`` for each value the
    parser rejects at -1 (the positive and non-negative ones, found by asking the parser, so the
    ranges cannot drift from its checks).  Values that may be negative (mounts, l_min) have none."""
    import sys

    from himos_core.params import ParamError, params_from_dict

    defaults = flatten(Params())
    out = dict(BOUNDS)
    for key, default in defaults.items():
        if key in out or isinstance(default, str):     # a named choice has names, not a range
            continue
        try:
            params_from_dict(unflatten({**defaults, key: -1 if isinstance(default, int) else -1.0}))
        except ParamError:
            out[key] = (0, 2**31 - 1) if isinstance(default, int) else (0.0, sys.float_info.max)
    return out
