"""Independent read-back of a lidartrack Foxglove MCAP with the `mcap` Python package and its
protobuf decoder. Prints one JSON object: per topic the schema name, schema and message
encodings and message count, plus decoded details the Rust test compares with what it wrote."""
import json
import struct
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    out = {"channels": {}, "clouds": [], "scenes": [], "transforms": []}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            out["channels"][ch.topic] = {
                "schema": sc.name,
                "schema_encoding": sc.encoding,
                "message_encoding": ch.message_encoding,
                "count": summary.statistics.channel_message_counts.get(ch.id, 0),
            }
        counted = {}
        for schema, channel, message, msg in reader.iter_decoded_messages():
            counted[channel.topic] = counted.get(channel.topic, 0) + 1
            if schema.name == "foxglove.PointCloud":
                fields = {fl.name: (fl.offset, fl.type) for fl in msg.fields}
                # One copy of the bytes: each read of `msg.data` may make a new one.
                data, stride = msg.data, msg.point_stride
                n = len(data) // stride
                seg_off = fields["segment"][0]
                segs = [struct.unpack_from("<i", data, i * stride + seg_off)[0] for i in range(n)]
                xs = [struct.unpack_from("<f", data, i * stride + fields["x"][0])[0] for i in range(n)]
                out["clouds"].append({
                    "log_time": message.log_time, "frame_id": msg.frame_id, "points": n,
                    "fields": sorted(fields), "segments": segs, "x": xs,
                })
            elif schema.name == "foxglove.SceneUpdate":
                out["scenes"].append({
                    "log_time": message.log_time,
                    "deletions": [d.type for d in msg.deletions],
                    "entities": [{
                        "id": e.id, "frame_id": e.frame_id,
                        "cubes": [[c.pose.position.x, c.pose.position.y, c.size.x, c.size.y, c.size.z] for c in e.cubes],
                        "texts": [t.text for t in e.texts],
                        "arrows": [a.shaft_length for a in e.arrows],
                        "lines": [len(l.points) for l in e.lines],
                    } for e in msg.entities],
                })
            elif schema.name == "foxglove.FrameTransform":
                out["transforms"].append([msg.parent_frame_id, msg.child_frame_id,
                                          msg.translation.x, msg.translation.y])
        out["decoded_counts"] = counted
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
