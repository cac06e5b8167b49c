#!/usr/bin/env python3
"""Upload a folder of rotation logs to swinglab, wait for the analyses and
print a table of the results. Python standard library only.

    examples/fleet_client.py --server http://127.0.0.1:8080 --device van-7 logs/

Exit status: 0 when every log was analysed, 1 when a file was refused (by the
parser on upload or by the analysis), 2 for a usage or connection error, 3 when
an analysis did not finish within --timeout.
"""

import argparse
import json
import mimetypes
import pathlib
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

# Content types the upload endpoint reads; anything else is sent as bytes and
# the server recognises the format itself.
CONTENT_TYPES = {
    ".csv": "text/csv",
    ".tsv": "text/tab-separated-values",
    ".txt": "text/plain",
    ".json": "application/json",
    ".nmea": "application/x-nmea",
}
# An analysis takes milliseconds; polling four times a second is prompt and cheap.
POLL_INTERVAL_S = 0.25
EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_TIMEOUT = 0, 1, 2, 3


class Client:
    def __init__(self, server, token):
        self.base = server.rstrip("/") + "/api/v1"
        self.token = token

    def call(self, method, path, body=None, content_type=None):
        """(status, parsed JSON body) for any HTTP status; raises OSError when unreachable."""
        request = urllib.request.Request(self.base + path, data=body, method=method)
        request.add_header("Accept", "application/json, application/problem+json")
        if content_type:
            request.add_header("Content-Type", content_type)
        if self.token:
            request.add_header("Authorization", "Bearer " + self.token)
        try:
            with urllib.request.urlopen(request, timeout=60) as response:
                return response.status, json.loads(response.read() or b"null")
        except urllib.error.HTTPError as error:
            text = error.read()
            try:
                return error.code, json.loads(text)
            except ValueError:
                return error.code, {"title": error.reason, "detail": text.decode("utf-8", "replace")}


def problem_text(problem):
    """The problem document's detail with the first located error, if any."""
    detail = problem.get("detail") or problem.get("title") or "refused"
    errors = problem.get("errors") or []
    if errors and errors[0].get("line"):
        where = f"line {errors[0]['line']}"
        if errors[0].get("column"):
            where += f", column {errors[0]['column']}"
        if where not in detail:
            detail = f"{where}: {detail}"
    return detail


def upload(client, path, metadata):
    query = urllib.parse.urlencode({"file_name": path.name, **{k: v for k, v in metadata.items() if v}})
    content_type = CONTENT_TYPES.get(path.suffix.lower()) or mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    return client.call("POST", "/logs?" + query, path.read_bytes(), content_type)


def wait_for_analysis(client, log_id, deadline):
    """(status, body) of GET /logs/{id}/analysis once it is 200 or a refusal, or None on timeout."""
    while time.monotonic() < deadline:
        status, body = client.call("GET", f"/logs/{log_id}/analysis")
        if status != 202:
            return status, body
        time.sleep(POLL_INTERVAL_S)
    return None


def figure(value, digits):
    return "" if value is None else f"{value:.{digits}f}"


def result_row(name, log_id, status, body):
    """One line of the table for an analysed or refused log."""
    if status == 200:
        e = body.get("ellipse", {})
        before = body.get("deviation", {}).get("before", {}).get("stats", {})
        after = body.get("deviation", {}).get("after", {}).get("stats", {})
        return [name, str(log_id), "analysed", f"{figure(e.get('cx'), 4)}, {figure(e.get('cy'), 4)}",
                figure(e.get("rx"), 4), figure(e.get("ry"), 4), figure(before.get("absolute_rms_deg"), 2),
                figure(after.get("absolute_rms_deg"), 2), str(len(body.get("warnings", []))), ""]
    return [name, str(log_id), "refused", "", "", "", "", "", "", problem_text(body)]


HEADER = ["file", "log", "outcome", "centre", "rx", "ry", "rms before", "rms after", "warnings", "reason"]


def print_table(rows, out):
    widths = [max(len(row[i]) for row in [HEADER, *rows]) for i in range(len(HEADER))]
    for row in [HEADER, *rows]:
        out.write("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip() + "\n")


def run(args, out):
    folder = pathlib.Path(args.folder)
    if not folder.is_dir():
        print(f"fleet_client: {folder} is not a folder", file=sys.stderr)
        return EXIT_USAGE
    files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
    if not files:
        print(f"fleet_client: {folder} holds no files", file=sys.stderr)
        return EXIT_USAGE
    client = Client(args.server, args.token)
    metadata = {"device_id": args.device, "session_id": args.session, "case_label": args.case_label}
    rows, pending, refused, timed_out = [], [], False, False
    for path in files:
        status, body = upload(client, path, metadata)
        if status in (200, 201):
            pending.append((path.name, body["log"]["id"]))
        else:
            rows.append([path.name, "", "refused on upload", "", "", "", "", "", "", problem_text(body)])
            refused = True
    deadline = time.monotonic() + args.timeout
    for name, log_id in pending:
        outcome = wait_for_analysis(client, log_id, deadline)
        if outcome is None:
            rows.append([name, str(log_id), "still queued", "", "", "", "", "", "", f"no result within {args.timeout:g} s"])
            timed_out = True
            continue
        rows.append(result_row(name, log_id, *outcome))
        refused = refused or outcome[0] != 200
    print_table(rows, out)
    if timed_out:
        return EXIT_TIMEOUT
    return EXIT_REFUSED if refused else EXIT_OK


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", help="folder of rotation logs (every file in it is uploaded)")
    parser.add_argument("--server", default="http://127.0.0.1:8080", help="swinglab base URL")
    parser.add_argument("--token", default="", help="bearer token, when the server needs one")
    parser.add_argument("--device", default="", help="device_id of every log")
    parser.add_argument("--session", default="", help="session_id of every log")
    parser.add_argument("--case-label", default="", help="case_label of every log")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds to wait for all analyses")
    args = parser.parse_args()
    try:
        return run(args, sys.stdout)
    except OSError as error:
        print(f"fleet_client: cannot reach {args.server}: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
