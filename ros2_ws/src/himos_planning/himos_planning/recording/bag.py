"""rosbag2 bags with MCAP storage, as rosbag2 Jazzy writes them, and safe when the recorder dies.

Layout (what ``ros2 bag record -s mcap --max-bag-duration D`` writes): a folder with
``metadata.yaml`` (version 9) and ``<bag>_0.mcap``, ``<bag>_1.mcap``, ...; a new file starts when
the current one spans ``max_bag_duration`` seconds of log time.  Messages are CDR with their
``ros2msg`` schemas; each channel carries ``offered_qos_profiles`` (the publisher's QoS, from the
topic table) and ``topic_type_hash``; each closed file ends with rosbag2's ``serialized_metadata``
record, its summary and its footer.

**Crash safety.**  A file is complete when it closes, and ``metadata.yaml`` (rewritten
atomically) lists it from that moment, so after a SIGKILL every listed file opens in rosbags,
mcap and Foxglove.  The file still open is named in ``custom_data.open_file``; its chunk in
progress is flushed every ``flush_period`` seconds, so it lacks only its summary and footer, and
:func:`recover` rebuilds it into a complete file (``himos bag recover``).  The streaming reader
:func:`read_messages` reads every file, the open one included, without recovery.

Message definitions come from rosbags' Jazzy type store, extended with the himos_msgs ``.msg``
files found through the ament index (or given explicitly).
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import yaml

from himos_core.ros.topics import BY_NAME, QOS, QosSpec

STORAGE = "mcap"
VERSION = 9
#: ROS's "infinite" duration as rosbag2 writes it (deadline, lifespan, liveliness lease).
INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_profiles_v9(spec: QosSpec) -> list[dict]:
    """``offered_qos_profiles`` of one publisher in rosbag2's version-9 form (a list of maps)."""
    return [{"history": spec.history, "depth": spec.depth, "reliability": spec.reliability,
             "durability": spec.durability, "deadline": dict(INFINITE), "lifespan": dict(INFINITE),
             "liveliness": "automatic", "liveliness_lease_duration": dict(INFINITE),
             "avoid_ros_namespace_conventions": False}]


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
    qos: list[dict]
    count: int = 0                                   # in the closed files
    open_count: int = 0                              # in the open file
    channel: int = 0                                 # its id in the open file


@dataclass
class _File:
    path: str
    start: int | None = None
    end: int | None = None
    count: int = 0

    def entry(self) -> dict:
        return {"path": self.path, "starting_time": {"nanoseconds_since_epoch": self.start or 0},
                "duration": {"nanoseconds": (self.end - self.start) if self.start is not None else 0},
                "message_count": self.count}


class BagWriter:
    """Write a rosbag2 MCAP bag: ``add_topic``, then ``write`` raw CDR bytes, ``close`` at the end.

    ``max_bag_duration`` [s of log time] splits the bag into files (None or 0: one file);
    ``flush_period`` [s of wall time] bounds what a crash of the open file can lose."""

    def __init__(self, path: str | Path, store=None, max_bag_duration: float | None = None,
                 flush_period: float = 2.0, chunk_size: int = 256 * 1024, custom_data: dict | None = None):
        if max_bag_duration is not None and not max_bag_duration >= 0:
            raise ValueError(f"max_bag_duration must be a non-negative number of seconds, got {max_bag_duration}")
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already; a bag is never overwritten")
        self.path.mkdir(parents=True)
        self.store = store if store is not None else typestore()
        self.max_ns = int(max_bag_duration * 1e9) if max_bag_duration else None
        self.flush_period = flush_period
        self.chunk_size = chunk_size
        self.topics: dict[str, _Topic] = {}
        self.closed_files: list[_File] = []
        self.custom_data = {k: str(v) for k, v in (custom_data or {}).items() if v}
        self._closed = False
        self._open_file()

    # -- files ------------------------------------------------------------------------------
    def _open_file(self) -> None:
        from mcap.writer import CompressionType, Writer

        self.file = _File(f"{self.path.name}_{len(self.closed_files)}.mcap")
        self._stream = open(self.path / self.file.path, "wb")
        self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="himos (rosbag2 layout)")
        self._schema_ids: dict[str, int] = {}
        for t in self.topics.values():
            self._register(t)
        self._last_flush = time.monotonic()
        self.write_metadata()

    def _register(self, t: _Topic) -> None:
        if t.msgtype not in self._schema_ids:
            msgdef, _ = self.store.generate_msgdef(t.msgtype, ros_version=2)
            self._schema_ids[t.msgtype] = self._writer.register_schema(t.msgtype, "ros2msg", msgdef.encode())
        t.channel = self._writer.register_channel(
            t.name, "cdr", self._schema_ids[t.msgtype],
            metadata={"offered_qos_profiles": yaml.safe_dump(t.qos, sort_keys=False).strip(),
                      "topic_type_hash": t.rihs01})
        t.open_count = 0

    def _close_file(self) -> None:
        for t in self.topics.values():
            t.count += t.open_count
            t.open_count = 0
        self.closed_files.append(self.file)
        # rosbag2's own record: the bag's metadata as of this file, so a lone file describes itself
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._info(), sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        self.file = None

    # -- writing ----------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos: QosSpec | None = None) -> None:
        """Record ``topic``; its offered QoS from the topic table unless given."""
        if topic in self.topics:
            return
        spec = qos or (BY_NAME[topic].offered_qos if topic in BY_NAME else QOS["reliable"])
        t = _Topic(topic, msgtype, self.store.hash_rihs01(msgtype), qos_profiles_v9(spec))
        self.topics[topic] = t
        self._register(t)
        self.write_metadata()

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        t = self.topics[topic]
        f = self.file
        if self.max_ns and f.start is not None and log_time_ns - f.start >= self.max_ns:
            self._close_file()
            self._open_file()
            f = self.file
        self._writer.add_message(t.channel, log_time=log_time_ns, data=data, publish_time=log_time_ns,
                                 sequence=t.count + t.open_count)
        t.open_count += 1
        f.count += 1
        f.start = log_time_ns if f.start is None else min(f.start, log_time_ns)
        f.end = log_time_ns if f.end is None else max(f.end, log_time_ns)
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Write the chunk in progress to disk (what :func:`recover` can get back after a crash)."""
        self._writer.flush()
        self._stream.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self._closed:
            return
        self._close_file()
        self._closed = True
        self.write_metadata()

    # -- metadata.yaml ----------------------------------------------------------------------
    def _info(self) -> dict:
        files = [f.entry() for f in self.closed_files]
        start = min((f.start for f in self.closed_files if f.start is not None), default=None)
        end = max((f.end for f in self.closed_files if f.end is not None), default=None)
        custom = {**self.custom_data, "writer": "himos", "complete": "true" if self._closed else "false"}
        if self.file is not None and not self._closed:
            custom["open_file"] = self.file.path
        return {
            "version": VERSION,
            "storage_identifier": STORAGE,
            "duration": {"nanoseconds": (end - start) if start is not None else 0},
            "starting_time": {"nanoseconds_since_epoch": start or 0},
            "message_count": sum(f.count for f in self.closed_files),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.rihs01},
                 "message_count": t.count}
                for t in self.topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self.closed_files],
            "files": files,
            "custom_data": custom,
            "ros_distro": "jazzy",
        }

    def write_metadata(self) -> None:
        """(Re)write metadata.yaml atomically: the closed files, and the open one's name."""
        write_metadata(self.path, self._info())


