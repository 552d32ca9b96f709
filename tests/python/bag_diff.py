"""Compare the messages of two MCAP bags topic by topic, the data byte for byte.

    python tests/python/bag_diff.py BAG_A BAG_B [--ignore-topic T ...]

A bag is a recorder's folder (its *.mcap) or an .mcap file. The log times are not compared:
they are the recorder's `/clock` at arrival, which depends on arrival order. Each topic is
compared from the two bags' first common message (at most three skipped in either: the
recorder may match a writer a moment after its first message), up to the shorter of the two
(the last periods may be in flight when the launcher stops the nodes; at most three messages
more in either). Prints one line per topic; exit status 0 when every topic agrees, 1 when one
differs (its first differing message named), 2 for a bad argument.
"""

import argparse
import pathlib
import sys

from mcap.reader import make_reader


def mcap_file(path):
    p = pathlib.Path(path)
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if len(files) != 1:
            sys.exit(f"bag_diff: {p}: expected one .mcap, found {len(files)}")
        return files[0]
    return p


def messages(path):
    out = {}
    with open(mcap_file(path), "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def compare(x, y):
    """None when they agree, else why not."""
    offsets = sorted(((i, j) for i in range(4) for j in range(4)), key=lambda o: (o[0] + o[1], o[0]))
    for i, j in offsets:
        if (i < len(x) and j < len(y) and x[i] == y[j]) or (i >= len(x) and j >= len(y)):
            break
    else:
        return "no common message among the first four of either bag"
    x, y = x[i:], y[j:]
    if abs(len(x) - len(y)) > 3:
        return f"{len(x)} vs {len(y)} messages"
    for k, (a, b) in enumerate(zip(x, y)):
        if a != b:
            return f"message {k} differs ({len(a)} vs {len(b)} bytes)"
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--ignore-topic", action="append", default=[])
    args = ap.parse_args()
    a, b = messages(args.a), messages(args.b)
    bad = 0
    for topic in sorted(set(a) | set(b)):
        if topic in args.ignore_topic:
            print(f"{topic}: ignored")
            continue
        if topic not in a or topic not in b:
            print(f"{topic}: only in {'the first' if topic in a else 'the second'} bag")
            bad += 1
            continue
        why = compare(a[topic], b[topic])
        n = min(len(a[topic]), len(b[topic]))
        print(f"{topic}: {'identical' if why is None else why} ({n} messages)")
        bad += why is not None
    print(f"{bad} of {len(set(a) | set(b))} topics differ")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
