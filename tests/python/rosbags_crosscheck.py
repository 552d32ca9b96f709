#!/usr/bin/env python3
"""Cross-checks pneumarm_interfaces against rosbags, an independent CDR implementation.

Usage: rosbags_crosscheck.py SAMPLES_JSON MSGS_DIR

SAMPLES_JSON is written by tests/msgs_rosbags.rs: for every generated message type its
type name, FIELDS, SCHEMA, TYPE_HASH and a few deterministic samples, each as JSON and as the
CDR bytes that the Rust crate encodes. MSGS_DIR is the crate's directory (msgs/ of the repository).

Checks, with rosbags as the outside reference:
  1. Our copies of the standard .msg files (MSGS_DIR/ros/<pkg>/msg/*.msg), parsed by rosbags'
     own .msg parser, define the same fields and constants as rosbags' ROS 2 Humble type store.
  2. pneumarm_msgs (MSGS_DIR/pneumarm_msgs/msg/*.msg) parses and registers in the store.
  3. For every type: our FIELDS equal the store's definition; our SCHEMA has the ros2msg
     layout that rosbags generates (the same nested types in the same order) and every
     section of it parses back to the store's definition.
  4. For every sample: the message built from our JSON with rosbags' classes serializes
     (serialize_cdr, little endian) to exactly our bytes, and deserialize_cdr of our bytes
     gives back our JSON values.
  5. For every type: our TYPE_HASH (RIHS01, REP 2011) equals rosbags' hash_rihs01 of the type
     in its ROS 2 Jazzy store (standard types) or registered from the .msg files there
     (pneumarm_msgs).

Prints one line per type and a summary; exits 1 on any mismatch.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.base import normalize_fieldname

SEPARATOR = '=' * 80

DTYPES = {
    'bool': np.bool_,
    'byte': np.uint8,
    'char': np.uint8,
    'int8': np.int8,
    'uint8': np.uint8,
    'int16': np.int16,
    'uint16': np.uint16,
    'int32': np.int32,
    'uint32': np.uint32,
    'int64': np.int64,
    'uint64': np.uint64,
    'float32': np.float32,
    'float64': np.float64,
}


def array_dtype(name: str):
    """The numpy dtype rosbags uses for an array or sequence of `name`: `byte[]` as int8
    (the same octets; it packs a scalar byte as a signed one too), the others as DTYPES."""
    return np.int8 if name == 'byte' else DTYPES[name]


INT_RANGES = {
    'byte': (0, 2**8 - 1),
    'char': (0, 2**8 - 1),
    'int8': (-(2**7), 2**7 - 1),
    'uint8': (0, 2**8 - 1),
    'int16': (-(2**15), 2**15 - 1),
    'uint16': (0, 2**16 - 1),
    'int32': (-(2**31), 2**31 - 1),
    'uint32': (0, 2**32 - 1),
    'int64': (-(2**63), 2**63 - 1),
    'uint64': (0, 2**64 - 1),
}


class Mismatch(Exception):
    """A difference between our data and rosbags'."""


def short_name(typename: str) -> str:
    """`pkg/msg/Type` -> `pkg/Type`."""
    pkg, _, name = typename.split('/')
    return f'{pkg}/{name}'


def full_name(name: str) -> str:
    """`pkg/Type` -> `pkg/msg/Type`."""
    pkg, typ = name.split('/')
    return f'{pkg}/msg/{typ}'


def canonical(desc: tuple) -> str:
    """The canonical .msg spelling of a rosbags field description."""
    kind, arg = desc
    if kind == Nodetype.BASE:
        name, bound = arg
        return f'string<={bound}' if name == 'string' and bound else name
    if kind == Nodetype.NAME:
        return short_name(arg)
    sub, count = arg
    inner = canonical(sub)
    if kind == Nodetype.ARRAY:
        return f'{inner}[{count}]'
    return f'{inner}[]' if count == 0 else f'{inner}[<={count}]'


