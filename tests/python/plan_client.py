#!/usr/bin/env python3
"""Asks ViT-A* for a plan with the Python Zenoh client (eclipse-zenoh) and prints it as JSON.

    pip install eclipse-zenoh==1.10.2 msgpack      # or scripts/install-zenoh.sh
    python3 plan_client.py 'vitastar/plan?map=office01;start=-5,-5;goal=5,5;planner=astar' [tcp/127.0.0.1:7447]

Exit codes: 0 a plan, 1 an error reply (printed as {"error": {...}}), 2 usage, 3 no reply.
"""
import json
import sys

import msgpack
import zenoh


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    selector = sys.argv[1]
    endpoint = sys.argv[2] if len(sys.argv) > 2 else "tcp/127.0.0.1:7447"
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as session:
        for reply in session.get(selector, timeout=30.0):
            if reply.ok is not None:
                raw = reply.ok.payload.to_bytes()
                plan = msgpack.unpackb(raw)
                print(json.dumps({"plan": plan, "payload_hex": raw.hex()}))
                return 0
            err = msgpack.unpackb(reply.err.payload.to_bytes())
            print(json.dumps({"error": err}))
            return 1
    print(json.dumps({"error": "no reply"}))
    return 3


if __name__ == "__main__":
    sys.exit(main())
