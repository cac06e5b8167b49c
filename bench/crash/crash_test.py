#!/usr/bin/env python3
"""Crash test of swinglab serve: concurrent uploads, SIGKILL mid-way, restart.

Each round uploads its own distinct logs concurrently, kills the server with
SIGKILL once about half of them are answered, restarts it on the same database
and checks that every upload acknowledged so far (201) is present with the
uploaded bytes and their SHA-256. After the last round every job must reach a
final state. Bounded: every request has a timeout and every wait a deadline.
Standard library only. Run through bench/crash/run.sh.
"""

import argparse
import concurrent.futures
import hashlib
import http.client
import json
import os
import signal
import subprocess
import sys
import threading
import time

REQUEST_TIMEOUT_S = 30
# A job left running by a killed server is reclaimed when its 60 s lease ends;
# the analyses themselves take milliseconds.
JOBS_DEADLINE_S = 300
START_DEADLINE_S = 30


class Server:
    def __init__(self, exe, db, log):
        self.exe, self.db, self.log = exe, db, log
        self.proc = None
        self.port = 0

    def start(self):
        err = open(self.log, "ab")
        self.proc = subprocess.Popen([self.exe, "serve", "--port", "0", "--db", self.db],
                                     stdout=subprocess.PIPE, stderr=err)
        err.close()
        deadline = time.monotonic() + START_DEADLINE_S
        prefix = b"listening on http://127.0.0.1:"
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError("server exited before listening; see " + self.log)
            if line.startswith(prefix):
                self.port = int(line[len(prefix):].strip())
                return
        raise RuntimeError("server did not report its port")

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self.proc.stdout.close()

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.kill()
                return
            self.proc.stdout.close()

    def request(self, method, path, body=None, content_type=None):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=REQUEST_TIMEOUT_S)
        try:
            headers = {"Content-Type": content_type} if content_type else {}
            conn.request(method, path, body=body, headers=headers)
            response = conn.getresponse()
            return response.status, response.read()
        finally:
            conn.close()

    def get_json(self, path):
        status, body = self.request("GET", path)
        if status != 200:
            raise RuntimeError(f"GET {path}: {status} {body[:200]!r}")
        return json.loads(body)


def upload_round(server, files, kill_after):
    """Uploads files concurrently; SIGKILLs the server after kill_after answers.

    Returns {file: (log id, sha256)} for the acknowledged uploads."""
    acknowledged = {}
    answered = 0
    lock = threading.Lock()
    kill_now = threading.Event()

    def upload(path):
        nonlocal answered
        with open(path, "rb") as f:
            data = f.read()
        try:
            status, body = server.request("POST", "/api/v1/logs?file_name=" + os.path.basename(path), data,
                                          "text/csv")
        except (OSError, http.client.HTTPException):
            return  # cut by the kill: not acknowledged
        with lock:
            if status == 201:
                acknowledged[path] = (json.loads(body)["log"]["id"], hashlib.sha256(data).hexdigest())
            answered += 1
            if answered >= kill_after:
                kill_now.set()

    with concurrent.futures.ThreadPoolExecutor(max_workers=len(files)) as pool:
        futures = [pool.submit(upload, path) for path in files]
        kill_now.wait(timeout=REQUEST_TIMEOUT_S * 2)
        server.kill()
        concurrent.futures.wait(futures, timeout=REQUEST_TIMEOUT_S * 2)
    with lock:
        return dict(acknowledged), answered


def check_present(server, acknowledged):
    """Number of acknowledged uploads stored with the same bytes and hash."""
    present = 0
    for path, (log_id, digest) in acknowledged.items():
        with open(path, "rb") as f:
            data = f.read()
        status, raw = server.request("GET", f"/api/v1/logs/{log_id}/raw")
        if status != 200 or raw != data:
            print(f"  lost: {os.path.basename(path)} as log {log_id}: raw answered {status}", file=sys.stderr)
            continue
        log = server.get_json(f"/api/v1/logs/{log_id}")["log"]
        if log["content_hash"] != digest:
            print(f"  changed: log {log_id} hash {log['content_hash']} != {digest}", file=sys.stderr)
            continue
        present += 1
    return present


def unfinished_jobs(server):
    return sum(server.get_json(f"/api/v1/jobs?state={state}&limit=1")["total"] for state in ("queued", "running"))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--exe", required=True)
    parser.add_argument("--work", required=True)
    parser.add_argument("--logs", required=True, help="folder of distinct CSV logs")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--per-round", type=int, default=150)
    args = parser.parse_args()

    files = sorted(os.path.join(args.logs, name) for name in os.listdir(args.logs))
    needed = args.rounds * args.per_round
    if len(files) < needed:
        sys.exit(f"need {needed} logs, found {len(files)}")
    server = Server(args.exe, os.path.join(args.work, "crash.db"), os.path.join(args.work, "server.log"))
    acknowledged = {}
    lost = 0
    started = time.monotonic()
    server.start()
    try:
        for round_index in range(args.rounds):
            batch = files[round_index * args.per_round:(round_index + 1) * args.per_round]
            acked, answered = upload_round(server, batch, kill_after=args.per_round // 2)
            acknowledged.update(acked)
            server.start()
            present = check_present(server, acknowledged)
            lost = len(acknowledged) - present
            total = server.get_json("/api/v1/logs?limit=1")["total"]
            print(f"round {round_index + 1}: {answered} of {len(batch)} answered before the kill, "
                  f"{len(acked)} acknowledged; {present} of {len(acknowledged)} acknowledged so far present, "
                  f"{total} logs stored")
        deadline = time.monotonic() + JOBS_DEADLINE_S
        stuck = unfinished_jobs(server)
        while stuck > 0 and time.monotonic() < deadline:
            time.sleep(1)
            stuck = unfinished_jobs(server)
        no_result = 0
        for log_id, _ in acknowledged.values():
            job = server.get_json(f"/api/v1/logs/{log_id}")["latest_job"]
            if job is None or job["state"] not in ("succeeded", "failed"):
                no_result += 1
        failed = server.get_json("/api/v1/jobs?state=failed&limit=1")["total"]
    finally:
        server.stop()
    elapsed = time.monotonic() - started
    present = len(acknowledged) - lost
    print(f"crash test: {present} of {len(acknowledged)} acknowledged uploads present, {stuck} jobs stuck "
          f"({no_result} acknowledged logs without a finished job, {failed} jobs failed, {elapsed:.0f} s)")
    return 1 if lost or stuck or no_result or not acknowledged else 0


if __name__ == "__main__":
    sys.exit(main())
