"""Image comparison against a folder of references, failure artefacts and the HTML report.

A folder of references (:class:`References`) holds, per case, a geometry fingerprint per frame
(``CASE.geometry.json``), the frames' positions (``CASE.vertices.npz``, to say which vertices
moved) and one PNG per frame and backend (``BACKEND/CASE/FRAME.png``). Images are compared
exactly (hash of the RGBA bytes) against references made on the same backend (where the
geometry is the reference's to the fingerprint's rounding: ``cases.check_frames``); otherwise with
a tolerant metric (:class:`Tolerance`): a pixel fails when its worst channel differs by more
than ``levels`` and it has no match within ``shift`` pixels in the other image; a frame warns
above ``warn`` and fails above ``fail`` (fractions of its pixels).
"""
from __future__ import annotations

import hashlib
import html
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: This repository's own references (a checkout; an installed package has none).
ROOT = Path(__file__).resolve().parents[1]
UPDATE_COMMAND = "python -m pytest tests/test_harness_images.py --update-references"


@dataclass(frozen=True)
class Tolerance:
    """How far a frame may differ from a reference made on another backend.

    Attributes
    ----------
    levels : int
        A pixel differs when a channel differs by more than this (0..255). Default 2.
    shift : int
        ... and no pixel within this many pixels in the other image matches it. Default 1.
    warn, fail : float
        Fractions of a frame's pixels: above ``warn`` it warns, above ``fail`` it fails.
        Defaults 0.0002 and 0.001.
    exact : bool
        Against a reference made by the same renderer and version, compare the bytes (the
        default: there, any difference is a change). False applies the tolerances there too;
        a test's ``sketch_images`` marker that gives any tolerance turns it off.
    geometry : float
        How far (a fraction of the input's bounding-box diagonal) a vertex may lie from its
        reference position. Default 1e-6.
    """

    levels: int = 2
    shift: int = 1
    warn: float = 0.0002
    fail: float = 0.001
    exact: bool = True
    geometry: float = 1e-6

    def __post_init__(self):
        if not (isinstance(self.levels, int) and 0 <= self.levels <= 255):
            raise ValueError(f"levels: an integer from 0 to 255, got {self.levels!r}")
        if not (isinstance(self.shift, int) and 0 <= self.shift <= 8):
            raise ValueError(f"shift: an integer from 0 to 8 pixels, got {self.shift!r}")
        if not 0 <= self.warn <= self.fail <= 1:
            raise ValueError(f"warn, fail: fractions with 0 <= warn <= fail <= 1, got "
                             f"{self.warn!r}, {self.fail!r}")
        g = self.geometry
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not 0 <= g <= 0.1:
            raise ValueError(f"geometry: a fraction of the diagonal from 0 to 0.1, got {g!r}")
        object.__setattr__(self, "geometry", float(g))      # 0 as well as 0.0


@dataclass(frozen=True)
class References:
    """A folder of references: ``ROOT/CASE.geometry.json``, ``ROOT/CASE.vertices.npz``,
    ``ROOT/BACKEND/CASE/FRAME.png``."""

    root: Path

    def image(self, backend, case, frame) -> Path:
        return Path(self.root) / backend / case / f"{frame}.png"

    def geometry(self, case) -> Path:
        return Path(self.root) / f"{case}.geometry.json"

    def vertices(self, case) -> Path:
        return Path(self.root) / f"{case}.vertices.npz"

    def other_backends(self, case, frame, backend="") -> list:
        """The frame's references of other backends: the same renderer's other versions
        first (``llvmpipe-mesa-22.3.6`` before ``nvidia-...`` for ``llvmpipe-mesa-23.1.0``),
        then the rest, each group sorted."""
        family = backend.split("-")[0]
        found = [p for p in sorted(Path(self.root).glob(f"*/{case}/{frame}.png"))
                 if p.parent.parent.name != backend]
        return sorted(found, key=lambda p: p.parent.parent.name.split("-")[0] != family)

    def cases(self) -> set:
        """Every case that has a reference of any kind."""
        r = Path(self.root)
        names = {p.name.split(".")[0] for p in r.glob("*.geometry.json")}
        names |= {p.name.split(".")[0] for p in r.glob("*.vertices.npz")}
        return names | {d.name for d in r.glob("*/*") if d.is_dir()}

    def shown(self, p: Path) -> str:
        """``p`` as the report shows it: relative to the folder's parent when inside it."""
        try:
            return str(Path(p).relative_to(Path(self.root).parent))
        except ValueError:
            return str(p)


