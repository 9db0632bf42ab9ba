"""The HIMoS parameter file (Tab. I plus the values the paper leaves open).

One YAML file, ``config/himos_params.yaml`` inside this package, is read by the batch runner
and by every node, so both run with the same numbers.  :func:`load_params` turns it into
frozen dataclasses and rejects a broken file with one :class:`~.checks.ParamError` line that names
the file, the key and the problem.

:class:`Params` holds one section per part of the system, each defined with the part it configures:

* :mod:`.problem`     ``world``, ``vehicle``, ``sensors``, ``frames``, ``belief`` (Sec. III, Tab. I);
* :mod:`.planners`    ``global_planner`` (Sec. IV) and ``local_planner`` (Sec. V);
* :mod:`.baselines`   ``mcts`` and ``with_prior`` (Sec. VI);
* :mod:`.extensions`  ``himos_plus`` and ``fleet`` (beyond the paper);
* :mod:`.checks`      :class:`~.checks.ParamError` and the range check the sections share.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import yaml

from himos_core.params.baselines import MctsParams, WithPriorParams
from himos_core.params.checks import ParamError
from himos_core.params.extensions import FleetParams, HimosPlusParams
from himos_core.params.planners import GlobalPlannerParams, LocalPlannerParams
from himos_core.params.problem import BeliefParams, FramesParams, SensorParams, VehicleParams, WorldParams


@dataclass(frozen=True)
class Params:
    world: WorldParams = WorldParams()
    vehicle: VehicleParams = VehicleParams()
    sensors: SensorParams = SensorParams()
    frames: FramesParams = FramesParams()
    belief: BeliefParams = BeliefParams()
    global_planner: GlobalPlannerParams = GlobalPlannerParams()
    local_planner: LocalPlannerParams = LocalPlannerParams()
    mcts: MctsParams = MctsParams()
    with_prior: WithPriorParams = WithPriorParams()
    himos_plus: HimosPlusParams = HimosPlusParams()
    fleet: FleetParams = FleetParams()

    def check(self) -> None:
        for f in fields(self):
            getattr(self, f.name).check()


def default_params_path() -> Path:
    """The parameter file shipped with himos_core."""
    return Path(str(resources.files("himos_core") / "config" / "himos_params.yaml"))


def _build(default: Any, data: Any, where: str) -> Any:
    """A copy of dataclass instance ``default`` with the values of mapping ``data``."""
    if not isinstance(data, Mapping):
        raise ParamError(f"{where or 'top level'} must be a mapping, got {type(data).__name__}")
    names = [f.name for f in fields(default)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ParamError(f"unknown key {where + '.' if where else ''}{unknown[0]}")
    kwargs = {}
    for name in names:
        key = f"{where}.{name}" if where else name
        current = getattr(default, name)
        if name not in data:
            kwargs[name] = current
        elif dataclasses.is_dataclass(current):
            kwargs[name] = _build(current, data[name], key)
        elif isinstance(current, str):
            # a named choice (global_planner.t_local_mode): the section's check() knows the names
            if not isinstance(data[name], str):
                raise ParamError(f"{key} must be a name (a string), got {data[name]!r}")
            kwargs[name] = data[name]
        else:
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParamError(f"{key} must be a number, got {value!r}")
            kwargs[name] = int(value) if isinstance(current, int) and float(value).is_integer() else float(value)
    return dataclasses.replace(default, **kwargs)


def section_from_dict(section: str, data: Any) -> Any:
    """Validate one block of the parameter file (``global_planner``, ``mcts``, ...) into its
    dataclass; missing keys take the defaults.  ``data`` is the block's mapping, or a whole parsed
    file with that top-level key (its other keys are then ignored)."""
    default = getattr(Params(), section)
    if data is None:
        data = {}
    if isinstance(data, Mapping) and section in data:
        data = data[section] if data[section] is not None else {}
    out = _build(default, data, section)
    out.check()
    return out


def params_from_dict(data: Mapping[str, Any]) -> Params:
    """Validate ``data`` (the parsed YAML) into :class:`Params`; missing keys take Tab. I defaults."""
    params = _build(Params(), data, "")
    params.check()
    return params


def load_params(path: str | Path | None = None) -> Params:
    """Read and validate a parameter file (default: the one shipped with himos_core)."""
    path = Path(path) if path is not None else default_params_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParamError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ParamError(f"{path}: not valid YAML{at}") from None
    try:
        return params_from_dict(data if data is not None else {})
    except ParamError as exc:
        raise ParamError(f"{path}: {exc}") from None
