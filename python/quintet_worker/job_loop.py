"""The job loop both renderer workers share.

One JSON job per line on stdin, one JSON reply per line on `protocol` (the process's real
stdout, which the worker keeps for replies while everything printed goes to stderr). A job may
carry `"fault": "crash"|"hang"`, injected by the Rust side's tests of crash handling only.
`render(job)` returns the reply's body, sent as `{"job": N, "ok": true, ...body}`; an exception
in it is reported as `{"job": N, "ok": false, "error": ...}`; the Rust side decides what to do.
"""

import json
import os
import sys
import time


def send(protocol, message):
    protocol.write(json.dumps(message) + "\n")
    protocol.flush()


def serve(protocol, hello, render):
    """Sends `hello`, then answers every job on stdin with the reply body `render(job)` gives."""
    send(protocol, hello)
    for line in sys.stdin:
        if not line.strip():
            continue
        job = json.loads(line)
        fault = job.get("fault")
        if fault == "crash":
            os._exit(3)
        if fault == "hang":
            time.sleep(1e6)
        try:
            reply = {"job": job["job"], "ok": True, **render(job)}
        except Exception as error:
            reply = {"job": job.get("job"), "ok": False, "error": f"{type(error).__name__}: {error}"}
        send(protocol, reply)
