"""The parameter file: Tab. I defaults, and one clear line for every broken file."""
from __future__ import annotations

import math

import pytest

from himos_core.params import ParamError, Params, load_params


def test_shipped_file_holds_table_one():
    p = load_params()
    assert p == load_params(None)
    assert (p.vehicle.v_max, p.vehicle.omega_max, p.vehicle.dt) == (0.5, 1.0, 0.5)
    assert (p.sensors.fls.range, p.sensors.fls.fov_deg, p.sensors.fls.error_slope) == (6.0, 90.0, 0.1)
    assert (p.sensors.flc.range, p.sensors.flc.fov_deg, p.sensors.flc.error_slope) == (2.5, 60.0, 0.15)
    assert p.sensors.dlc.side == 1.0
    assert p.world.resolution == 0.25
    assert p.sensors.fls.half_fov == pytest.approx(math.pi / 4)


def test_missing_keys_take_defaults(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("sensors:\n  fls:\n    range: 8.0\n")
    p = load_params(f)
    assert p.sensors.fls.range == 8.0 and p.sensors.fls.fov_deg == 90.0
    assert p.vehicle == Params().vehicle


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("vehicle: {v_max: -1}", "vehicle.v_max must be a positive finite number"),
        ("vehicle: {v_max: fast}", "vehicle.v_max must be a number"),
        ("vehicle: {speed: 1}", "unknown key vehicle.speed"),
        ("sensors: {fls: {fov_deg: 400}}", "sensors.fls.fov_deg must be in (0, 360]"),
        ("sensors: {flc: {error_slope: 0.7}}", "sensors.flc.error_slope must be in [0, 0.5)"),
        ("belief: {l_min: 1, l_max: 2}", "belief.l_min < 0 < belief.l_max"),
        ("vehicle: [1, 2]", "vehicle must be a mapping"),
        ("vehicle: {v_max: .nan}", "vehicle.v_max must be a positive finite number"),
        ("vehicle: {v_max: 1\n", "not valid YAML"),
        ("global_planner: {t_local_mode: dubins}", "global_planner.t_local_mode must be one of 'paper', 'dynamics'"),
        ("global_planner: {t_local_mode: 6}", "global_planner.t_local_mode must be a name (a string)"),
        ("global_planner: {c: paper}", "global_planner.c must be a number"),
    ],
)
def test_bad_files_fail_with_one_line(tmp_path, text, fragment):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParamError) as err:
        load_params(f)
    message = str(err.value)
    assert fragment in message and str(f) in message and "\n" not in message


def test_missing_file(tmp_path):
    with pytest.raises(ParamError, match="cannot read parameter file"):
        load_params(tmp_path / "absent.yaml")


def test_t_local_mode_is_the_papers_by_default_and_takes_dynamics(tmp_path):
    """Issue 26: Alg. 1's rule stays the reference; 'dynamics' is a choice of the same file."""
    assert load_params().global_planner.t_local_mode == "paper" == Params().global_planner.t_local_mode
    f = tmp_path / "p.yaml"
    f.write_text("global_planner:\n  t_local_mode: dynamics\n")
    p = load_params(f)
    assert p.global_planner.t_local_mode == "dynamics" and p.global_planner.c == 6.0
