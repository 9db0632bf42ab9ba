"""``himos bag info`` and ``himos bag recover``: what ``ros2 bag info`` and ``ros2 bag reindex`` do.

:func:`recover` rebuilds the file a killed recorder left open (no summary, no footer) into a
complete MCAP file from its chunks, and lists it in ``metadata.yaml``; the closed files are never
touched.  :func:`info` prints a bag the way ``ros2 bag info`` does.
"""
from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import yaml

from himos_planning.recording.bag import _stream_records, bag_files, read_metadata, write_metadata


def recover(bag: str | Path) -> dict:
    """Rebuild the open file of ``bag`` into a complete one; returns what was done.

    ``{"file": name or None, "messages": n, "topics": {topic: n}}``; ``file`` is None when the
    recorder closed every file (nothing to do)."""
    from mcap.writer import CompressionType, Writer

    bag = Path(bag)
    info = read_metadata(bag)
    custom = dict(info.get("custom_data") or {})
    name = custom.get("open_file")
    if not name:
        return {"file": None, "messages": 0, "topics": {}}
    src = bag / name
    tmp = bag / (name + ".recovering")
    counts: Counter = Counter()
    start = end = None
    with open(tmp, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="himos (rosbag2 layout, recovered)")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        if src.exists():
            for schema, channel, message in _stream_records(src):
                if schema.id not in schemas:
                    schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
                if channel.id not in channels:
                    channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                                   schemas[schema.id], dict(channel.metadata))
                writer.add_message(channels[channel.id], log_time=message.log_time, data=message.data,
                                   publish_time=message.publish_time, sequence=message.sequence)
                counts[channel.topic] += 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = message.log_time if end is None else max(end, message.log_time)
        n = sum(counts.values())
        # the bag's metadata after the recovery, as rosbag2 stores it in each file
        files = list(info.get("files") or []) + [{
            "path": name, "starting_time": {"nanoseconds_since_epoch": start or 0},
            "duration": {"nanoseconds": (end - start) if start is not None else 0}, "message_count": n}]
        for t in info.get("topics_with_message_count") or []:
            t["message_count"] = int(t["message_count"]) + counts.get(t["topic_metadata"]["name"], 0)
        info["files"] = files
        info["relative_file_paths"] = list(info.get("relative_file_paths") or []) + [name]
        info["message_count"] = int(info.get("message_count") or 0) + n
        starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in files if f["message_count"]]
        ends = [f["starting_time"]["nanoseconds_since_epoch"] + f["duration"]["nanoseconds"]
                for f in files if f["message_count"]]
        if starts:
            info["starting_time"] = {"nanoseconds_since_epoch": min(starts)}
            info["duration"] = {"nanoseconds": max(ends) - min(starts)}
        custom.pop("open_file")
        custom["recovered"] = name
        info["custom_data"] = custom
        writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        writer.finish()
    tmp.replace(src)
    write_metadata(bag, info)
    return {"file": name, "messages": n, "topics": dict(counts)}


def _stamp(ns: int) -> str:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f"{time.strftime('%b %d %Y %H:%M:%S', time.localtime(sec))}.{nsec:09d} ({sec}.{nsec:09d})"


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} GiB"


def info(bag: str | Path) -> str:
    """The bag described as ``ros2 bag info`` does (files, size, storage, duration, topics)."""
    bag = Path(bag)
    meta = read_metadata(bag)
    files = bag_files(bag)
    custom = meta.get("custom_data") or {}
    start = int(meta["starting_time"]["nanoseconds_since_epoch"])
    duration = int(meta["duration"]["nanoseconds"])
    lines = [f"Files:             {files[0].name}"] + [f"                   {f.name}" for f in files[1:]]
    lines += [
        f"Bag size:          {_size(sum(f.stat().st_size for f in files))}",
        f"Storage id:        {meta['storage_identifier']}",
        f"ROS Distro:        {meta.get('ros_distro', '')}",
        f"Duration:          {duration / 1e9:.9f}s",
        f"Start:             {_stamp(start)}",
        f"End:               {_stamp(start + duration)}",
        f"Messages:          {meta['message_count']}",
    ]
    topics = meta.get("topics_with_message_count") or []
    for k, t in enumerate(topics):
        md = t["topic_metadata"]
        head = "Topic information: " if k == 0 else "                   "
        lines.append(f"{head}Topic: {md['name']} | Type: {md['type']} | Count: {t['message_count']} | "
                     f"Serialization Format: {md['serialization_format']}")
    if custom.get("open_file"):
        lines.append(f"Open file:         {custom['open_file']} (its recorder did not close it; its messages are "
                     "not counted above; `himos bag recover` completes it)")
    return "\n".join(lines)


def add_subcommand(sub) -> None:
    p = sub.add_parser("bag", help="rosbag2 bag tools: info, recover")
    bag_sub = p.add_subparsers(dest="bag_command", required=True)
    q = bag_sub.add_parser("info", help="describe a bag like `ros2 bag info`")
    q.add_argument("bag", help="bag folder")
    q.set_defaults(func=_info_main)
    q = bag_sub.add_parser("recover", help="complete the file a killed recorder left open")
    q.add_argument("bag", help="bag folder")
    q.set_defaults(func=_recover_main)


def _info_main(args) -> int:
    try:
        print(info(args.bag))
    except (OSError, ValueError, KeyError) as exc:
        print(f"himos bag info: {exc}", file=sys.stderr)
        return 1
    return 0


def _recover_main(args) -> int:
    try:
        done = recover(args.bag)
    except (OSError, ValueError, KeyError) as exc:
        print(f"himos bag recover: {exc}", file=sys.stderr)
        return 1
    if done["file"] is None:
        print(f"{args.bag}: every file is complete; nothing to recover")
    else:
        print(f"{args.bag}: recovered {done['file']} with {done['messages']} messages on {len(done['topics'])} topics")
    return 0
