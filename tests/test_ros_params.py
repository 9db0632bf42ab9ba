"""The parameter file as ROS parameters (issue 17): every value a declared, described parameter of
the node that uses it; -p overrides and ROS params files work; wrong types and out-of-range values
stop a node with one line; the values in use are in the bag."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy", reason="rclpy is not installed (run `make setup`)")

from himos_core.param_keys import BOUNDS, flatten, param_docs, param_ranges, ros_params_file, unflatten  # noqa: E402
from himos_core.params import ParamError, Params, params_from_dict  # noqa: E402
from himos_core.ros.params import ALL_SECTIONS  # noqa: E402

BIN = Path(sys.executable).parent


def test_every_value_has_a_description_and_every_bound_is_what_check_enforces():
    defaults = flatten(Params())
    docs = param_docs()
    assert len(defaults) > 80 and all(docs.get(k) for k in defaults), [k for k in defaults if not docs.get(k)]
    assert set(BOUNDS) <= set(defaults)
    for key, (lo, hi) in BOUNDS.items():
        assert lo <= defaults[key] <= hi, key
        for outside in (lo - 0.01 * (hi - lo), hi + 0.01 * (hi - lo)):
            with pytest.raises(ParamError, match=key.replace(".", r"\.")):
                params_from_dict(unflatten({**defaults, key: outside}))
    assert params_from_dict(unflatten(defaults)) == Params()           # flatten/unflatten round trip
    ranges = param_ranges()
    named = {k for k in defaults if isinstance(defaults[k], str)}        # named choices have no range
    modes = ("reward_mode", "gp_prior_mode", "t_local_mode", "timeout_mode")
    assert named == ({f"global_planner.{m}" for m in modes} | {f"himos_plus.{m}" for m in modes}) \
        and not named & set(ranges)
    for key in named:                                                   # a name outside the choices: one line
        with pytest.raises(ParamError, match=key.replace(".", r"\.") + " must be one of"):
            params_from_dict(unflatten({**defaults, key: "nonsense"}))
    signed = {k for k in defaults if k not in ranges and k not in named}
    assert signed == {k for k in defaults if k.startswith("frames.")} | {"belief.l_min"}
    for key, (lo, _) in ranges.items():
        assert lo <= defaults[key], key


def _node(cls, overrides=(), cli_args=None):
    from rclpy.parameter import Parameter

    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        return cls(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides],
                   cli_args=cli_args), context
    except Exception:
        rclpy.try_shutdown(context=context)
        raise


@pytest.mark.ros
@pytest.mark.lockstep
def test_the_belief_mapper_declares_its_sections_with_descriptors_and_takes_overrides():
    from himos_planning.nodes.belief_mapper_node import BeliefMapperNode

    node, context = _node(BeliefMapperNode, [("belief.prior", 0.3), ("sensors.fls.range", 5)])
    try:
        names = set(node._parameters)
        wanted = {k for k in flatten(Params()) if k.split(".")[0] in ("world", "sensors", "belief")}
        assert wanted <= names and not {k for k in names if k.startswith(("mcts.", "local_planner."))}
        assert node.params.belief.prior == 0.3 and node.params.sensors.fls.range == 5.0   # an int is a number
        d = node.describe_parameters(["belief.prior", "sensors.flc.fov_deg", "map", "sensors.fls.range"])
        assert "before any observation" in d[0].description
        assert (d[1].floating_point_range[0].from_value, d[1].floating_point_range[0].to_value) == (0.0, 360.0)
        assert d[2].description == "map file (YAML) or suite map name"
        assert d[3].floating_point_range[0].from_value == 0.0          # a positive value: [0, max]
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
@pytest.mark.lockstep
def test_a_ros_params_file_sets_the_local_planners_values(tmp_path):
    from himos_planning.nodes.local_planner_node import LocalPlannerNode

    params = params_from_dict({"local_planner": {"w_terminal": 3.0}, "mcts": {"depth": 9}})
    path = tmp_path / "ros_params.yaml"
    path.write_text(yaml.safe_dump(ros_params_file(params)))
    node, context = _node(LocalPlannerNode, [("planner", "himos")], ["--ros-args", "--params-file", str(path)])
    try:
        assert node.params.local_planner.w_terminal == 3.0 and node.params.mcts.depth == 9
        assert set(ALL_SECTIONS) - {"frames"} == {k.split(".")[0] for k in node._parameters if "." in k}
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.lockstep
@pytest.mark.timeout(300)
def test_mission_overrides_reach_every_node_and_the_bag(tmp_path):
    bag = tmp_path / "bag"
    cmd = [str(BIN / "himos"), "mission", "--planner", "boustrophedon", "--map", "easy_01", "--budget", "10",
           "--bag", str(bag), "--set", "vehicle.v_max=0.3", "--set", "local_planner.w_terminal=3"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=280)
    assert proc.returncode == 0, proc.stderr[-2000:]
    custom = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    used = yaml.safe_load(custom["params"])
    assert used["vehicle.v_max"] == 0.3 and used["local_planner.w_terminal"] == 3.0
    assert len(used) == len(flatten(Params()))
    bad_cmd = [c if c != str(bag) else str(tmp_path / "bag2") for c in cmd[:-4]] + ["--set", "vehicle.vmax=0.3"]
    bad = subprocess.run(bad_cmd, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "vehicle.vmax" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
