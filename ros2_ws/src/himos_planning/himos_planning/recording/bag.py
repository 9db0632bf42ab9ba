"""A rosbag2 bag with MCAP storage that stays readable when the recorder dies.

Layout (what ``ros2 bag record -s mcap`` writes): a folder with ``metadata.yaml`` and one
``<name>_0.mcap``; messages are CDR with their ``ros2msg`` schemas, channels carry the offered
QoS.  Unlike rosbag2, :class:`BagWriter` writes ``metadata.yaml`` at the start and rewrites it
every ``metadata_period`` seconds, and flushes the MCAP chunk in progress at the same moment, so a
bag cut short by a crash loses at most that period: the MCAP file lacks only its summary, which
the streaming readers (``mcap``'s ``NonSeekingReader``, :func:`read_messages`) do not need, and
``ros2 bag reindex`` rebuilds.

Message definitions come from rosbags' Jazzy type store, extended with the himos_msgs ``.msg``
files found through the ament index (or given explicitly).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import yaml

STORAGE = "mcap"
DEFAULT_QOS = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 9223372036\n"
               "    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: 1\n"
               "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
               "  avoid_ros_namespace_conventions: false")


def himos_msgs_dir() -> Path:
    """Folder of the himos_msgs ``.msg`` files: the ament index, else this interpreter's prefix
    (the project venv, where scripts/setup.sh installs himos_msgs without an ament environment)."""
    import sys

    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("himos_msgs")) / "msg"
    except (ImportError, OSError, LookupError):
        path = Path(sys.prefix) / "share" / "himos_msgs" / "msg"
        if path.is_dir():
            return path
        raise FileNotFoundError("himos_msgs interface files not found (is the workspace built?)") from None


def typestore(msg_dir: Path | None = None):
    """rosbags type store for ROS 2 Jazzy plus the himos_msgs interfaces."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted((msg_dir or himos_msgs_dir()).glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"himos_msgs/msg/{path.stem}"))
    store.register(types)
    return store


@dataclass
class _Topic:
    name: str
    msgtype: str
    rihs01: str
    qos: str
    channel: int
    count: int = 0


class BagWriter:
    """Write a rosbag2 MCAP bag; ``add_topic`` then ``write`` raw CDR bytes; ``close`` at the end."""

    def __init__(self, path: str | Path, store=None, metadata_period: float = 2.0, chunk_size: int = 256 * 1024,
                 custom_data: dict | None = None):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already; a bag is never overwritten")
        self.path.mkdir(parents=True)
        self.store = store if store is not None else typestore()
        self.file_name = f"{self.path.name}_0.mcap"
        self._stream = open(self.path / self.file_name, "wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="himos")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self.metadata_period = metadata_period
        self._last_meta = 0.0
        self.t_min, self.t_max = None, None
        self._closed = False
        self.custom_data = {k: str(v) for k, v in (custom_data or {}).items() if v}
        self.write_metadata()

    def add_topic(self, topic: str, msgtype: str, qos: str = DEFAULT_QOS) -> None:
        if topic in self.topics:
            return
        if msgtype not in self._schemas:
            msgdef, _ = self.store.generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = self._writer.register_schema(msgtype, "ros2msg", msgdef.encode())
        channel = self._writer.register_channel(topic, "cdr", self._schemas[msgtype],
                                                metadata={"offered_qos_profiles": qos})
        self.topics[topic] = _Topic(topic, msgtype, self.store.hash_rihs01(msgtype), qos, channel)
        self.write_metadata()

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        t = self.topics[topic]
        self._writer.add_message(t.channel, log_time=log_time_ns, data=data, publish_time=log_time_ns,
                                 sequence=t.count)
        t.count += 1
        self.t_min = log_time_ns if self.t_min is None else min(self.t_min, log_time_ns)
        self.t_max = log_time_ns if self.t_max is None else max(self.t_max, log_time_ns)
        now = time.monotonic()
        if now - self._last_meta >= self.metadata_period:
            self._writer.flush()
            self.write_metadata()

    def write_metadata(self) -> None:
        """(Re)write metadata.yaml atomically with the counts so far."""
        self._last_meta = time.monotonic()
        start = self.t_min or 0
        duration = (self.t_max - self.t_min) if self.t_min is not None else 0
        count = sum(t.count for t in self.topics.values())
        info = {
            "version": 9,
            "storage_identifier": STORAGE,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.rihs01},
                 "message_count": t.count}
                for t in self.topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {**self.custom_data, "writer": "himos", "complete": "true" if self._closed else "false"},
            "ros_distro": "jazzy",
        }
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
        tmp.replace(self.path / "metadata.yaml")

    def close(self) -> None:
        if self._closed:
            return
        self._writer.finish()
        self._stream.close()
        self._closed = True
        self.write_metadata()


def read_messages(bag: str | Path, topics: set[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, log_time_ns, CDR bytes) of every message, in file order.

    Streams the MCAP file, so it also reads a bag whose recorder died (up to its last chunk).
    """
    from mcap.reader import NonSeekingReader

    bag = Path(bag)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    if not files:
        raise FileNotFoundError(f"{bag}: no .mcap file")
    for file in files:
        with open(file, "rb") as fh:
            reader = NonSeekingReader(fh, validate_crcs=False)
            try:
                for schema, channel, message in reader.iter_messages(log_time_order=False):
                    if topics is None or channel.topic in topics:
                        yield channel.topic, schema.name, message.log_time, message.data
            except Exception as exc:  # a torn final record after a crash ends the stream
                if not _is_truncation(exc):
                    raise


def _is_truncation(exc: Exception) -> bool:
    from mcap.exceptions import EndOfFile, InvalidMagic

    return isinstance(exc, (EndOfFile, InvalidMagic, EOFError)) or "end of file" in str(exc).lower() \
        or "unexpected" in str(exc).lower()