#: The tolerances a check uses unless told otherwise.
DEFAULT_TOLERANCE = Tolerance()

#: This repository's references.
REPO_REFERENCES = References(ROOT / "reference_images")


def rgba_hash(img) -> str:
    return hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest()


def failing_pixels(A, B, levels=2, shift=1):
    """(h, w) bool: pixels that differ by more than ``levels`` in some channel and have no
    pixel within ``shift`` px in the other image that matches them."""
    A = A.astype(np.int16)
    B = B.astype(np.int16)
    if A.shape != B.shape:
        return np.ones(A.shape[:2] if A.ndim == 3 else (1, 1), bool)
    bad = np.abs(A - B).max(axis=2) > levels

    def matched(X, Y):
        ok = np.zeros(X.shape[:2], bool)
        P = np.pad(Y, ((shift, shift), (shift, shift), (0, 0)), mode="edge")
        h, w = X.shape[:2]
        for dy in range(2 * shift + 1):
            for dx in range(2 * shift + 1):
                ok |= np.abs(X - P[dy:dy + h, dx:dx + w]).max(axis=2) <= levels
        return ok
    if not bad.any():
        return bad
    return bad & (~matched(A, B) | ~matched(B, A))


def diff_image(A, B, mask):
    d = np.abs(A.astype(np.int16) - B.astype(np.int16))[..., :3].max(axis=2)
    amp = np.clip(d * 8, 0, 255).astype(np.uint8)
    out = np.stack([amp, amp, amp, np.full_like(amp, 255)], axis=2)
    out[mask] = (255, 0, 255, 255)
    return out


def load_png(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGBA"))


def save_png(img, path, optimize=False):
    """Write a PNG atomically (``sketchdeform.files.atomic_write``), so a reference being
    updated is never seen half written and gets the umask's permissions."""
    from PIL import Image

    from sketchdeform.files import atomic_write
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    image = Image.fromarray(np.asarray(img))
    atomic_write(path, lambda tmp: image.save(tmp, format="PNG", optimize=optimize))


def write_atomic(path: Path, data: bytes):
    """Write ``data`` to ``path`` atomically (``sketchdeform.files.write_bytes``)."""
    from sketchdeform.files import write_bytes
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, data)


def compare_frame(img, backend, case, frame, refs: References = REPO_REFERENCES,
                  tol: Tolerance = DEFAULT_TOLERANCE):
    """Compare one image with its reference.

    Returns
    -------
    result : dict
        status ('pass', 'warn', 'fail', 'missing'); how ('exact', 'tolerant'); ``fraction``,
        the pixels that count against the comparison (exact: every pixel that differs at
        all; tolerant: those beyond the tolerance); ``differ`` and ``pixels``, how many
        pixels differ at all and of how many; ``beyond``, the fraction beyond the tolerance;
        the reference's path as shown, and the images.
    """
    ref = refs.image(backend, case, frame)
    how = "exact" if tol.exact else "tolerant"
    if not ref.is_file():
        others = refs.other_backends(case, frame, backend)
        if not others:
            return {"status": "missing", "frame": frame, "actual": img}
        ref, how = others[0], "tolerant"
    try:
        expected = load_png(ref)
    except (OSError, ValueError):                 # PIL: not a PNG (a damaged reference)
        return {"status": "fail", "frame": frame, "how": how, "reference": refs.shown(ref),
                "actual": img, "damaged": True}
    res = {"frame": frame, "how": how, "reference": refs.shown(ref),
           "actual": img, "expected": expected}
    pixels = int(img.shape[0] * img.shape[1]) if img.ndim >= 2 else int(img.size)
    if expected.shape == img.shape and rgba_hash(expected) == rgba_hash(img):
        res.update(status="pass", fraction=0.0, differ=0, pixels=pixels, beyond=0.0)
        return res
    mask = failing_pixels(img, expected, tol.levels, tol.shift)
    if expected.shape == img.shape:
        differ = int(np.any(np.asarray(img) != np.asarray(expected), axis=-1).sum())
    else:
        differ = pixels
    beyond = float(mask.mean())
    res.update(mask=mask, differ=differ, pixels=pixels, beyond=beyond)
    if how == "exact":
        res.update(status="fail", fraction=differ / max(pixels, 1))
    else:
        res.update(fraction=beyond, status="fail" if beyond > tol.fail else
                   "warn" if beyond > tol.warn else "pass")
    return res


