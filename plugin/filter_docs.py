"""The MeshLab filters' documentation, from the plugin's table (``filters.TABLE``, no plugin
loaded): the bound methods' docstrings and signatures, and ``docs/FILTERS.md``."""
from __future__ import annotations

import copy
import json

from .filters import FILTERS, TABLE

#: What the bound methods take for each kind of parameter (``filters.FILTERS``), and its unit.
PARAMETER_KINDS = {
    "stroke": ("(k, 2) array-like or JSON text", "pixels of the camera's image, x right, y down"),
    "stroke?": ("(k, 2) array-like or JSON text, optional", "pixels, as a stroke"),
    "strokes": ("list of (2, 2) array-like or JSON text", "pixels, two points per cut line"),
    "camera": ("Camera, dict (a stroke-session camera form), open3d PinholeCameraParameters or "
               "JSON text", "pixels (size, intrinsics), the mesh's units (eye, extrinsic)"),
    "camera?": ("Camera, dict, open3d PinholeCameraParameters or JSON text, optional",
                "pixels (size, intrinsics), the mesh's units (eye, extrinsic)"),
    "spline": ("(c, 2) array-like or JSON text, optional", "s in [0, 1] (fraction of the "
               "curve's length) to F(s), a factor"),
    "frames": ("list of float", "fractions of the bend, 0 the input, 1 the full bend"),
    "bool": ("bool", ""),
    "number": ("float (or its text)", "degrees"),
    "file": ("str or path", "a path"),
}


def filter_docs() -> list:
    """Every filter's MeshLab name, help and parameters (name, label, help, type, default,
    hidden; ``gui_only`` for the view, a MeshLab shot that pymeshlab cannot pass) as the
    compiled plugin declares them, what MeshLab's GUI shows: ``filters.TABLE`` (a copy; no
    plugin needed)."""
    return copy.deepcopy(TABLE)


def method_doc(name: str) -> str:
    """The bound method's docstring: the filter's help, then each parameter's kind, default,
    label, help and unit."""
    doc = next(f for f in TABLE if f["python_name"] == name)
    help_ = doc["help"].split("<br>")[0]
    lines = [f"{doc['name']} (MeshLab filter ``{name}``): {help_}", "", "Parameters",
             "----------"]
    params = {p["name"]: p for p in doc["parameters"]}
    for k, kind in FILTERS[name].items():
        what, unit = PARAMETER_KINDS[kind]
        p = params[k]
        lines += [f"{k} : {what}, default {p['default']!r}",
                  f"    {p['label']}: {p['help']}" + (f" Unit: {unit}." if unit else "")]
    return "\n".join(lines)


def reference_markdown() -> str:
    """``docs/FILTERS.md``: every filter and parameter, with its help, default and unit, from
    the plugin's table (``filters.TABLE``; a test keeps the file equal to this)."""
    def cell(t):
        return str(t).replace("|", "\\|").replace("\n", " ")
    out = ["# The MeshLab filters: reference", "",
           "Generated from the compiled plugin by `python docs/make_reference.py` (a test "
           "keeps this file equal to what the plugin declares). Every filter is a MeshLab "
           "filter: `ms.apply_filter(NAME, ...)` or the bound method `ms.NAME(...)`; in the "
           "MeshLab GUI, the label. Strokes, cameras, splines and frames travel as JSON text "
           "(MeshLab string parameters); the bound methods also take arrays, lists and dicts. "
           "Pixels are those of the camera's image, origin at its top-left corner, y down "
           "(`docs/STROKES.md`).", ""]
    for f in TABLE:
        name = f["python_name"]
        out += [f"## `{name}` ({f['name']})", "", f["help"].replace("<br>", "\n\n")
                .replace("<i>", "*").replace("</i>", "*"), "",
                "| parameter | label | type | default | unit | help |", "|---|---|---|---|---|---|"]
        for p in f["parameters"]:
            kind = FILTERS[name].get(p["name"])
            unit = PARAMETER_KINDS[kind][1] if kind else ""
            label = p["label"] + (" (hidden)" if p["hidden"] else "") + (
                " (MeshLab GUI only)" if p.get("gui_only") else "")
            out.append(f"| `{p['name']}` | {cell(label)} | {p['type']} | "
                       f"`{json.dumps(p['default'])}` | {cell(unit)} | {cell(p['help'])} |")
        out.append("")
    return "\n".join(out)


def method_signature(name: str):
    """``(self, reference='', target='', ...)``: the filter's parameters with the plugin's
    defaults, what ``help()`` and editors show instead of ``(*args, **kwargs)``."""
    import inspect
    doc = next(f for f in TABLE if f["python_name"] == name)
    defaults = {p["name"]: p.get("default", inspect.Parameter.empty) for p in doc["parameters"]}
    kind = inspect.Parameter.POSITIONAL_OR_KEYWORD
    return inspect.Signature([inspect.Parameter("self", kind)] + [
        inspect.Parameter(k, kind, default=defaults.get(k, inspect.Parameter.empty))
        for k in FILTERS[name]])
