#!/usr/bin/env python3
"""Reads pneumarm_recorder bags with outside readers: PyPI `mcap` + `mcap-ros2-support`, and
`rosbags`. Used by nodes/recorder/tests/*.rs.

Usage:
  recorder_bags.py check BAG_DIR EXPECTED_JSON MSGS_DIR
      Decodes every message of the bag with mcap_ros2 (from the MCAP file) and with rosbags'
      AnyReader (from the bag directory, types built from the ros2msg schemas in the file),
      and compares each with EXPECTED_JSON (written by the Rust test: per topic its type and
      messages with log time, publish time and value as JSON). Also checks the file's
      profile, encodings, QoS and type hash metadata against metadata.yaml, that the types
      rosbags built from the bag equal MSGS_DIR/pneumarm_msgs/msg/*.msg, that every topic's
      type_description_hash in metadata.yaml is rosbags' RIHS01 hash of its type (the
      ROS2_JAZZY store for the standard types, the .msg files for pneumarm_msgs), and that
      AnyReader opens the bag without a warning. Exits 1 on any mismatch.
  recorder_bags.py stream MCAP_FILE
      Reads a possibly truncated MCAP file with mcap's streaming (non-seeking) reader, record
      by record, until the data ends or the file breaks off; decodes every message with
      mcap_ros2. Prints JSON: message count per topic, the joint-state indices
      (effort[0] / 7) in file order, and the error that ended reading, if any.
  recorder_bags.py rosbags BAG_DIR
      Opens the bag directory with rosbags' AnyReader and decodes every message. Prints JSON:
      whether it opened, the error if not, message count per topic, joint-state indices.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path

SEPARATOR = '=' * 80


class Mismatch(Exception):
    """A difference between what a reader decoded and what was written."""


def field(obj: object, name: str) -> object:
    if hasattr(obj, name):
        return getattr(obj, name)
    if hasattr(obj, name + '_'):
        return getattr(obj, name + '_')
    raise Mismatch(f'decoded {type(obj).__name__} has no field {name!r}')


def compare(got: object, want: object, path: str) -> None:
    """Raises Mismatch unless the decoded `got` equals the JSON `want`."""
    if isinstance(want, dict):
        for key, value in want.items():
            compare(field(got, key), value, f'{path}.{key}')
        return
    if isinstance(want, list):
        items = list(got) if not isinstance(got, (bytes, bytearray)) else list(got)
        if len(items) != len(want):
            raise Mismatch(f'{path}: {len(items)} elements decoded, {len(want)} written')
        for i, (g, w) in enumerate(zip(items, want)):
            compare(g, w, f'{path}[{i}]')
        return
    if isinstance(want, bool):
        if bool(got) is not want:
            raise Mismatch(f'{path}: decoded {got!r}, written {want!r}')
        return
    if isinstance(want, int):
        if isinstance(got, float) or int(got) != want:
            raise Mismatch(f'{path}: decoded {got!r}, written {want!r}')
        return
    if isinstance(want, float):
        g = float(got)
        if not (g == want or (math.isnan(g) and math.isnan(want))):
            raise Mismatch(f'{path}: decoded {g!r}, written {want!r}')
        return
    if isinstance(want, str):
        if got != want:
            raise Mismatch(f'{path}: decoded {got!r}, written {want!r}')
        return
    raise Mismatch(f'{path}: unexpected JSON value {want!r}')


def mcap_file(bag: Path) -> Path:
    from ruamel.yaml import YAML

    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = meta['relative_file_paths']
    if len(files) != 1:
        raise Mismatch(f'expected one file in metadata.yaml, got {files}')
    return bag / files[0]


def check_mcap(bag: Path, expected: dict) -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from ruamel.yaml import YAML

    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    if meta['version'] != 8:
        raise Mismatch(f'metadata version {meta["version"]}, expected 8')
    qos_by_topic = {
        t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
        for t in meta['topics_with_message_count']
    }
    hash_by_topic = {
        t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
        for t in meta['topics_with_message_count']
    }
    count_by_topic = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    with mcap_file(bag).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != 'ros2':
            raise Mismatch(f'MCAP profile {header.profile!r}')
        summary = reader.get_summary()
        if summary is None:
            raise Mismatch('no MCAP summary')
        for schema in summary.schemas.values():
            if schema.encoding != 'ros2msg' or schema.name.count('/') != 2 or '/msg/' not in schema.name:
                raise Mismatch(f'schema {schema.name!r} encoding {schema.encoding!r}')
        for channel in summary.channels.values():
            if channel.message_encoding != 'cdr':
                raise Mismatch(f'{channel.topic}: message encoding {channel.message_encoding!r}')
            if channel.metadata.get('offered_qos_profiles') != qos_by_topic.get(channel.topic):
                raise Mismatch(f'{channel.topic}: channel QoS differs from metadata.yaml')
            # Jazzy's rosbag2_storage_mcap stores the type hash as channel metadata too.
            if channel.metadata.get('topic_type_hash') != hash_by_topic.get(channel.topic):
                raise Mismatch(f'{channel.topic}: channel topic_type_hash differs from metadata.yaml')
        got: dict[str, list] = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            got.setdefault(channel.topic, []).append((schema.name, message, decoded))
    total = 0
    for topic, want in expected['topics'].items():
        msgs = got.get(topic, [])
        if len(msgs) != len(want['messages']):
            raise Mismatch(f'mcap {topic}: {len(msgs)} messages, {len(want["messages"])} written')
        if count_by_topic.get(topic) != len(want['messages']):
            raise Mismatch(f'metadata.yaml {topic}: count {count_by_topic.get(topic)}')
        for i, ((schema_name, message, decoded), w) in enumerate(zip(msgs, want['messages'])):
            if schema_name != want['type']:
                raise Mismatch(f'mcap {topic}: schema {schema_name}, expected {want["type"]}')
            if message.log_time != w['log_time'] or message.publish_time != w['publish_time']:
                raise Mismatch(f'mcap {topic}[{i}]: times {message.log_time}/{message.publish_time}')
            compare(decoded, w['value'], f'mcap {topic}[{i}]')
        total += len(msgs)
        print(f'ok   mcap {topic}: {len(msgs)} messages of {want["type"]}')
    extra = set(got) - set(expected['topics'])
    if extra:
        raise Mismatch(f'mcap: unexpected topics {sorted(extra)}')
    return total


def read_msg_dir(package: str, directory: Path) -> dict:
    from rosbags.typesys import get_types_from_msg

    types: dict = {}
    for path in sorted(directory.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    return types


def check_hashes(bag: Path, msgs_dir: Path) -> int:
    """Every topic's type_description_hash against rosbags' hash_rihs01 of its type."""
    from rosbags.typesys import Stores, get_typestore
    from ruamel.yaml import YAML

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(read_msg_dir('pneumarm_msgs', msgs_dir / 'pneumarm_msgs' / 'msg'))
    meta = YAML(typ='safe').load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    count = 0
    for t in meta['topics_with_message_count']:
        topic = t['topic_metadata']
        want = store.hash_rihs01(topic['type'])
        if topic['type_description_hash'] != want:
            raise Mismatch(
                f'metadata.yaml {topic["name"]}: type_description_hash '
                f'{topic["type_description_hash"]!r}, rosbags has {want} for {topic["type"]}'
            )
        count += 1
        print(f'ok   hash {topic["name"]}: {topic["type"]} {want}')
    return count


def check_rosbags(bag: Path, expected: dict, msgs_dir: Path) -> int:
    from rosbags.highlevel import AnyReaderError

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            total = read_with_rosbags(bag, expected, msgs_dir)
        except AnyReaderError as exc:
            # Among others: a digest that is not the hash of the type built from the schema.
            raise Mismatch(f'rosbags: {exc}') from None
    if caught:
        raise Mismatch(f'rosbags warned: {[str(w.message) for w in caught]}')
    return total


def read_with_rosbags(bag: Path, expected: dict, msgs_dir: Path) -> int:
    from rosbags.highlevel import AnyReader

    own = read_msg_dir('pneumarm_msgs', msgs_dir / 'pneumarm_msgs' / 'msg')
    got: dict[str, list] = {}
    # Opening compares each connection's digest (metadata.yaml's type_description_hash) with
    # the RIHS01 hash of the type it builds from the bag's schema, and refuses a mismatch.
    with AnyReader([bag]) as reader:
        for c in reader.connections:
            if not c.digest.startswith('RIHS01_'):
                raise Mismatch(f'rosbags {c.topic}: digest {c.digest!r}, not a RIHS01 hash')
        # AnyReader built its type store from the ros2msg schemas stored in the bag.
        store = reader.typestore
        for name, (consts, fields) in own.items():
            if name not in store.fielddefs:
                if any(c.msgtype == name for c in reader.connections):
                    raise Mismatch(f'rosbags: {name} used but not built from the bag')
                continue
            have_consts, have_fields = store.fielddefs[name]
            if list(have_fields) != list(fields) or sorted(have_consts) != sorted(consts):
                raise Mismatch(f'rosbags: {name} from the bag schema differs from its .msg file')
        topics = {c.topic for c in reader.connections}
        if topics != set(expected['topics']):
            raise Mismatch(f'rosbags: topics {sorted(topics)} != {sorted(expected["topics"])}')
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            got.setdefault(connection.topic, []).append((connection.msgtype, timestamp, msg))
        counts = {c.topic: c.msgcount for c in reader.connections}
    total = 0
    for topic, want in expected['topics'].items():
        msgs = got.get(topic, [])
        if counts.get(topic) != len(want['messages']):
            raise Mismatch(f'rosbags {topic}: connection count {counts.get(topic)}')
        if len(msgs) != len(want['messages']):
            raise Mismatch(f'rosbags {topic}: {len(msgs)} messages, {len(want["messages"])} written')
        # rosbags yields messages in log-time order; the test writes each topic in that order.
        for i, ((msgtype, timestamp, msg), w) in enumerate(zip(msgs, want['messages'])):
            if msgtype != want['type']:
                raise Mismatch(f'rosbags {topic}: type {msgtype}')
            if timestamp != w['log_time']:
                raise Mismatch(f'rosbags {topic}[{i}]: log time {timestamp} != {w["log_time"]}')
            compare(msg, w['value'], f'rosbags {topic}[{i}]')
        total += len(msgs)
        print(f'ok   rosbags {topic}: {len(msgs)} messages of {want["type"]}')
    return total


def joint_index(msg: object) -> int:
    return int(float(list(msg.effort)[0])) // 7


def stream(path: Path) -> dict:
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    schemas: dict = {}
    channels: dict = {}
    decoders: dict = {}
    counts: dict[str, int] = {}
    indices: list[int] = []
    error = None
    with path.open('rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if record.channel_id not in decoders:
                        decoders[record.channel_id] = factory.decoder_for(
                            channel.message_encoding, schemas[channel.schema_id]
                        )
                    msg = decoders[record.channel_id](record.data)
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
                    if channel.topic == '/joint_states':
                        indices.append(joint_index(msg))
        except Exception as exc:  # noqa: BLE001 - the end of a truncated file
            error = f'{type(exc).__name__}: {exc}'
    return {'counts': counts, 'joint_indices': indices, 'error': error}


def rosbags_read(bag: Path) -> dict:
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    indices: list[int] = []
    try:
        with AnyReader([bag]) as reader:
            for connection, _, raw in reader.messages():
                msg = reader.deserialize(raw, connection.msgtype)
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
                if connection.topic == '/joint_states':
                    indices.append(joint_index(msg))
    except Exception as exc:  # noqa: BLE001 - reported to the caller
        return {'opened': False, 'error': f'{type(exc).__name__}: {exc}', 'counts': counts}
    return {'opened': True, 'error': None, 'counts': counts, 'joint_indices': indices}


def main() -> int:
    if len(sys.argv) >= 2 and sys.argv[1] == 'check' and len(sys.argv) == 5:
        bag, expected, msgs_dir = Path(sys.argv[2]), json.loads(Path(sys.argv[3]).read_text()), Path(sys.argv[4])
        try:
            n_mcap = check_mcap(bag, expected)
            n_hashes = check_hashes(bag, msgs_dir)
            n_rosbags = check_rosbags(bag, expected, msgs_dir)
        except Mismatch as exc:
            print(f'FAIL {exc}')
            return 1
        print(f'mcap: {n_mcap} messages decoded and equal')
        print(f'type hashes: {n_hashes} topics equal rosbags RIHS01')
        print(f'rosbags: {n_rosbags} messages decoded and equal')
        return 0
    if len(sys.argv) == 3 and sys.argv[1] == 'stream':
        print(json.dumps(stream(Path(sys.argv[2]))))
        return 0
    if len(sys.argv) == 3 and sys.argv[1] == 'rosbags':
        print(json.dumps(rosbags_read(Path(sys.argv[2]))))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
