#!/usr/bin/env python3
"""Validate a wbhold MCAP log independently of the Rust `mcap` crate.

Usage:
    .deps/venv/bin/python tests/validate_mcap.py FILE.mcap [--expect-topics /tf,/scene,...]

Checks:
  * a sequential pass over every record with CRC validation (chunk CRCs, data section CRC),
    plus the summary section CRC from the footer;
  * the summary section is present, with statistics whose counts match the messages;
  * every message decodes: protobuf through mcap_protobuf's DecoderFactory (using the schema
    embedded in the file), JSON through json.loads; `foxglove.*` protobuf schemas must agree
    with the canonical ones of foxglove_schemas_protobuf (field names, numbers and types);
  * every expected topic (default: the wbhold topics) has at least one message;
  * log and publish times are non-zero and non-decreasing per topic (in file order), and
    in-message `timestamp` fields equal the message's log time.

Prints one JSON line `{"ok": true, "messages": N, "topics": {...}}` and exits 0, or prints
each problem followed by `{"ok": false, ...}` and exits 1.

Needs the venv made by `python3 scripts/setup.py` (mcap, mcap-protobuf-support,
foxglove-schemas-protobuf).
"""

import argparse
import importlib
import json
import os
import sys
import zlib
from collections import Counter

try:
    from mcap.decoder import DecoderFactory as McapDecoderFactory
    from mcap.reader import make_reader
    from mcap.records import Channel, DataEnd, Footer, Message, Statistics
    from mcap.stream_reader import StreamReader
    from mcap.well_known import MessageEncoding
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
except ImportError as err:  # pragma: no cover - environment problem
    print(f"missing Python packages ({err}); run `python3 scripts/setup.py` and use .deps/venv/bin/python")
    sys.exit(1)

DEFAULT_TOPICS = "/tf,/scene,/joint_states,/touch,/events"
MAX_PROBLEMS = 50
MAGIC_LEN = 8
# Footer record: opcode (1) + length (8) + summary_start (8) + summary_offset_start (8) + crc (4).
FOOTER_CRC_LEN = 4


