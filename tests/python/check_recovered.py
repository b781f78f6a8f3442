"""Opens a file written by `orion-sim recover` with the Python readers and prints one JSON line.

    python3 tests/python/check_recovered.py RECOVERED.mcap CUT.mcap

RECOVERED.mcap is read through its summary by `mcap.reader.make_reader(f).iter_decoded_messages()`
(every message decoded by the `mcap-ros2-support` decoder) and by rosbags' `AnyReader` (every
message deserialised); CUT.mcap, the recording as the crash left it, is given to
`make_reader(f).iter_messages()`, which is expected to fail. Output:

    {"make_reader": N, "make_reader_topics": {...}, "anyreader": N, "anyreader_topics": {...},
     "cut_error": "McapError: ..." or null, "cut_messages": N read before the failure}

Run by tests/record_recover.rs; exits 1 (with the traceback) when a reader fails on the
recovered file.
"""

import json
import sys
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader


def read_recovered(path: Path) -> dict:
    out = {}
    topics = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, "the recovered file has no summary"
        assert summary.chunk_indexes, "the recovered file has no chunk indexes"
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            topics[channel.topic] += 1
    out["make_reader"] = sum(topics.values())
    out["make_reader_topics"] = dict(sorted(topics.items()))
    out["statistics_message_count"] = summary.statistics.message_count if summary.statistics else None

    topics = Counter()
    with AnyReader([path]) as reader:
        for connection, _timestamp, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            topics[connection.topic] += 1
        out["anyreader_message_count"] = reader.message_count
    out["anyreader"] = sum(topics.values())
    out["anyreader_topics"] = dict(sorted(topics.items()))
    return out


def read_cut(path: Path) -> dict:
    n = 0
    try:
        with open(path, "rb") as f:
            for _ in make_reader(f).iter_messages():
                n += 1
    except Exception as e:  # any failure counts: the point is that the reader cannot open it
        return {"cut_error": f"{type(e).__name__}: {e}", "cut_messages": n}
    return {"cut_error": None, "cut_messages": n}


def main() -> None:
    recovered, cut = Path(sys.argv[1]), Path(sys.argv[2])
    out = read_recovered(recovered)
    out.update(read_cut(cut))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
