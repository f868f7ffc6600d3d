#!/usr/bin/env python3
"""A fleet driving a covplan session from Python, written from the proto alone.

Uploads a region, starts a session of three robots, and for every frame it receives moves each
simulated robot towards its setpoint and reports where it is (with a little noise). Checks that
no setpoint step exceeds the session's speed limit and prints a JSON summary.

  bash client/examples/python/gen_stubs.sh /tmp/covplan_py
  PYTHONPATH=/tmp/covplan_py /usr/bin/python3 client/examples/python/fleet.py \
      --server 127.0.0.1:50051 --region examples/yard.geojson --frames 40
"""
import argparse
import os
import json
import math
import queue
import random
import sys

import grpc
import health_pb2
import health_pb2_grpc
from covplan.v1 import covplan_pb2 as pb
from covplan.v1 import covplan_pb2_grpc as rpc


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", default="127.0.0.1:50051")
    ap.add_argument("--region", required=True, help="GeoJSON file")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--ca", help="PEM file of the CA that signed the server's certificate (TLS)")
    ap.add_argument("--api-key", default=os.environ.get("COVPLAN_API_KEY"), help="or COVPLAN_API_KEY")
    args = ap.parse_args()
    random.seed(7)

    # A server that restarts takes a moment to listen again: the channel reconnects with a backoff
    # (0.25 s, doubling to 5 s), and every call waits for it (wait_for_ready) within its timeout
    # instead of failing UNAVAILABLE at once.
    options = [("grpc.initial_reconnect_backoff_ms", 250), ("grpc.max_reconnect_backoff_ms", 5000)]
    if args.ca:
        with open(args.ca, "rb") as f:
            channel = grpc.secure_channel(args.server, grpc.ssl_channel_credentials(root_certificates=f.read()),
                                          options=options)
    else:
        channel = grpc.insecure_channel(args.server, options=options)
    # The key goes on every covplan call as "authorization: Bearer <key>" (health checks need none).
    md = [("authorization", "Bearer " + args.api_key)] if args.api_key else None
    health = health_pb2_grpc.HealthStub(channel).Check(
        health_pb2.HealthCheckRequest(service="covplan.v1.Sessions"), timeout=10, wait_for_ready=True)
    if health.status != health_pb2.HealthCheckResponse.SERVING:
        print("covplan.v1.Sessions is not serving", file=sys.stderr)
        return 1
    regions = rpc.RegionsStub(channel)
    sessions = rpc.SessionsStub(channel)
    with open(args.region) as f:
        region = regions.CreateRegion(pb.CreateRegionRequest(geojson=f.read()), timeout=60, metadata=md,
                                      wait_for_ready=True)
    rate, speed = 20.0, 1.5
    session = sessions.CreateSession(
        pb.CreateSessionRequest(region_id=region.id, agents=[pb.AgentSpec(id=i) for i in ("r1", "r2", "r3")],
                                rate_hz=rate, max_speed=speed), timeout=60, metadata=md, wait_for_ready=True)

    outbox = queue.Queue()
    outbox.put(pb.DriveRequest(session_id=session.id))

    def requests():
        while True:
            item = outbox.get()
            if item is None:
                return
            yield item

    robots, last, frames, worst, refused = {}, {}, 0, 0.0, 0
    stream = sessions.Drive(requests(), timeout=60, metadata=md, wait_for_ready=True)
    for frame in stream:
        frames += 1
        refused += sum(1 for r in frame.report_results if r.outcome == pb.REPORT_REJECTED)
        reports = []
        for a in frame.agents:
            if a.mode != pb.AGENT_ACTIVE:
                continue
            p = (a.position.x, a.position.y)
            if a.id in last and frame.tick - last[a.id][0] == 1:
                worst = max(worst, math.dist(p, last[a.id][1]) / (speed / rate))
            last[a.id] = (frame.tick, p)
            x, y = robots.get(a.id, p)
            dx, dy = p[0] - x, p[1] - y
            step = min(1.0, 0.9 * speed / rate / max(math.hypot(dx, dy), 1e-12))
            robots[a.id] = (x + dx * step, y + dy * step)
            rx, ry = robots[a.id]
            reports.append(pb.AgentReport(agent_id=a.id, position=pb.Point(x=rx + random.gauss(0, 0.03),
                                                                             y=ry + random.gauss(0, 0.03))))
        outbox.put(pb.DriveRequest(reports=reports))
        if frames >= args.frames:
            break
    outbox.put(None)
    stream.cancel()
    sessions.DeleteSession(pb.DeleteRequest(id=session.id), timeout=10, metadata=md)
    print(json.dumps({"frames": frames, "worstStepOverLimit": worst, "refusedReports": refused}))
    return 0 if frames == args.frames and worst <= 1.0 and refused == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