class JsonDecoderFactory(McapDecoderFactory):
    """Decodes `json` channels (any schema or none)."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != MessageEncoding.JSON:
            return None
        return lambda data: json.loads(data)


class Problems:
    def __init__(self):
        self.items = []
        self.suppressed = 0

    def add(self, text):
        if len(self.items) < MAX_PROBLEMS:
            self.items.append(text)
        else:
            self.suppressed += 1

    def __bool__(self):
        return bool(self.items)


def stream_pass(path, problems):
    """Reads every record with CRC checks. Returns (per-channel message counts, channels)."""
    counts = Counter()
    channels = {}
    last_time = {}
    saw_data_end = saw_footer = False
    footer = None
    try:
        with open(path, "rb") as f:
            reader = StreamReader(f, skip_magic=False, emit_chunks=False, validate_crcs=True)
            for record in reader.records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    counts[record.channel_id] += 1
                    topic = channels.get(record.channel_id)
                    name = topic.topic if topic else f"channel {record.channel_id}"
                    if topic is None:
                        problems.add(f"message on channel {record.channel_id} before its Channel record")
                    if record.log_time == 0 or record.publish_time == 0:
                        problems.add(f"{name}: message {record.sequence} has a zero log/publish time")
                    prev = last_time.get(record.channel_id)
                    if prev is not None and record.log_time < prev:
                        problems.add(f"{name}: log_time goes backwards ({prev} -> {record.log_time})")
                    last_time[record.channel_id] = record.log_time
                elif isinstance(record, DataEnd):
                    saw_data_end = True
                    if record.data_section_crc == 0:
                        problems.add("data section CRC is not set (0)")
                elif isinstance(record, Footer):
                    saw_footer = True
                    footer = record
    except Exception as err:  # CRC errors, truncation, bad records
        problems.add(f"sequential read failed: {type(err).__name__}: {err}")
        return counts, channels
    if not saw_data_end:
        problems.add("no DataEnd record")
    if not saw_footer:
        problems.add("no Footer record")
    elif footer.summary_start == 0:
        problems.add("footer says there is no summary section")
    else:
        check_summary_crc(path, footer, problems)
    return counts, channels


def check_summary_crc(path, footer, problems):
    if footer.summary_crc == 0:
        problems.add("summary CRC is not set (0)")
        return
    size = os.path.getsize(path)
    end = size - MAGIC_LEN - FOOTER_CRC_LEN
    with open(path, "rb") as f:
        f.seek(footer.summary_start)
        data = f.read(end - footer.summary_start)
    crc = zlib.crc32(data) & 0xFFFFFFFF
    if crc != footer.summary_crc:
        problems.add(f"summary CRC mismatch: footer {footer.summary_crc:#010x}, computed {crc:#010x}")


def canonical_class(schema_name):
    """The foxglove_schemas_protobuf class for `foxglove.X`, or None."""
    if not schema_name.startswith("foxglove."):
        return None
    short = schema_name.split(".", 1)[1]
    try:
        module = importlib.import_module(f"foxglove_schemas_protobuf.{short}_pb2")
    except ImportError:
        return None
    return getattr(module, short, None)


def compare_descriptors(file_desc, canon_desc, problems, where, seen):
    if canon_desc.full_name in seen:
        return
    seen.add(canon_desc.full_name)
    file_fields = {f.name: f for f in file_desc.fields}
    for cf in canon_desc.fields:
        ff = file_fields.get(cf.name)
        if ff is None:
            problems.add(f"{where}: schema {file_desc.full_name} lacks field {cf.name}")
            continue
        if ff.number != cf.number or ff.type != cf.type:
            problems.add(
                f"{where}: field {file_desc.full_name}.{cf.name} is #{ff.number} type {ff.type}, "
                f"canonical #{cf.number} type {cf.type}"
            )
        elif cf.message_type is not None and ff.message_type is not None:
            compare_descriptors(ff.message_type, cf.message_type, problems, where, seen)


def stamp_ns(ts):
    """Nanoseconds of a google.protobuf.Timestamp (what foxglove schemas use)."""
    return ts.seconds * 1_000_000_000 + ts.nanos


def check_stamps(topic, msg, log_time, problems):
    """In-message timestamps of the foxglove types wbhold writes must equal the log time."""
    stamps = []
    if hasattr(msg, "HasField"):
        fields = {f.name for f in msg.DESCRIPTOR.fields}
        if "timestamp" in fields and msg.HasField("timestamp"):
            stamps.append(stamp_ns(msg.timestamp))
        for repeated in ("transforms", "entities"):
            if repeated in fields:
                stamps.extend(stamp_ns(m.timestamp) for m in getattr(msg, repeated) if m.HasField("timestamp"))
    for ns in stamps:
        if ns != log_time:
            problems.add(f"{topic}: in-message timestamp {ns} != log_time {log_time}")
            return


def decode_pass(path, problems):
    """Decodes every message via make_reader. Returns (per-topic counts, total)."""
    topics = Counter()
    total = 0
    checked_schemas = set()
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            problems.add("no summary section")
        elif not isinstance(summary.statistics, Statistics):
            problems.add("summary has no Statistics record")
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                total += 1
                topics[channel.topic] += 1
                if schema is not None and schema.id not in checked_schemas:
                    checked_schemas.add(schema.id)
                    canon = canonical_class(schema.name)
                    if canon is not None and hasattr(decoded, "DESCRIPTOR"):
                        compare_descriptors(decoded.DESCRIPTOR, canon.DESCRIPTOR, problems, channel.topic, set())
                if channel.message_encoding == MessageEncoding.JSON:
                    if not isinstance(decoded, dict):
                        problems.add(f"{channel.topic}: JSON message is not an object")
                    elif "names" in decoded and "force" in decoded and len(decoded["names"]) != len(decoded["force"]):
                        problems.add(f"{channel.topic}: names/force lengths differ")
                else:
                    check_stamps(channel.topic, decoded, message.log_time, problems)
        except Exception as err:
            problems.add(f"decoding failed after {total} messages: {type(err).__name__}: {err}")
        if summary is not None and isinstance(summary.statistics, Statistics):
            stats = summary.statistics
            if stats.message_count != total:
                problems.add(f"statistics say {stats.message_count} messages, decoded {total}")
            for cid, count in stats.channel_message_counts.items():
                ch = summary.channels.get(cid)
                name = ch.topic if ch else f"channel {cid}"
                if topics.get(name, 0) != count and ch is not None:
                    problems.add(f"{name}: statistics say {count} messages, decoded {topics.get(name, 0)}")
            if summary.statistics.chunk_count and not summary.chunk_indexes:
                problems.add("file has chunks but no chunk indexes")
    return topics, total


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file")
    parser.add_argument(
        "--expect-topics",
        default=DEFAULT_TOPICS,
        help=f"comma-separated topics that need >= 1 message (default {DEFAULT_TOPICS}; '' for none)",
    )
    args = parser.parse_args(argv)
    problems = Problems()
    if not os.path.isfile(args.file):
        print(f"{args.file}: no such file")
        print(json.dumps({"ok": False, "problems": 1}))
        return 1

    stream_counts, _ = stream_pass(args.file, problems)
    topics, total = Counter(), 0
    try:
        topics, total = decode_pass(args.file, problems)
    except Exception as err:
        problems.add(f"cannot open with make_reader: {type(err).__name__}: {err}")
    if sum(stream_counts.values()) != total and not problems:
        problems.add(f"sequential pass saw {sum(stream_counts.values())} messages, decoding saw {total}")
    for topic in filter(None, (t.strip() for t in args.expect_topics.split(","))):
        if topics.get(topic, 0) == 0:
            problems.add(f"expected topic {topic} has no messages")

    if problems:
        for p in problems.items:
            print(f"problem: {p}")
        if problems.suppressed:
            print(f"... and {problems.suppressed} more problems")
        print(json.dumps({"ok": False, "problems": len(problems.items) + problems.suppressed, "messages": total,
                          "topics": dict(sorted(topics.items()))}))
        return 1
    print(json.dumps({"ok": True, "messages": total, "topics": dict(sorted(topics.items()))}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
