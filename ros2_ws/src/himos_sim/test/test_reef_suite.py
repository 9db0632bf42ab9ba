"""The procedural reef generator, the shipped 12-map suite and the ``himos maps`` command."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.world.catalogue import SUITE, start_poses, suite_dir, suite_maps, suite_start_poses
from himos_core.world.grid import GridSpec
from himos_core.world.map_io import load_map
from himos_sim.world.reef_generator import DIFFICULTIES, REEF_CLASSES, generate_reef
from himos_sim.world.suite import fragmentation, map_stats, regenerate_suite


def _same(a, b) -> bool:
    return (a.grid == b.grid and np.array_equal(a.substrate, b.substrate)
            and np.array_equal(a.coral_region, b.coral_region) and np.array_equal(a.targets, b.targets))


@pytest.fixture(scope="module")
def shipped():
    """(entry, loaded world, stats) of every shipped suite map, in suite order."""
    out = []
    for entry, path in zip(SUITE, suite_maps()):
        world = load_map(path)
        out.append((entry, world, map_stats(world)))
    return out


# --- generator -----------------------------------------------------------------------------------

@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_deterministic_per_seed(difficulty):
    a, b = generate_reef(7, difficulty), generate_reef(7, difficulty)
    assert _same(a, b)
    c = generate_reef(8, difficulty)
    assert not np.array_equal(a.substrate, c.substrate)
    assert not np.array_equal(a.targets, c.targets)


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_corals_only_on_hard_substrate_and_plausible_fractions(difficulty, seed):
    w = generate_reef(seed, difficulty)
    assert w.grid.shape == (200, 200) and w.grid.resolution == 0.25
    assert w.coral_region.any() and w.targets.any()
    assert not np.any(w.coral_region & ~w.substrate)  # coral-labelled cells are hard
    assert not np.any(w.targets & ~w.coral_region)  # targets only inside coral regions
    s = map_stats(w)
    assert 0.15 <= s["hard_fraction"] <= 0.40
    assert 0.03 <= s["coral_fraction"] <= 0.10  # compact, a small share of the map (see module doc)
    assert 100 <= s["targets"] < 1000
    cls = REEF_CLASSES[difficulty]
    assert s["targets"] == pytest.approx(cls.target_probability * s["coral_fraction"] * s["cells"], rel=0.25)


@pytest.mark.slow
def test_generation_scales_to_200_m():
    # Speed is measured by benchmarks/bench_world.py, not asserted here (a shared machine's load
    # made the former 10 s limit flaky: 14 s at load 7).
    big = generate_reef(1, "hard", size_m=200.0)
    assert big.grid.shape == (800, 800)
    assert big.grid.extent == (0.0, 200.0, 0.0, 200.0)
    s = map_stats(big)  # densities are per area, so the class character carries over
    assert 0.15 <= s["hard_fraction"] <= 0.40 and 0.03 <= s["coral_fraction"] <= 0.10
    assert not np.any(big.coral_region & ~big.substrate)


def test_bad_generator_arguments():
    with pytest.raises(ValueError, match="unknown difficulty"):
        generate_reef(1, "extreme")
    with pytest.raises(ValueError, match="seed"):
        generate_reef(-1, "easy")
    with pytest.raises(ValueError, match="cells per side"):
        generate_reef(1, "easy", size_m=1.0)


# --- fragmentation measure -----------------------------------------------------------------------

def test_fragmentation_definition():
    s = np.zeros((40, 40), dtype=bool)
    assert fragmentation(s) == 0.0
    s[10:14, 10:14] = True  # one 1 m x 1 m square: edge 4 m, area 1 m^2
    assert fragmentation(s) == pytest.approx(4.0)
    s[30:34, 30:34] = True  # a second one: same ratio
    assert fragmentation(s) == pytest.approx(4.0)
    one = np.zeros((40, 40), dtype=bool)
    one[0:8, 0:8] = True  # 2 m x 2 m touching the map border: border not counted -> 4 m / 4 m^2
    assert fragmentation(one) == pytest.approx(1.0)
    split = np.zeros((40, 40), dtype=bool)
    split[10:18, 10:18] = True  # same area as `one` cut into four 1 m squares: more fragmented
    split[10:18, 13:15] = False
    split[13:15, 10:18] = False
    assert fragmentation(split) > fragmentation(one)


# --- the shipped suite ---------------------------------------------------------------------------

def test_suite_definition():
    names = [e.name for e in SUITE]
    assert names == [f"{d}_{k:02d}" for d in ("easy", "medium", "hard") for k in range(1, 5)]
    assert [e.difficulty for e in SUITE] == ["easy"] * 4 + ["medium"] * 4 + ["hard"] * 4
    assert len({e.seed for e in SUITE}) == 12
    paths = suite_maps()
    assert paths == [suite_dir() / n / f"{n}.yaml" for n in names]
    for p in paths:
        assert p.is_file()
        assert p.with_suffix(".png").is_file()
        assert p.with_name(p.stem + "_targets.csv").is_file()
        assert p.with_name(p.stem + "_targets.csv").stat().st_size < 20_000


def test_shipped_files_equal_generator_output(shipped):
    for entry, world, _ in shipped:
        assert world.name == entry.name and world.meta["seed"] == entry.seed
        assert _same(world, generate_reef(entry.seed, entry.difficulty, 50.0)), entry.name


def test_regeneration_reproduces_the_shipped_files_byte_for_byte(tmp_path):
    written = regenerate_suite(tmp_path)
    assert written == suite_maps(tmp_path)
    for new, old in zip(written, suite_maps()):
        for suffix in (".yaml", ".png"):
            assert new.with_suffix(suffix).read_bytes() == old.with_suffix(suffix).read_bytes(), new
        csv = new.stem + "_targets.csv"
        assert new.with_name(csv).read_bytes() == old.with_name(csv).read_bytes(), new


def test_suite_maps_are_50_m_with_hundreds_of_sparse_targets(shipped):
    for entry, world, s in shipped:
        assert (s["width_m"], s["height_m"]) == (50.0, 50.0)
        assert 100 <= s["targets"] < 1000, entry.name
        assert s["targets"] < 0.3 * np.count_nonzero(world.coral_region)  # sparse inside the regions
        assert 0.03 <= s["coral_fraction"] <= 0.10 and 0.15 <= s["hard_fraction"] <= 0.40
        assert not np.any(world.coral_region & ~world.substrate)


def test_classes_are_separated_by_targets_and_fragmentation(shipped):
    by = {d: [s for e, _, s in shipped if e.difficulty == d] for d in DIFFICULTIES}
    # strict, pairwise: every easy map beats every medium map, which beats every hard map
    for lo, hi in (("easy", "medium"), ("medium", "hard")):
        assert min(s["targets"] for s in by[lo]) > max(s["targets"] for s in by[hi])
        assert max(s["fragmentation"] for s in by[lo]) < min(s["fragmentation"] for s in by[hi])
        # the patch count agrees: fewer, larger patches in the easier class
        assert max(s["patches"] for s in by[lo]) < min(s["patches"] for s in by[hi])


def test_start_poses():
    poses = suite_start_poses("easy_01")
    expected = [(3.0, 3.0, math.pi / 4), (47.0, 3.0, 3 * math.pi / 4),
                (47.0, 47.0, -3 * math.pi / 4), (3.0, 47.0, -math.pi / 4)]
    assert len(poses) == 4
    for got, want in zip(poses, expected):
        assert got == pytest.approx(want)
    big = start_poses(GridSpec(width=800, height=800, resolution=0.25))
    assert big[2][:2] == pytest.approx((197.0, 197.0))
    with pytest.raises(KeyError):
        suite_start_poses("nope")


# --- the `himos maps` command ----------------------------------------------------------------------

def _run(argv):
    from himos_sim.cli import main

    return main(argv)


@pytest.mark.slow
def test_cli_list(capsys, shipped):
    assert _run(["maps", "list", "--suite", "compact"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    lines = out.splitlines()
    assert "frag" in lines[0] and "targets" in lines[0] and "class" in lines[0] and "coral m2" in lines[0]
    rows = [ln for ln in lines if ln.split() and ln.split()[0] in {e.name for e in SUITE}]
    assert len(rows) == 12
    assert not any(ln.startswith("paper_") for ln in lines)  # --suite compact lists only the compact maps
    for (entry, _, s), row in zip(shipped, rows):
        # map suite class seed hard% coral_m2 targets islands gap frag far% t_lb t_sweep
        cols = row.split()
        assert cols[0] == entry.name and cols[1] == "compact" and cols[2] == entry.difficulty
        assert int(cols[3]) == entry.seed
        assert float(cols[5]) == pytest.approx(s["coral_m2"], abs=0.06)
        assert int(cols[6]) == s["targets"]
        assert float(cols[9]) == pytest.approx(s["fragmentation"], abs=0.005)
        assert float(cols[10]) == pytest.approx(100 * s["far_share"], abs=0.05)


def test_cli_preview_by_name_and_by_file(capsys, tmp_path):
    png = tmp_path / "sub" / "e1.png"
    assert _run(["maps", "preview", "easy_01", "--out", str(png)]) == 0
    out, err = capsys.readouterr()
    assert out.strip() == str(png) and err == ""
    assert png.is_file() and png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png2 = tmp_path / "h4.png"
    assert _run(["maps", "preview", str(suite_maps()[-1]), "--out", str(png2)]) == 0
    assert png2.is_file() and png2.stat().st_size > 10_000


def test_cli_regenerate_to_folder(capsys, tmp_path):
    assert _run(["maps", "regenerate", "--suite", "compact", "--out", str(tmp_path)]) == 0
    out, _ = capsys.readouterr()
    assert out.count("wrote ") == 12
    assert (tmp_path / "hard_04" / "hard_04.yaml").is_file()
    assert not (tmp_path / "paper").exists()


@pytest.mark.parametrize("argv, fragment", [
    (["maps", "preview", "easy_99"], "unknown map 'easy_99'"),
    (["maps", "preview", "/nonexistent/map.yaml"], "does not exist"),
])
def test_cli_bad_map_is_one_line_and_nonzero(capsys, argv, fragment):
    assert _run(argv) != 0
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and fragment in err
    assert "Traceback" not in err


def test_cli_broken_map_file_is_one_line_and_nonzero(capsys, tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("image: broken.png\nresolution: 0.25\norigin: [0, 0, 0]\nlabels: {sand: 0, hard: 1, coral: 2}\n")
    assert _run(["maps", "preview", str(bad), "--out", str(tmp_path / "x.png")]) != 0
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert "broken.yaml" in err and "does not exist" in err
    assert not (tmp_path / "x.png").exists()