def describe(res) -> str:
    """How a compared frame differs, in words: '508 of 76800 pixels differ (0.6615 %), 0
    beyond the tolerance (exact comparison)'."""
    n, d = res.get("pixels") or 0, res.get("differ") or 0
    beyond = round((res.get("beyond") or 0.0) * n)
    return (f"{d} of {n} pixels differ ({100 * d / max(n, 1):.4f} %), {beyond} beyond the "
            f"tolerance ({res.get('how')} comparison)")


def write_artifacts(res, out_dir, case, backend, renderer, update=UPDATE_COMMAND):
    """expected.png, actual.png, diff.png and meta.json for one failing frame."""
    d = Path(out_dir) / case / res["frame"]
    d.mkdir(parents=True, exist_ok=True)
    save_png(res["actual"], d / "actual.png")
    meta = {k: v for k, v in res.items() if k not in ("actual", "expected", "mask")}
    meta.update(case=case, backend=backend, renderer=renderer, update=update)
    if "expected" in res:
        save_png(res["expected"], d / "expected.png")
        if res["expected"].shape == res["actual"].shape:
            save_png(diff_image(res["actual"], res["expected"], res["mask"]), d / "diff.png")
    (d / "meta.json").write_text(json.dumps(meta, indent=1))
    return d


def _thumb(img, width=320):
    """A small copy of ``img`` for the report (full images are linked)."""
    from PIL import Image
    im = Image.fromarray(np.asarray(img))
    h = max(1, round(im.height * width / im.width))
    return np.asarray(im.resize((width, h), Image.Resampling.BILINEAR))


_ORDER = {"fail": 0, "missing": 0, "warn": 1, "pass": 2}

#: The file that marks a report folder as this harness's (a new run clears only such folders).
REPORT_MARKER = ".sketchdeform-report"