def read_msg_dir(package: str, directory: Path) -> dict:
    """Parses every .msg file of a msg/ directory with rosbags' parser."""
    types: dict = {}
    for path in sorted(directory.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    return types


# ---------------------------------------------------------------------------------------------
# Building rosbags messages from our JSON, and comparing rosbags messages with it.


def scalar(name: str, value: object, path: str) -> object:
    if name == 'bool':
        if not isinstance(value, bool):
            raise Mismatch(f'{path}: expected a JSON bool, got {value!r}')
        return value
    if name in ('float32', 'float64'):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise Mismatch(f'{path}: expected a JSON number, got {value!r}')
        return float(value)
    if name == 'string':
        if not isinstance(value, str):
            raise Mismatch(f'{path}: expected a JSON string, got {value!r}')
        return value
    if isinstance(value, bool) or not isinstance(value, int):
        raise Mismatch(f'{path}: expected a JSON integer, got {value!r}')
    lo, hi = INT_RANGES[name]
    if not lo <= value <= hi:
        raise Mismatch(f'{path}: {value} out of range for {name}')
    if name == 'byte' and value > 127:
        # ROS 2's byte is an octet (0..255); rosbags packs a scalar byte with the signed
        # struct code 'b', so it takes the same wire byte as its two's-complement int8.
        return value - 256
    return value


def build(store, typename: str, value: object, path: str) -> object:
    """A rosbags message of `typename` from our JSON `value`."""
    fields = store.fielddefs[typename][1]
    if not isinstance(value, dict):
        raise Mismatch(f'{path}: expected a JSON object for {typename}, got {value!r}')
    names = [name for name, _ in fields]
    if sorted(value) != sorted(names):
        raise Mismatch(f'{path}: JSON fields {sorted(value)} != {typename} fields {sorted(names)}')
    kwargs = {
        normalize_fieldname(name): build_field(store, desc, value[name], f'{path}.{name}')
        for name, desc in fields
    }
    return store.types[typename](**kwargs)


def build_field(store, desc: tuple, value: object, path: str) -> object:
    kind, arg = desc
    if kind == Nodetype.BASE:
        return scalar(arg[0], value, path)
    if kind == Nodetype.NAME:
        return build(store, arg, value, path)
    (subkind, subarg), count = arg
    if not isinstance(value, list):
        raise Mismatch(f'{path}: expected a JSON array, got {value!r}')
    if kind == Nodetype.ARRAY and len(value) != count:
        raise Mismatch(f'{path}: {len(value)} elements for an array of {count}')
    if kind == Nodetype.SEQUENCE and count and len(value) > count:
        raise Mismatch(f'{path}: {len(value)} elements over the bound {count}')
    items = [
        build_field(store, (subkind, subarg), v, f'{path}[{i}]') for i, v in enumerate(value)
    ]
    if subkind == Nodetype.BASE and subarg[0] != 'string':
        return np.array(items, dtype=array_dtype(subarg[0]))
    return items


def same_scalar(name: str, got: object, want: object) -> bool:
    if name == 'float32':
        return np.float32(got).tobytes() == np.float32(want).tobytes()
    if name == 'float64':
        return struct.pack('<d', float(got)) == struct.pack('<d', float(want))
    if name == 'bool':
        return isinstance(want, bool) and bool(got) is want
    if name == 'string':
        return isinstance(got, str) and got == want
    if name == 'byte':
        # rosbags decodes a scalar byte as a signed int8: the same octet.
        return not isinstance(want, bool) and int(got) & 0xFF == want
    return not isinstance(want, bool) and int(got) == want


def compare(store, typename: str, got: object, want: dict, path: str) -> None:
    """Raises Mismatch unless the rosbags message `got` equals our JSON `want`."""
    if getattr(got, '__msgtype__', None) != typename:
        raise Mismatch(f'{path}: decoded a {type(got).__name__}, expected {typename}')
    for name, desc in store.fielddefs[typename][1]:
        compare_field(store, desc, getattr(got, normalize_fieldname(name)), want[name], f'{path}.{name}')


def compare_field(store, desc: tuple, got: object, want: object, path: str) -> None:
    kind, arg = desc
    if kind == Nodetype.BASE:
        if not same_scalar(arg[0], got, want):
            raise Mismatch(f'{path}: rosbags decoded {got!r}, ours is {want!r}')
        return
    if kind == Nodetype.NAME:
        compare(store, arg, got, want, path)
        return
    (subkind, subarg), _ = arg
    if len(got) != len(want):
        raise Mismatch(f'{path}: rosbags decoded {len(got)} elements, ours has {len(want)}')
    if subkind == Nodetype.BASE and subarg[0] != 'string':
        if not isinstance(got, np.ndarray) or got.dtype != np.dtype(array_dtype(subarg[0])):
            raise Mismatch(f'{path}: rosbags decoded {type(got).__name__}, not a {subarg[0]} array')
    for i, (g, w) in enumerate(zip(got, want)):
        compare_field(store, (subkind, subarg), g, w, f'{path}[{i}]')


# ---------------------------------------------------------------------------------------------
# The checks.


def check_standard_copies(store, msgs_dir: Path) -> tuple[int, list[str]]:
    """Our standard .msg copies against the ROS 2 Humble store; returns (count, problems)."""
    problems = []
    count = 0
    for pkg_dir in sorted((msgs_dir / 'ros').iterdir()):
        for typename, (consts, fields) in read_msg_dir(pkg_dir.name, pkg_dir / 'msg').items():
            count += 1
            if typename not in store.fielddefs:
                problems.append(f'{typename}: not in the ROS2_HUMBLE store')
                continue
            have_consts, have_fields = store.fielddefs[typename]
            if list(fields) != list(have_fields):
                problems.append(
                    f'{typename}: fields {[(n, canonical(d)) for n, d in fields]} != '
                    f'ROS2_HUMBLE {[(n, canonical(d)) for n, d in have_fields]}'
                )
            if sorted(consts) != sorted(have_consts):
                problems.append(f'{typename}: constants {consts} != ROS2_HUMBLE {have_consts}')
    return count, problems


def check_schema(store, typename: str, schema: str, definition: str) -> None:
    sections = schema.split(f'\n{SEPARATOR}\n')
    if sections[0] != definition:
        raise Mismatch('SCHEMA does not start with the definition')
    names = []
    for section in sections[1:]:
        first = section.partition('\n')[0]
        if not first.startswith('MSG: '):
            raise Mismatch(f'SCHEMA section starts with {first!r}, not "MSG: pkg/Type"')
        names.append(first[5:])
    for name, text in [(short_name(typename), sections[0])] + [
        (n, s.partition('\n')[2]) for n, s in zip(names, sections[1:])
    ]:
        parsed = get_types_from_msg(text, full_name(name))
        if parsed[full_name(name)][1] != store.fielddefs[full_name(name)][1]:
            raise Mismatch(f'SCHEMA section {name} does not parse to its definition')
    reference, _ = store.generate_msgdef(typename, ros_version=2)
    want = [line[5:] for line in reference.splitlines() if line.startswith('MSG: ')]
    if names != want:
        raise Mismatch(f'SCHEMA nested types {names} != rosbags {want}')
    if len(names) != len(set(names)):
        raise Mismatch(f'SCHEMA repeats a nested type: {names}')


def check_type(store, jazzy, entry: dict) -> str:
    """Checks one type; returns a short summary or raises Mismatch."""
    typename = entry['type_name']
    if typename not in store.fielddefs:
        raise Mismatch('not known to the type store')
    if typename not in jazzy.fielddefs:
        raise Mismatch('not known to the ROS2_JAZZY type store')
    want_hash = jazzy.hash_rihs01(typename)
    if entry['type_hash'] != want_hash:
        raise Mismatch(f'TYPE_HASH {entry["type_hash"]} != rosbags ROS2_JAZZY {want_hash}')
    want_fields = [(n, canonical(d)) for n, d in store.fielddefs[typename][1]]
    got_fields = [(f['name'], f['ros_type']) for f in entry['fields']]
    if got_fields != want_fields:
        raise Mismatch(f'FIELDS {got_fields} != rosbags {want_fields}')
    check_schema(store, typename, entry['schema'], entry['definition'])
    total = 0
    for sample in entry['samples']:
        ours = bytes.fromhex(sample['cdr_hex'])
        msg = build(store, typename, sample['json'], f'seed {sample["seed"]}')
        theirs = bytes(store.serialize_cdr(msg, typename, little_endian=True))
        if theirs != ours:
            first = next(
                (i for i, (a, b) in enumerate(zip(theirs, ours)) if a != b), min(len(theirs), len(ours))
            )
            raise Mismatch(
                f'seed {sample["seed"]}: CDR differs at byte {first} '
                f'(rosbags {len(theirs)} bytes, ours {len(ours)})\n'
                f'  rosbags {theirs.hex(" ")}\n  ours    {ours.hex(" ")}'
            )
        decoded = store.deserialize_cdr(ours, typename)
        compare(store, typename, decoded, sample['json'], f'seed {sample["seed"]}')
        total += len(ours)
    return (
        f'{len(entry["samples"])} samples, {total} bytes, {len(got_fields)} fields, '
        f'hash {want_hash[:15]}...'
    )


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    data = json.loads(Path(sys.argv[1]).read_text())
    msgs_dir = Path(sys.argv[2])

    store = get_typestore(Stores.ROS2_HUMBLE)
    failed = 0

    count, problems = check_standard_copies(store, msgs_dir)
    for p in problems:
        print(f'FAIL standard definition: {p}')
    failed += len(problems)
    print(f'standard definitions: {count} checked against ROS2_HUMBLE, {count - len(problems)} match')

    own = read_msg_dir('pneumarm_msgs', msgs_dir / 'pneumarm_msgs' / 'msg')
    store.register(own)
    print(f'pneumarm_msgs: registered {len(own)} types from the .msg files')
    # Type hashes follow Jazzy (the suite's distribution); Humble has none.
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    jazzy.register(own)

    ok = 0
    hashes = 0
    for entry in data['types']:
        try:
            summary = check_type(store, jazzy, entry)
        except Mismatch as exc:
            failed += 1
            print(f'FAIL {entry["type_name"]}: {exc}')
        except Exception as exc:  # noqa: BLE001 - report any rosbags error as a failure
            failed += 1
            print(f'FAIL {entry["type_name"]}: {type(exc).__name__}: {exc}')
        else:
            ok += 1
            print(f'ok   {entry["type_name"]}: {summary}')
        if entry['type_name'] in jazzy.fielddefs and entry['type_hash'] == jazzy.hash_rihs01(
            entry['type_name']
        ):
            hashes += 1
    types = len(data['types'])
    print(f'type hashes: {hashes} equal rosbags ROS2_JAZZY hash_rihs01')
    print(f'rosbags crosscheck: {types} types checked, {ok} ok, {types - ok} failed')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
