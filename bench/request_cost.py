#!/usr/bin/env python3
"""The rest of issue 27's reproducers against the covplan-server binary (request_cost.sh runs the
report and keyless-upload ones): each row is the reproducer, the answer, the seconds it took and
the server's RSS before and after (MiB; the peak where a row says so), as README's Security
section tabulates them. Starts its own servers on free ports in a temporary directory.

    python3 bench/request_cost.py [build=build]
"""
import hashlib
import json
import math
import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
SERVER = os.path.join(os.getcwd(), BUILD, "server", "covplan-server")
ROOT = os.getcwd()
WORK = tempfile.mkdtemp(prefix="covplan-cost-")
PROCS = []


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def rss(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) // 1024
    return -1


def cpu(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start(name, *flags, nofile=None, wait=True):
    """A server; returns (process, http port, log path)."""
    port = free_port()
    log = os.path.join(WORK, name + ".log")
    def limits():
        if nofile:
            resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))
    proc = subprocess.Popen([SERVER, "--grpc-port", "0", "--http-port", str(port), "--data-dir",
                             os.path.join(WORK, name), "--default-vertices", "3000", "--log-level", "warn", *flags],
                            stdout=open(log, "w"), stderr=subprocess.STDOUT, preexec_fn=limits)
    PROCS.append(proc)
    if wait:
        for _ in range(300):
            if request(port, "GET", "/healthz", timeout=1)[0] == 200:
                break
            time.sleep(0.1)
    return proc, port, log


def request(port, method, path, body=None, headers=None, timeout=600):
    """(status, body); status -1 when nothing came back."""
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
    for k, v in (headers or {}).items():
        head += f"{k}: {v}\r\n"
    data = body.encode() if isinstance(body, str) else (body or b"")
    if body is not None:
        head += f"Content-Length: {len(data)}\r\n"
        if not headers or "Content-Type" not in headers:
            head += "Content-Type: application/json\r\n"
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        s.sendall(head.encode() + b"\r\n" + data)
        out = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
        s.close()
    except OSError:
        return -1, ""
    if not out.startswith(b"HTTP/1.1 "):
        return -1, ""
    status = int(out[9:12])
    return status, out.split(b"\r\n\r\n", 1)[-1].decode(errors="replace")


def message(body):
    try:
        return json.loads(body)["error"]["message"]
    except (ValueError, KeyError, TypeError):
        return body[:100]


def row(what, answer, seconds, before, after):
    answer = str(answer).replace("|", "\\|").replace("\n", " ")
    print(f"| {what} | {answer} | {seconds} | {before} | {after} |", flush=True)


def yard(port, headers=None):
    with open(os.path.join(ROOT, "examples", "yard.geojson")) as f:
        return json.loads(request(port, "POST", "/v1/regions", f.read(), headers)[1])["id"]


def long_plan(region):
    return json.dumps({"regionId": region, "agents": 16, "strategy": "sectorial",
                       "parameters": {"search": "literal", "kStar": 3600}})