def record_case(out_dir, case, results, geometry=(), quality=None):
    """Write one case's part of the report: its images (full and thumbnails) under
    ``OUT/images/CASE/`` and ``OUT/cases/CASE.json``. Parallel workers each write their own
    cases; :func:`write_report` joins them."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / REPORT_MARKER).touch()
    p = out / "images" / case
    frames = []
    for r in sorted(results, key=lambda r: (_ORDER[r["status"]], -(r.get("fraction") or 0.0))):
        rec = {k: r.get(k) for k in ("frame", "status", "how", "fraction", "reference",
                                     "differ", "pixels", "beyond")}
        for label in ("expected", "actual", "diff"):
            img = r.get(label)
            if label == "diff" and "mask" in r and r.get("expected") is not None and \
                    r["expected"].shape == r["actual"].shape:
                img = diff_image(r["actual"], r["expected"], r["mask"])
            if img is None:
                continue
            full = p / f"{r['frame']}.{label}.png"
            thumb = p / f"{r['frame']}.{label}.thumb.png"
            save_png(img, full)
            save_png(_thumb(img), thumb)
            rec[label] = [str(full.relative_to(out)), str(thumb.relative_to(out))]
        frames.append(rec)
    st = {r["status"] for r in results}
    status = "fail" if geometry or st & {"fail", "missing"} else "warn" if "warn" in st else "pass"
    data = {"status": status, "geometry": list(geometry), "frames": frames}
    if quality is not None:
        data["quality"] = quality
    write_atomic(out / "cases" / f"{case}.json", (json.dumps(data, indent=1) + "\n").encode())


def _inline(out: Path, rel: str) -> str:
    """The PNG at ``out/rel`` as a data URI: the page carries its images."""
    import base64
    return "data:image/png;base64," + base64.b64encode((out / rel).read_bytes()).decode()


def write_report(out_dir, renderer, update=UPDATE_COMMAND) -> Path:
    """``report.html`` and ``report.json`` from every case :func:`record_case` wrote.

    The page counts pass / warn / fail, lists failing cases first (largest differences
    first), labels expected / actual / diff, says how many pixels differ and how many lie
    beyond the tolerance, and has a switch to show failures only; the JSON holds the same
    per frame. The page is one self-contained file (its images inline: a CI job keeps it as
    one artifact): a passing frame shows its image once, a frame that differs its expected,
    actual and diff thumbnails, each opening to the full image.
    """
    out = Path(out_dir)
    cases = {p.stem: json.loads(p.read_text()) for p in sorted((out / "cases").glob("*.json"))}
    colors = {"pass": "#2a2", "warn": "#d90", "fail": "#d22", "missing": "#d22"}
    counts = {"pass": 0, "warn": 0, "fail": 0}

    def worst(c):
        return max([f.get("fraction") or 0.0 for f in cases[c]["frames"]] + [0.0])
    order = sorted(cases, key=lambda c: (_ORDER[cases[c]["status"]], -worst(c), c))
    body = []
    for case in order:
        d = cases[case]
        st = d["status"]
        counts[st] += 1
        body.append(f"<div class='case {st}'><h2 style='color:{colors[st]}'>"
                    f"{html.escape(case)}: {st}</h2>")
        for g in d["geometry"]:
            body.append(f"<p style='color:{colors['fail']}'>geometry: {html.escape(g)}</p>")
        q = d.get("quality")
        if q:
            body.append("<p>" + html.escape(", ".join(f"{k}: {v}" for k, v in q.items()))
                        + "</p>")
        body.append("<table><tr><th>frame</th><th>expected</th><th>actual</th><th>diff</th></tr>")
        strip = []
        for f in d["frames"]:
            cells = []
            same = f["status"] == "pass" and not f.get("differ")
            for label in ("expected", "actual", "diff"):
                if label not in f or (same and label != "actual"):
                    cells.append("<td></td>")
                    continue
                full, thumb = f[label]
                if same:
                    cells.append(f"<td><img src='{_inline(out, thumb)}'></td>")
                else:
                    cells.append(f"<td><details><summary><img src='{_inline(out, thumb)}'>"
                                 f"</summary><img src='{_inline(out, full)}'></details></td>")
            if f["frame"].startswith("morph") and "actual" in f:
                strip.append(f"<img src='{_inline(out, f['actual'][1])}' width=160>")
            frac = f.get("fraction")
            if f.get("pixels"):
                fs = "<br>" + html.escape(describe(f))
            else:
                fs = "" if frac is None else f"<br>{100 * frac:.4f} % of pixels"
            body.append(f"<tr class='{f['status']}'><td style='color:{colors[f['status']]}'>"
                        f"<b>{f['status']}</b><br>{html.escape(f['frame'])}<br>"
                        f"{f.get('how') or ''}{fs}</td>" + "".join(cells) + "</tr>")
        body.append("</table>")
        if strip:
            body.append("<p>morph:</p><div>" + "".join(strip) + "</div>")
        body.append("</div>")
    head = (f"<h1>sketchdeform image harness</h1><p>GL_RENDERER: {html.escape(renderer)}</p>"
            f"<p><b>{counts['fail']} fail, {counts['warn']} warn, {counts['pass']} pass</b> "
            f"(cases)</p><p>Update references: <code>{html.escape(update)}</code></p>"
            "<label><input type='checkbox' onchange=\"document.querySelectorAll('.case.pass')"
            ".forEach(e => e.style.display = this.checked ? 'none' : '')\"> failures and "
            "warnings only</label>")
    path = out / "report.html"
    path.write_text("<html><body style='font-family:sans-serif'>" + head + "\n".join(body)
                    + "</body></html>")
    summary = {"renderer": renderer, "update": update, "counts": counts, "cases": cases}
    (out / "report.json").write_text(json.dumps(summary, indent=1) + "\n")
    return path


def out_dir():
    return Path(os.environ.get("SKETCHDEFORM_HARNESS_OUT", ROOT / "harness_out"))
