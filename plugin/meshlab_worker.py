"""The MeshLab GUI's way to the filters, where no Python runs inside MeshLab: ``sketchdeform
meshlab-filter`` (one call) and ``sketchdeform meshlab-worker`` (one long-lived process per
MeshLab, a JSON line a call). Both read the mesh the plugin wrote (.sdmesh), run
:func:`sketchdeform.filters.run_filter` and write its result (.sdres)."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .errors import SketchDeformError
from .filters import run_filter


def run_external(name, params_path, mesh_path, result_path) -> int:
    """``sketchdeform meshlab-filter``: the plugin's external run (MeshLab's GUI). Reads the
    parameters (JSON) and the mesh (.sdmesh), writes the result (.sdres) atomically."""
    from .filters import read_sdmesh
    try:
        params = json.loads(Path(params_path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise SketchDeformError(f"{params_path}: cannot read the filter's parameters ({e})"
                                ) from None
    V, F = read_sdmesh(mesh_path)
    data = run_filter(name, params, V, F).to_bytes()
    out = Path(result_path)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    tmp.replace(out)
    return 0


#: The line protocol between the plugin and ``sketchdeform meshlab-worker`` (the plugin checks
#: it on the worker's first line): ``SKETCHDEFORM_WORKER_PROTOCOL`` of sketchdeform_abi.h.
WORKER_PROTOCOL = 1


def serve_worker(requests=None, replies=None) -> int:
    """``sketchdeform meshlab-worker``: the plugin's long-lived external run. The MeshLab GUI
    starts one per MeshLab process (when a sketch filter's dialog opens) and hands it every
    filter call, so Python and the package load once, not once a call.

    The worker writes one JSON line when it is ready (``{"sketchdeform": version, "protocol":
    1}``), then reads one request per line (``{"filter", "params", "mesh", "result"}``: the
    filter's python name and the paths :func:`run_external` takes) and answers each with one
    line: ``{"ok": true}`` once the result file is written, else ``{"error": message}`` (the
    message the filter shows). It ends when its input closes (MeshLab quit). Anything else the
    package or a library prints goes to standard error, never into the answers."""
    from . import sketch, topology  # noqa: F401  (loaded before any request)
    from ._version import __version__

    def handle(req: dict) -> dict:
        missing = [k for k in ("filter", "params", "mesh", "result") if k not in req]
        if missing:
            raise SketchDeformError(f"worker request: missing {', '.join(missing)}")
        run_external(req["filter"], req["params"], req["mesh"], req["result"])
        return {"ok": True}
    return serve_lines({"sketchdeform": __version__, "protocol": WORKER_PROTOCOL}, handle,
                       "worker request", requests, replies)


def serve_lines(hello: dict, handle, what: str, requests=None, replies=None) -> int:
    """A line protocol's loop (the MeshLab workers'): ``hello`` as the first line, then for
    each request line (a JSON object) the line ``handle(request)`` returns, until the input
    closes. A request that fails is answered ``{"error": message}`` and the loop goes on: a
    ``SketchDeformError`` with its message, bad JSON, a file that cannot be written, and a bug
    (its traceback on standard error). Anything the package or a library prints goes to
    standard error, never into the answers. ``what`` names the requests in messages."""
    if replies is None:
        replies = os.fdopen(os.dup(sys.stdout.fileno()), "w", encoding="utf-8")
        os.dup2(sys.stderr.fileno(), sys.stdout.fileno())   # prints cannot corrupt the answers
    if requests is None:
        requests = sys.stdin

    def answer(obj):
        replies.write(json.dumps(obj) + "\n")
        replies.flush()

    answer(hello)
    for line in requests:
        if not line.strip():
            continue
        try:
            req = json.loads(line)
            if not isinstance(req, dict):
                raise SketchDeformError(f"{what}: must be a JSON object")
            answer(handle(req))
        except SketchDeformError as e:
            answer({"error": str(e)})
        except ValueError as e:
            answer({"error": f"{what}: not JSON ({e})"})
        except OSError as e:
            where = e.filename or "a temporary file"
            answer({"error": f"sketchdeform: {e.strerror or e} ({where}); check free space "
                             "and TMPDIR"})
        except Exception as e:           # a bug: this request fails, the worker lives on
            import traceback
            traceback.print_exc()
            answer({"error": f"sketchdeform: internal error ({type(e).__name__}: {e}); "
                             "please report it with the traceback MeshLab's terminal shows"})
    return 0