def write_metadata(bag: Path, info: dict) -> None:
    tmp = bag / "metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    tmp.replace(bag / "metadata.yaml")


def read_metadata(bag: str | Path) -> dict:
    """The ``rosbag2_bagfile_information`` of ``bag``; one-line errors for a missing or broken file."""
    path = Path(bag) / "metadata.yaml"
    try:
        info = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]
    except FileNotFoundError:
        raise FileNotFoundError(f"{bag}: no metadata.yaml (not a rosbag2 bag folder)") from None
    except (yaml.YAMLError, TypeError, KeyError) as exc:
        raise ValueError(f"{path}: not rosbag2 metadata ({type(exc).__name__})") from None
    return info


def bag_namespace(bag: str | Path) -> str:
    """The ROS namespace the recorder ran in (``custom_data.namespace``; "/" for older bags)."""
    bag = Path(bag)
    if not (bag / "metadata.yaml").exists():
        return "/"
    return str((read_metadata(bag).get("custom_data") or {}).get("namespace") or "/")


def bag_files(bag: str | Path) -> list[Path]:
    """The bag's MCAP files in recording order: the listed ones, then the open one, then any other."""
    bag = Path(bag)
    if not bag.is_dir():
        return [bag]
    listed: list[str] = []
    if (bag / "metadata.yaml").exists():
        info = read_metadata(bag)
        listed = list(info.get("relative_file_paths") or [])
        open_file = (info.get("custom_data") or {}).get("open_file")
        if open_file:
            listed.append(open_file)

    def index(p: Path) -> tuple[int, str]:
        m = re.search(r"_(\d+)\.mcap$", p.name)
        return (int(m.group(1)) if m else 1 << 30, p.name)

    others = sorted((p for p in bag.glob("*.mcap") if p.name not in listed), key=index)
    files = [bag / name for name in dict.fromkeys(listed) if (bag / name).exists()] + others
    if not files:
        raise FileNotFoundError(f"{bag}: no .mcap file")
    return files


def read_messages(bag: str | Path, topics: set[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, log_time_ns, CDR bytes) of every message, file after file.

    Streams each MCAP file, so it also reads the open file of a bag whose recorder died (up to
    its last flushed chunk)."""
    for file in bag_files(bag):
        for schema, channel, message in _stream_records(file):
            if topics is None or channel.topic in topics:
                yield channel.topic, schema.name, message.log_time, message.data


def _stream_records(file: Path):
    from mcap.reader import NonSeekingReader

    with open(file, "rb") as fh:
        reader = NonSeekingReader(fh, validate_crcs=False)
        try:
            yield from reader.iter_messages(log_time_order=False)
        except Exception as exc:  # a torn final record after a crash ends the stream
            if not _is_truncation(exc):
                raise


def _is_truncation(exc: Exception) -> bool:
    from mcap.exceptions import EndOfFile, InvalidMagic

    return isinstance(exc, (EndOfFile, InvalidMagic, EOFError)) or "end of file" in str(exc).lower() \
        or "unexpected" in str(exc).lower()
