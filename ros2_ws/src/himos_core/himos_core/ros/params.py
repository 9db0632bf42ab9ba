"""The parameter file as ROS parameters (issue 17): every value a declared parameter of the node
that uses it, under its dotted key (``local_planner.w_terminal``), with a descriptor.

The defaults are the values of the node's ``params_file`` (or the shipped file); ``--ros-args -p
vehicle.v_max:=0.4`` or a ROS params file (``himos params --ros-file``) overrides them.  The
description is the value's comment in the shipped file, the range its :data:`BOUNDS`.  The node
then validates the whole set with the batch runner's parser, so a wrong type or an out-of-range
value stops it with one line naming the key.
"""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from himos_core.param_keys import flatten, param_docs, param_ranges, unflatten
from himos_core.params import ParamError, Params, load_params, params_from_dict
from himos_core.ros.common import ParameterError

#: Every section of the file, for the nodes that use them all (the local planner runs any planner).
ALL_SECTIONS = tuple(dict.fromkeys(k.split(".")[0] for k in flatten(Params())))


def descriptor(key: str, default, docs: dict[str, str], ranges: dict) -> ParameterDescriptor:
    d = ParameterDescriptor(description=docs.get(key, ""), dynamic_typing=True)
    if key in ranges:
        lo, hi = ranges[key]
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


def declare_params(node, sections) -> Params:
    """Declare ``params_file`` and every value of ``sections``; return the validated Params in use."""
    from rclpy.exceptions import InvalidParameterValueException

    if not node.has_parameter("params_file"):
        node.declare_parameter("params_file", "", ParameterDescriptor(
            description="parameter file whose values are the defaults ('' = the shipped Tab. I file)"))
    base = load_params(node.get_parameter("params_file").value or None)
    docs, ranges = param_docs(), param_ranges()      # cached: every node of a process shares them
    values = flatten(base)
    for key, default in list(values.items()):
        if key.split(".")[0] not in sections:
            continue
        try:
            values[key] = node.declare_parameter(key, default, descriptor(key, default, docs, ranges)).value
        except InvalidParameterValueException:
            # rclpy refused the override by the descriptor's range; say what the parser says of it
            override = getattr(node, "_parameter_overrides", {}).get(key)
            try:
                params_from_dict(unflatten({**values, key: override.value if override is not None else None}))
            except ParamError as exc:
                raise ParameterError(f"parameter {exc}") from None
            raise ParameterError(f"parameter '{key}' is outside its range {ranges[key]}") from None
    try:
        return params_from_dict(unflatten(values))
    except ParamError as exc:
        raise ParameterError(f"parameter {exc}") from None
