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


def test_a_broadcast_is_on_the_wire_once_and_lost_per_receiver():
    ch = AcousticChannel(preset("micromodem", loss=0.0), seed=0)
    got = ch.broadcast("auv0", 4.0, [15.0, 30.0, 2500.0], 64)
    assert [d.fate for d in got] == ["delivered", "delivered", "out_of_range"]
    assert got[0].arrive_t == pytest.approx(6.01) and got[1].arrive_t == pytest.approx(6.02)
    assert ch.free_at("auv0") == pytest.approx(6.0)             # 2 s on the wire for all receivers
    lossy = AcousticChannel(preset("micromodem", loss=0.5), seed=3)
    fates = [d.fate for t in range(2000) for d in lossy.broadcast("a", 2.0 * t, [10.0, 10.0], 8)]
    pairs = list(zip(fates[::2], fates[1::2]))
    assert 0.45 < sum(a != b for a, b in pairs) / len(pairs) < 0.55  # independent: P(differ) = 0.5 (sd 0.011)
    from himos_sim.channel import parse_channel
    assert parse_channel("micromodem:0.3").loss == 0.3 and parse_channel("ideal").name == "ideal"
    with pytest.raises(ValueError, match="the loss after ':' must be a number"):
        parse_channel("micromodem:lots")


def test_the_merged_belief_is_the_own_one_plus_what_was_heard():
    from himos_planning.belief.evidence import chunk, merged_belief

    world, belief, ups = _updates(20)
    pb = P.belief
    l0 = math.log(pb.prior / (1 - pb.prior))
    empty = EvidenceLedger(world.grid.size, l0, pb.l_min, pb.l_max)
    alone = merged_belief(belief, empty)
    assert np.array_equal(alone.l_s, belief.l_s) and np.array_equal(alone.l_c, belief.l_c)
    assert np.array_equal(alone.dlc_covered, belief.dlc_covered)
    # another vehicle's DLC summary, cut to 64-byte frames: its cells are known, sampled or not
    other = Belief(world.grid, P.belief, fls_model(P), flc_model(P))
    remote = EvidenceLedger(world.grid.size, l0, pb.l_min, pb.l_max)
    dlc = summarise_update(1, 0, ups[5], other)[2]
    pieces = chunk(dlc, 64, 100)
    assert len(pieces) == -(-dlc.cells.size // 14) and all(p.n_bytes() <= 64 for p in pieces)
    assert [p.seq for p in pieces] == list(range(100, 100 + len(pieces)))
    fresh = Belief(world.grid, P.belief, fls_model(P), flc_model(P))
    for p in pieces:
        remote.apply(p)
    view = merged_belief(fresh, remote)
    assert view.dlc_covered[dlc.cells].all() and not fresh.dlc_covered.any()
    assert np.all(view.l_c[dlc.cells] == np.where(dlc.values, pb.l_max, pb.l_min).astype(np.float32))


def test_a_fleet_over_the_channel_repeats_from_its_seed_and_carries_what_the_preset_allows():
    from himos_planning.planners import make_planner
    from himos_sim.runner.fleet import run_fleet

    world = load_map(suite_map_path("easy_01"))
    starts = [(3.0, 3.0, 0.7853981633974483), (47.0, 3.0, 2.356194490192345)]
    runs = [run_fleet(world, [make_planner("boustrophedon") for _ in starts], starts, 60.0, 2, P, mode="channel",
                      channel=preset("micromodem", loss=0.3)) for _ in range(2)]
    a, b = runs
    assert a.timeline == b.timeline and a.channel == b.channel        # repeats, loss draws included
    c = a.channel
    # 256 bit/s: each of the 2 links puts at most 32 bytes a second on the wire (and one frame more)
    assert 2 * 55 * 32 <= c["bytes_sent"] <= 2 * (60 * 32 + 64) and c["receptions"] == c["frames_sent"]
    assert 0.1 < c["lost"] / c["receptions"] < 0.5 and c["dropped_from_queue"] > 1000
    ideal = run_fleet(world, [make_planner("boustrophedon") for _ in starts], starts, 60.0, 2, P, mode="channel",
                      channel=preset("ideal"))
    assert ideal.channel["lost"] == 0 and ideal.channel["dropped_from_queue"] == 0
    assert ideal.timeline == a.timeline            # Boustrophedon ignores the belief: the same sweep either way
    with pytest.raises(ValueError, match="needs a channel"):
        run_fleet(world, [make_planner("boustrophedon") for _ in starts], starts, 10.0, 2, P, mode="channel")


def test_the_cli_refuses_an_unknown_channel_and_a_channel_without_its_mode_in_one_line(capsys):
    from himos_sim.cli import main as himos

    base = ["run", "--planner", "boustrophedon", "--map", "easy_01", "--vehicles", "2", "--budget", "5"]
    assert himos(base + ["--fleet-mode", "channel", "--channel", "unetstack"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown channel preset 'unetstack'" in err[0]
    assert himos(base + ["--channel", "ideal"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--channel is the link of --fleet-mode channel" in err[0]


def test_an_intent_goes_on_the_link_when_what_it_says_changes_not_when_it_is_reissued():
    """FleetLink keys an intent by its content (exhausted, v_next, route), as the node graph must:
    an identical directive re-issued within INTENT_PERIOD takes no airtime; a changed one does."""
    from himos_sim.runner.fleet_link import INTENT_PERIOD, FleetLink

    world = load_map(suite_map_path("paper_tune_hard_01"))
    link = FleetLink(preset("ideal"), 0, 2, world.grid, P.belief, [(3.0, 3.0, 0.0), (20.0, 3.0, 0.0)],
                     P.fleet.route_discount, P.vehicle.dt, P.vehicle.v_max, P.local_planner.n_exec)

    def directive(v_next, route):
        return type("D", (), {"exhausted": False, "v_next_id": v_next, "route_ids": np.array(route)})()

    def sent(t, d):
        before = link.frames_sent
        link.queue_intent(0, t, d, np.array([3.0, 3.0, 0.0]))
        link.transmit(t, [(3.0, 3.0, 0.0), (20.0, 3.0, 0.0)], [True, True])
        return link.frames_sent - before

    assert sent(0.0, directive(4, [5, 6])) == 1
    assert sent(0.5, directive(4, [5, 6])) == 0                  # a new object, the same intent
    assert sent(1.0, directive(4, [5, 7])) == 1                  # the route changed
    assert sent(1.5, directive(4, [5, 7])) == 0
    assert sent(1.0 + INTENT_PERIOD, directive(4, [5, 7])) == 1  # the position refresh
    assert sent(5.5, None) == 0                                  # no directive: nothing to say
    link.deliver(5.5)
    assert link.known[1][0].route_ids.tolist() == [5, 7] and link.known[1][0].sent_t == 1.0 + INTENT_PERIOD
