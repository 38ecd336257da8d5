"""Reads an RCS run log with PyPI's `mcap` + `mcap-protobuf-support` only (decoding from the
schemas stored in the file) and compares it with what the Rust reader decoded.

usage: check_mcap_protobuf.py LOG.mcap EXPECT.json
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

log, expect_path = sys.argv[1], sys.argv[2]
expect = json.load(open(expect_path))
protobuf_topics = list(expect["counts"].keys())
counts = {}
arms = []
scene = None
with open(log, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, proto in reader.iter_decoded_messages(topics=protobuf_topics):
        assert schema.encoding == "protobuf", schema
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/rcs/arm":
            arms.append((message.log_time, list(proto.measured_curvature_per_m), list(proto.valve_commands)))
        if channel.topic == "/arm/scene" and scene is None:
            scene = proto
assert counts == expect["counts"], (counts, expect["counts"])
for (t, k, v), e in zip(arms, expect["arms"]):
    # Python floats are IEEE doubles: equality is bit-exact here.
    assert t == e["log_time_ns"], (t, e)
    assert k == e["measured_curvature_per_m"], (k, e)
    assert v == e["valve_commands"], (v, e)
assert scene.entities[0].frame_id == "base"
assert len(scene.entities[0].lines) == expect["sections"]
print(f"python mcap + protobuf: {counts}; {len(expect['arms'])} arm records equal bit for bit")
