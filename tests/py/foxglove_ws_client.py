"""An independent Foxglove WebSocket client (the `websockets` package and `protobuf`, nothing of
lidartrack's): connects to `lidartrack run --foxglove-ws`, records the advertised channels,
subscribes to all of them, and decodes every message with the protobuf schema the advertisement
carries (a FileDescriptorSet), until the server closes the connection or the deadline passes.

Usage: foxglove_ws_client.py ws://HOST:PORT [DEADLINE_S]. Prints one JSON object: the server's
name, the channels by topic (schema name and encodings), and per decoded message its details
for the Rust test to compare with what the run wrote to its MCAP file."""
import base64
import json
import struct
import sys
import time

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

# The Foxglove SDK server's name for version 1 of the Foxglove WebSocket protocol (schemas
# inline in each advertisement; "foxglove.sdk.v1.1" would send them in a separate table).
SUBPROTOCOL = "foxglove.sdk.v1"
# Binary opcode of a server's message data (Foxglove WebSocket protocol v1).
MESSAGE_DATA = 0x01


def message_class(schema_name, schema_b64):
    """The protobuf class of `schema_name` from the advertised FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    added = set()
    # A file can be added only after the files it imports.
    while pending:
        ready = [f for f in pending if all(d in added for d in f.dependency)]
        if not ready:
            raise ValueError(f"{schema_name}: unresolvable imports in its schema")
        for f in ready:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def cloud(msg):
    fields = {fl.name: fl.offset for fl in msg.fields}
    # One copy of the bytes: each read of `msg.data` makes a new one.
    data, stride = msg.data, msg.point_stride
    n = len(data) // stride
    segs = [struct.unpack_from("<i", data, i * stride + fields["segment"])[0] for i in range(n)]
    return {"frame_id": msg.frame_id, "points": n, "fields": sorted(fields),
            "labelled": sum(1 for s in segs if s >= 0)}


def scene(msg):
    return {
        "deletions": [d.type for d in msg.deletions],
        "entities": [{
            "id": e.id,
            "frame_id": e.frame_id,
            "track_id": {kv.key: kv.value for kv in e.metadata}.get("track_id"),
            "cube": [e.cubes[0].pose.position.x, e.cubes[0].pose.position.y] if e.cubes else None,
            "texts": [t.text for t in e.texts],
        } for e in msg.entities],
    }


def main(url, deadline_s):
    out = {"server": None, "channels": {}, "clouds": [], "scenes": [], "transforms": 0}
    classes, by_sub = {}, {}
    end = time.monotonic() + deadline_s
    with connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=10) as ws:
        out["subprotocol"] = ws.subprotocol
        subscribed = False
        while time.monotonic() < end:
            try:
                raw = ws.recv(timeout=max(0.1, end - time.monotonic()))
            except (ConnectionClosed, TimeoutError):
                break
            if isinstance(raw, str):
                m = json.loads(raw)
                if m["op"] == "serverInfo":
                    out["server"] = m.get("name")
                elif m["op"] == "advertise":
                    subs = []
                    for ch in m["channels"]:
                        out["channels"][ch["topic"]] = {
                            "schema": ch["schemaName"],
                            "schema_encoding": ch.get("schemaEncoding"),
                            "message_encoding": ch["encoding"],
                        }
                        classes[ch["id"]] = (ch["topic"], ch["schemaName"],
                                             message_class(ch["schemaName"], ch["schema"]))
                        sub_id = len(by_sub) + 1
                        by_sub[sub_id] = ch["id"]
                        subs.append({"id": sub_id, "channelId": ch["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    subscribed = True
                continue
            if raw[0] != MESSAGE_DATA or not subscribed:
                continue
            sub_id, log_time = struct.unpack_from("<IQ", raw, 1)
            topic, schema_name, cls = classes[by_sub[sub_id]]
            msg = cls.FromString(raw[13:])
            if schema_name == "foxglove.PointCloud":
                out["clouds"].append({"log_time": log_time, **cloud(msg)})
            elif schema_name == "foxglove.SceneUpdate":
                out["scenes"].append({"log_time": log_time, **scene(msg)})
            elif schema_name == "foxglove.FrameTransform":
                out["transforms"] += 1
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 60.0)
