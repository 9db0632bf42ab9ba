"""Bags as rosbag2 Jazzy writes them (issue 17): version-9 metadata checked against rosbags' own
rosbag2 Writer, files split by duration that are each complete, and a recorder killed by SIGKILL."""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from himos_core.ros.topics import QOS
from himos_planning.recording.bag import BagWriter, read_messages, typestore
from himos_planning.recording.bag_tools import info, recover

STORE = typestore()
CLOCK = "rosgraph_msgs/msg/Clock"
# one topic per QoS class the HIMoS topics use
QOS_TOPICS = {"/t/reliable": QOS["reliable"], "/t/latest": QOS["latest"], "/t/latched": QOS["latched"]}


def clock_cdr(t_ns: int) -> bytes:
    cls = STORE.types[CLOCK]
    time_cls = STORE.types["builtin_interfaces/msg/Time"]
    return bytes(STORE.serialize_cdr(cls(clock=time_cls(sec=t_ns // 10**9, nanosec=t_ns % 10**9)), CLOCK))


def rosbags_qos(spec):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(9223372036, 854775807)
    return Qos(QosHistory[spec.history.upper()], spec.depth, QosReliability[spec.reliability.upper()],
               QosDurability[spec.durability.upper()], inf, inf, QosLiveliness.AUTOMATIC, inf, False)


def meta(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_metadata_is_what_rosbags_rosbag2_writer_writes_at_version_9(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ours = BagWriter(tmp_path / "ours", store=STORE)
    for name, spec in QOS_TOPICS.items():
        ours.add_topic(name, CLOCK, spec)
        ours.write(name, 10**9, clock_cdr(10**9))
    ours.close()
    ref = Writer(tmp_path / "ref", version=9, storage_plugin=StoragePlugin.MCAP)
    ref.open()
    for name, spec in QOS_TOPICS.items():
        conn = ref.add_connection(name, CLOCK, typestore=STORE, offered_qos_profiles=[rosbags_qos(spec)])
        ref.write(conn, 10**9, clock_cdr(10**9))
    ref.close()

    a, b = meta(tmp_path / "ours"), meta(tmp_path / "ref")
    assert set(a) == set(b) and a["version"] == b["version"] == 9
    assert isinstance(a["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"], list)
    assert [t["topic_metadata"] for t in a["topics_with_message_count"]] == \
        [t["topic_metadata"] for t in b["topics_with_message_count"]]
    assert [t["message_count"] for t in a["topics_with_message_count"]] == [1, 1, 1]
    assert a["files"][0]["message_count"] == b["files"][0]["message_count"] == 3
    assert a["custom_data"]["complete"] == "true" and "open_file" not in a["custom_data"]

    from mcap.reader import make_reader

    def channels(bag: Path) -> dict:
        with open(next(bag.glob("*.mcap")), "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            records = {m.name for m in reader.iter_metadata()}
        return records, {c.topic: yaml.safe_load(c.metadata["offered_qos_profiles"]) for c in summary.channels.values()}

    (ours_records, ours_qos), (ref_records, ref_qos) = channels(tmp_path / "ours"), channels(tmp_path / "ref")
    assert ours_qos == ref_qos and ours_records == ref_records == {"rosbag2"}

    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "ours"], default_typestore=STORE) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos == {name: [rosbags_qos(spec)] for name, spec in QOS_TOPICS.items()}
        assert sum(1 for _ in reader.messages()) == 3


def test_split_by_duration_closes_complete_files_listed_in_metadata(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "bag"
    w = BagWriter(bag, store=STORE, max_bag_duration=1.0)
    w.add_topic("/clock", CLOCK)
    for k in range(35):                                  # 0 .. 3.4 s in 0.1 s steps: four files
        w.write("/clock", 10**9 + k * 10**8, clock_cdr(k * 10**8))
        if k == 12:
            m = meta(bag)                               # while recording: the closed file is listed
            assert m["relative_file_paths"] == ["bag_0.mcap"] and m["custom_data"]["open_file"] == "bag_1.mcap"
            assert m["message_count"] == 10
    w.close()
    m = meta(bag)
    assert m["relative_file_paths"] == [f"bag_{i}.mcap" for i in range(4)]
    assert [f["message_count"] for f in m["files"]] == [10, 10, 10, 5] and m["message_count"] == 35
    assert m["duration"]["nanoseconds"] == 34 * 10**8
    for name in m["relative_file_paths"]:
        with open(bag / name, "rb") as fh:
            reader = make_reader(fh)
            assert reader.get_summary().statistics.message_count in (10, 5)
            assert [r.name for r in reader.iter_metadata()] == ["rosbag2"]
    with AnyReader([bag], default_typestore=STORE) as reader:
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [10**9 + k * 10**8 for k in range(35)]
    assert [t for _, _, t, _ in read_messages(bag)] == stamps
    with pytest.raises(ValueError, match="max_bag_duration"):
        BagWriter(tmp_path / "bad", store=STORE, max_bag_duration=float("nan"))


# The recorder process of the SIGKILL test: writes, flushes, says how many, then waits to be killed.
RECORDER = textwrap.dedent("""
    import sys, time
    from himos_planning.recording.bag import BagWriter, typestore
    sys.path.insert(0, sys.argv[2])
    from test_bag import CLOCK, clock_cdr
    w = BagWriter(sys.argv[1], store=typestore(), max_bag_duration=1.0, flush_period=1e9)
    w.add_topic("/clock", CLOCK)
    for k in range(27):                       # 2.6 s: two closed files and 7 messages in the open one
        w.write("/clock", 10**9 + k * 10**8, clock_cdr(k * 10**8))
    w.flush()
    print("flushed 27", flush=True)
    time.sleep(600)
""")


def test_recorder_killed_by_sigkill_leaves_a_bag_that_readers_open(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "bag"
    proc = subprocess.Popen([sys.executable, "-c", RECORDER, str(bag), str(Path(__file__).parent)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "flushed 27"
        proc.send_signal(signal.SIGKILL)            # no chance to close the open file
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    m = meta(bag)
    assert m["custom_data"]["complete"] == "false" and m["custom_data"]["open_file"] == "bag_2.mcap"
    assert m["relative_file_paths"] == ["bag_0.mcap", "bag_1.mcap"]
    for name in m["relative_file_paths"]:               # closed files: complete, with summary
        with open(bag / name, "rb") as fh:
            assert make_reader(fh).get_summary().statistics.message_count == 10
    with AnyReader([bag], default_typestore=STORE) as reader:   # the listed files, right away
        assert sum(1 for _ in reader.messages()) == 20
    assert len(list(read_messages(bag))) == 27                # the stream reader gets the open tail too
    with open(bag / "bag_2.mcap", "rb") as fh, pytest.raises(Exception):
        make_reader(fh).get_summary().statistics            # the torn file has no summary yet
    text = info(bag)
    assert "bag_2.mcap (its recorder did not close it" in text and "Messages:          20" in text

    done = recover(bag)
    assert done == {"file": "bag_2.mcap", "messages": 7, "topics": {"/clock": 7}}
    m = meta(bag)
    assert m["relative_file_paths"] == ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"] and m["message_count"] == 27
    assert "open_file" not in m["custom_data"] and m["custom_data"]["recovered"] == "bag_2.mcap"
    with AnyReader([bag], default_typestore=STORE) as reader:   # the whole bag
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [10**9 + k * 10**8 for k in range(27)]
    with open(bag / "bag_2.mcap", "rb") as fh:
        assert make_reader(fh).get_summary().statistics.message_count == 7
    assert recover(bag)["file"] is None                    # a second recovery has nothing to do


def test_bag_info_reads_like_ros2_bag_info(tmp_path):
    bag = tmp_path / "bag"
    w = BagWriter(bag, store=STORE)
    w.add_topic("/clock", CLOCK)
    for k in range(5):
        w.write("/clock", 10**9 + k * 5 * 10**8, clock_cdr(k))
    w.close()
    text = info(bag)
    assert "Files:             bag_0.mcap" in text and "Storage id:        mcap" in text
    assert "Duration:          2.000000000s" in text and "Messages:          5" in text
    assert "Topic information: Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 5 | " \
           "Serialization Format: cdr" in text
    with pytest.raises(FileNotFoundError, match="no metadata.yaml"):
        info(tmp_path)
