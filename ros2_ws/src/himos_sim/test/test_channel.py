"""The fleet's acoustic link and what crosses it (issue 38): frames are refused out of range,
serialised, delayed and lost as the preset says; summaries merge once each, in any order."""
from __future__ import annotations

import math

import numpy as np
import pytest

from himos_core.params import load_params
from himos_core.world.catalogue import suite_map_path, suite_start_poses
from himos_core.world.map_io import load_map
from himos_planning.belief import Belief
from himos_planning.belief.evidence import EvidenceLedger, EvidenceSummary, summarise_update
from himos_core.sensors import flc_model, fls_model
from himos_sim.channel import PRESETS, AcousticChannel, preset
from himos_sim.simulator import Simulator

P = load_params()


def test_the_micromodem_preset_serialises_delays_and_refuses_out_of_range():
    ch = AcousticChannel(preset("micromodem", loss=0.0), seed=0)
    a = ch.send("auv0", 10.0, 30.0, 64)          # 64 bytes at 256 bit/s: 2 s on the wire, 30 m: 20 ms
    b = ch.send("auv0", 10.5, 30.0, 64)          # queued behind the first
    c = ch.send("auv1", 10.5, 30.0, 64)          # another link: not queued
    assert a.arrive_t == pytest.approx(12.0 + 0.02) and b.arrive_t == pytest.approx(14.0 + 0.02)
    assert c.arrive_t == pytest.approx(12.5 + 0.02)
    far = ch.send("auv0", 20.0, 2500.0, 10)
    assert far.fate == "out_of_range" and far.arrive_t is None and ch.out_of_range == 1
    assert ch.frames(64) == 1 and ch.frames(65) == 2 and ch.frames(0) == 1
    with pytest.raises(ValueError, match="a frame holds at most 64 bytes"):
        ch.send("auv0", 0.0, 1.0, 65)
    ideal = AcousticChannel(PRESETS["ideal"], seed=0).send("auv0", 3.0, 1e6, 10 ** 6)
    assert ideal.arrive_t == 3.0 and ideal.fate == "delivered"


def test_frames_are_lost_at_the_presets_rate_and_the_same_ones_for_a_seed():
    fates = []
    for seed in (7, 7, 8):
        ch = AcousticChannel(preset("micromodem", loss=0.3), seed=seed)
        fates.append([ch.send("l", 2.0 * t, 10.0, 8).fate for t in range(4000)])
    assert fates[0] == fates[1] and fates[0] != fates[2]
    lost = fates[0].count("lost") / len(fates[0])
    assert abs(lost - 0.3) < 0.03                 # 4000 frames: 3 standard deviations are 0.022
    with pytest.raises(ValueError, match="unknown channel preset 'unetstack'"):
        preset("unetstack")
    with pytest.raises(ValueError, match="loss must be in"):
        preset("micromodem", loss=1.0)


def _updates(n: int = 40):
    world = load_map(suite_map_path("paper_tune_hard_01"))
    belief = Belief(world.grid, P.belief, fls_model(P), flc_model(P))
    sim = Simulator(world, np.array(suite_start_poses("paper_tune_hard_01")[0]), P, 3)
    ups = []
    for _ in range(n):
        u = sim.sense()
        ups.append(u)
        belief.update(u)
        sim.step(np.array([P.vehicle.v_max, 0.0, 0.3]))
    return world, belief, ups


def test_summaries_merge_once_each_in_any_order_and_match_the_belief_where_nothing_saturates():
    world, belief, ups = _updates()
    summaries = [s for k, u in enumerate(ups) for s in summarise_update(0, 3 * k, u, belief)]
    pb = P.belief
    l0 = math.log(pb.prior / (1 - pb.prior))
    ledgers = []
    for order in (np.arange(len(summaries)), np.random.default_rng(1).permutation(len(summaries))):
        led = EvidenceLedger(world.grid.size, l0, pb.l_min, pb.l_max)
        for i in order:
            assert led.apply(summaries[i])
        assert not led.apply(summaries[int(order[0])])          # a retransmission counts once
        ledgers.append(led)
    a, b = ledgers
    for m in ("fls", "flc"):
        assert np.array_equal(a.layer(m), b.layer(m))               # the order does not matter
    # where a cell never saturated along the way, the merged layer is the belief's (float16 increments)
    partial = np.zeros(world.grid.size)
    peak = np.zeros(world.grid.size)
    for s in summaries:
        if s.modality == "fls":
            partial[s.cells] += s.values
            peak[s.cells] = np.maximum(peak[s.cells], np.abs(l0 + partial[s.cells]))
    unsat = (peak < pb.l_max - 0.01) & ~a.target_seen
    assert unsat.sum() > 100
    assert np.max(np.abs(a.layer("fls")[unsat] - belief.l_s[unsat])) < 0.02
    assert np.array_equal(a.covered, belief.dlc_covered)
    assert all(s.n_bytes() == 8 + (4 if s.modality == "dlc" else 6) * s.cells.size for s in summaries[:6])
    with pytest.raises(ValueError, match="unknown modality 'sonar'"):
        a.apply(EvidenceSummary(1, 0, "sonar", np.zeros(0, np.int64), np.zeros(0)))