def raster_rows():
    proc, port, _ = start("raster")
    region = yard(port)
    def raster(n):
        values = [1 + 50 * math.exp(-((i % n - n * 0.3) ** 2 + (i // n - n * 0.6) ** 2) / (0.01 * n * n)) +
                  (i * 7919 % 13) / 13.0 for i in range(n * n)]
        return json.dumps({"raster": {"bounds": [0, 0, 120, 60], "width": n, "height": n, "values": values}})
    before, t = rss(proc.pid), time.time()
    status, body = request(port, "POST", "/v1/densities", raster(700))
    row("a 700 x 700 raster density uploaded", f"{status} `{message(body)[:90]}...`", f"{time.time() - t:.2f}", before,
        rss(proc.pid))
    density = json.loads(request(port, "POST", "/v1/densities", raster(512))[1])["id"]
    peak, done = [rss(proc.pid)], [False]
    def watch():
        while not done[0]:
            peak[0] = max(peak[0], rss(proc.pid))
            time.sleep(0.05)
    threading.Thread(target=watch, daemon=True).start()
    before, t, codes = rss(proc.pid), time.time(), []
    def plan():
        codes.append(request(port, "POST", "/v1/plans", json.dumps({"regionId": region, "agents": 4,
                                                                     "densityId": density}))[0])
    threads = [threading.Thread(target=plan) for _ in range(4)]
    [x.start() for x in threads]
    [x.join() for x in threads]
    done[0] = True
    row("4 concurrent plans with a 512 x 512 raster (the largest taken)", f"{sorted(codes)}, one model built and shared",
        f"{time.time() - t:.1f}", before, f"{rss(proc.pid)} (peak {peak[0]})")
    proc.kill()


def cancel_rows():
    proc, port, _ = start("cancel")
    region = yard(port)
    request(port, "GET", f"/v1/regions/{region}/map")
    socks = []
    for _ in range(4):
        s = socket.create_connection(("127.0.0.1", port))
        body = long_plan(region).encode()
        s.sendall(f"POST /v1/plans HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
        socks.append(s)
    time.sleep(1)
    t = time.time()
    status, _ = request(port, "GET", f"/v1/regions/{region}")
    row("a read (`GET /v1/regions/{id}`) while 4 literal-search plans (`kStar` 3600) hold the workers",
        f"{status}", f"{time.time() - t:.2f}", rss(proc.pid), rss(proc.pid))
    before = rss(proc.pid)
    for s in socks:
        s.close()
    t = time.time()
    status, _ = request(port, "GET", f"/v1/regions/{region}/map")  # runs on the workers
    freed = time.time() - t
    c0 = cpu(proc.pid)
    time.sleep(2)
    cores = (cpu(proc.pid) - c0) / 2
    row("the 4 plans' clients disconnect after 1 s: a map read, which needs a worker", f"{status}; then "
        f"{cores:.2f} cores busy", f"{freed:.2f}", before, rss(proc.pid))
    t = time.time()
    status, body = request(port, "POST", "/v1/plans", long_plan(region), {"X-Request-Timeout": "2",
                                                                          "Content-Type": "application/json"})
    row("the same plan with `X-Request-Timeout: 2`", f"{status} `{message(body)[:70]}`", f"{time.time() - t:.2f}",
        rss(proc.pid), rss(proc.pid))
    result = {}
    def plan():
        result["answer"] = request(port, "POST", "/v1/plans", long_plan(region))
    th = threading.Thread(target=plan)
    th.start()
    time.sleep(1)
    t = time.time()
    proc.send_signal(signal.SIGTERM)
    th.join()
    answered = time.time() - t
    proc.wait(60)
    status, body = result["answer"]
    row("SIGTERM while a plan runs", f"{status} `{message(body)[:60]}`; exit {proc.returncode} after "
        f"{time.time() - t:.2f} s", f"{answered:.2f}", "", "")


def descriptor_rows():
    proc, port, log = start("fds", nofile=1024)
    with open(log) as f:
        said = [line for line in f if "--max-http-connections" in line]
    before, t = rss(proc.pid), time.time()
    idle = []
    for _ in range(1100):
        try:
            idle.append(socket.create_connection(("127.0.0.1", port), timeout=5))
        except OSError:
            break
    c0 = cpu(proc.pid)
    time.sleep(2)
    cores = (cpu(proc.pid) - c0) / 2
    health = []
    for _ in range(10):
        t1 = time.time()
        health.append((request(port, "GET", "/healthz", timeout=15)[0], time.time() - t1))
        time.sleep(0.2)
    ok = sum(1 for s, _ in health if s == 200)
    row(f"`ulimit -n 1024`, {len(idle)} idle connections", f"log: `{said[0].split('warning ')[-1][:110].strip()}...`; "
        f"{cores:.2f} cores busy; `/healthz` 200 for {ok} of 10 (slowest {max(d for _, d in health):.2f} s)",
        f"{time.time() - t:.2f}", before, rss(proc.pid))
    for s in idle:
        s.close()
    proc.kill()


def quota_rows():
    keys = os.path.join(WORK, "keys")
    with open(keys, "w") as f:
        for tenant, role, key in (("acme", "reader", "acme-r"), ("acme", "operator", "acme-o"),
                                  ("globex", "operator", "globex-o")):
            f.write(f"{tenant} {role} sha256:{hashlib.sha256(key.encode()).hexdigest()} 100000\n")
    proc, port, _ = start("quota", "--api-keys", keys)
    def auth(key):
        return {"Authorization": f"Bearer {key}", "Content-Type": "application/json"}
    def session(key, region):
        return json.loads(request(port, "POST", "/v1/sessions", json.dumps(
            {"regionId": region, "agents": [{"id": "a"}], "targetVertices": 3000}), auth(key))[1])["id"]
    acme = session("acme-o", yard(port, auth("acme-o")))
    globex_region = yard(port, auth("globex-o"))
    before, t, streams, refused = rss(proc.pid), time.time(), [], None
    for i in range(1025):
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(f"GET /v1/sessions/{acme}/events HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer acme-r\r\n\r\n"
                  .encode())
        head = s.recv(4096)
        if not head.startswith(b"HTTP/1.1 200"):
            refused = head.split(b"\r\n", 1)[0].decode() + " " + message(head.split(b"\r\n\r\n", 1)[-1].decode())
            s.close()
            break
        streams.append(s)
    status, body = request(port, "POST", "/v1/sessions", json.dumps(
        {"regionId": globex_region, "agents": [{"id": "a"}], "targetVertices": 3000}), auth("globex-o"))
    row("tenant acme's reader opens 1025 event streams on its session; then globex creates a session",
        f"{len(streams)} open, then `{refused[:80]}`; globex: {status}", f"{time.time() - t:.2f}", before, rss(proc.pid))
    for s in streams:
        s.close()
    proc.kill()


def browser_rows():
    proc, port, _ = start("browser")
    region = yard(port)
    body = json.dumps({"regionId": region, "agents": [{"id": "a"}]})
    for what, headers in (("a `text/plain` POST with `Origin: http://evil.example`",
                           {"Content-Type": "text/plain", "Origin": "http://evil.example"}),
                          ("a `text/plain` POST without `Origin`", {"Content-Type": "text/plain"})):
        t = time.time()
        status, reply = request(port, "POST", "/v1/sessions", body, headers)
        row(what + " (create a session)", f"{status} `{message(reply)[:70]}...`", f"{time.time() - t:.2f}", "", "")
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(f"DELETE /v1/regions/{region} HTTP/1.1\r\nHost: evil.example:{port}\r\nConnection: close\r\n\r\n".encode())
    reply = s.recv(4096).decode(errors="replace")
    row("`DELETE /v1/regions/{id}` with a foreign `Host` (DNS rebinding)",
        f"{reply[9:12]} `{message(reply.split(chr(13) + chr(10) + chr(13) + chr(10), 1)[-1])[:60]}...`", "", "", "")
    proc.kill()


def tls_rows():
    tls = os.path.join(ROOT, "tests", "data", "tls")
    for what, flags in (("another certificate's key", ["--tls-cert", f"{tls}/server.pem", "--tls-key", f"{tls}/other.key"]),
                        ("the files swapped", ["--tls-cert", f"{tls}/server.key", "--tls-key", f"{tls}/server.pem"]),
                        ("a key as the client CA", ["--tls-cert", f"{tls}/server.pem", "--tls-key", f"{tls}/server.key",
                                                    "--tls-client-ca", f"{tls}/client.key"]),
                        ("an expired certificate", ["--tls-cert", f"{tls}/expired.pem", "--tls-key", f"{tls}/other.key"])):
        t = time.time()
        run = subprocess.run([SERVER, "--grpc-port", "0", "--http-port", "0", "--data-dir", os.path.join(WORK, "tls"),
                              *flags], capture_output=True, text=True, timeout=60)
        said = run.stderr.strip().splitlines()[-1].replace(tls + "/", "")
        row(f"TLS: {what}", f"exit {run.returncode}: `{said[22:130]}...`", f"{time.time() - t:.2f}", "", "")
    keys = os.path.join(WORK, "keys")
    proc, port, log = start("plaintext", "--api-keys", keys, "--host", "0.0.0.0", wait=False)
    time.sleep(2)
    proc.kill()
    with open(log) as f:
        warned = [line for line in f if "plaintext" in line]
    row("`--api-keys` on `0.0.0.0` without TLS", f"starts, warning: `{warned[0].split('warning ')[-1][:100].strip()}...`"
        if warned else "no warning", "", "", "")


def main():
    try:
        quota_rows()  # writes the keys file tls_rows uses
        raster_rows()
        cancel_rows()
        descriptor_rows()
        browser_rows()
        tls_rows()
    finally:
        for p in PROCS:
            if p.poll() is None:
                p.kill()
        shutil.rmtree(WORK, ignore_errors=True)


if __name__ == "__main__":
    main()
