"""The job loop both renderer workers share.

One JSON job per line on stdin, one JSON reply per line on `protocol`: a duplicate of the
process's original stdout that nothing but `send` writes to. `claim_protocol` makes it before
the renderer is imported and points file descriptor 1 at stderr, so whatever native code
prints (Mitsuba's logger, Dr.Jit, Cycles, OIDN write to the C-level stdout) lands on stderr,
where the Rust side reads it as the renderer's messages. After the start-up message and after
each reply the worker writes `JOB_END` and the job's number on stderr (0 for start-up), so that
the Rust side can tell which job each message belongs to.

A job may carry `"fault": "crash"|"hang"`, injected by the Rust side's tests of crash handling
only. `render(job)` returns the reply's body, sent as `{"job": N, "ok": true, ...body}`; an
exception in it is reported as `{"job": N, "ok": false, "error": ...}`; the Rust side decides
what to do. A reply also carries `cpu_seconds`: the CPU time of the whole process, every
thread of the renderer's pool included, over the job (what "core-seconds" count).
"""

import ctypes
import json
import os
import sys
import time

# Starts the line that closes a job's messages on stderr; the Rust side (src/render/worker.rs)
# knows it by the same spelling.
JOB_END = "\x1equintet-job-end"


def claim_protocol():
    """The reply channel, and fd 1 pointed at stderr; call before importing the renderer."""
    protocol = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return protocol


def _end_messages(job_number):
    """Flushes what native code and Python buffered, then marks the end of a job's messages."""
    sys.stderr.flush()
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    # On a line of its own, even after a native message without its newline.
    os.write(2, f"\n{JOB_END} {job_number}\n".encode())


def send(protocol, message):
    protocol.write(json.dumps(message) + "\n")
    protocol.flush()


def serve(protocol, hello, render):
    """Sends `hello`, then answers every job on stdin with the reply body `render(job)` gives."""
    send(protocol, hello)
    _end_messages(0)
    for line in sys.stdin:
        if not line.strip():
            continue
        job = json.loads(line)
        fault = job.get("fault")
        if fault == "crash":
            os._exit(3)
        if fault == "hang":
            time.sleep(1e6)
        cpu_start = time.process_time()
        try:
            reply = {"job": job["job"], "ok": True, **render(job), "cpu_seconds": time.process_time() - cpu_start}
        except Exception as error:
            reply = {"job": job.get("job"), "ok": False, "error": f"{type(error).__name__}: {error}"}
        _end_messages(job.get("job"))
        send(protocol, reply)
