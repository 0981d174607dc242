"""Image comparison against reference_images/, failure artefacts and the HTML report.

Exact match (hash of the RGBA bytes) against references made on the same backend; otherwise a
tolerant metric: a pixel fails when its worst channel differs by more than 2 levels and it has
no match within 1 pixel in the other image; warn above 0.02 %, fail above 0.1 % of pixels.
"""
from __future__ import annotations

import hashlib
import html
import json
import os
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REFERENCES = ROOT / "reference_images"
LEVELS = 2
WARN, FAIL = 0.0002, 0.001
UPDATE_COMMAND = "python -m pytest tests/test_harness_images.py --update-references"


def rgba_hash(img) -> str:
    return hashlib.sha256(np.ascontiguousarray(img).tobytes()).hexdigest()


def failing_pixels(A, B, levels=LEVELS):
    """(h, w) bool: pixels that differ by more than ``levels`` in some channel and have no
    pixel within 1 px in the other image that matches them."""
    A = A.astype(np.int16)
    B = B.astype(np.int16)
    if A.shape != B.shape:
        return np.ones(A.shape[:2] if A.ndim == 3 else (1, 1), bool)
    bad = np.abs(A - B).max(axis=2) > levels

    def matched(X, Y):
        ok = np.zeros(X.shape[:2], bool)
        P = np.pad(Y, ((1, 1), (1, 1), (0, 0)), mode="edge")
        h, w = X.shape[:2]
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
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


def reference_path(backend, case, frame):
    return REFERENCES / backend / case / f"{frame}.png"


def geometry_path(case):
    return REFERENCES / f"{case}.geometry.json"


def load_png(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGBA"))


def save_png(img, path, optimize=False):
    """Write a PNG atomically (a uniquely named temporary file beside it, then a rename), so a
    reference being updated is never seen half written."""
    import os
    import tempfile

    from PIL import Image
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            Image.fromarray(np.asarray(img)).save(f, format="PNG", optimize=optimize)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def compare_frame(img, backend, case, frame):
    """Compare one image with its reference.

    Returns
    -------
    result : dict
        status ('pass', 'warn', 'fail', 'missing'), how ('exact', 'tolerant'), fraction of
        failing pixels, the reference's backend, and the images.
    """
    ref = reference_path(backend, case, frame)
    how = "exact"
    if not ref.is_file():
        others = sorted(p for p in REFERENCES.glob(f"*/{case}/{frame}.png"))
        if not others:
            return {"status": "missing", "frame": frame, "actual": img}
        ref, how = others[0], "tolerant"
    expected = load_png(ref)
    res = {"frame": frame, "how": how, "reference": str(ref.relative_to(ROOT)),
           "actual": img, "expected": expected}
    if how == "exact" and expected.shape == img.shape and rgba_hash(expected) == rgba_hash(img):
        res.update(status="pass", fraction=0.0)
        return res
    mask = failing_pixels(img, expected)
    frac = float(mask.mean())
    res.update(fraction=frac, mask=mask)
    if how == "exact":
        res["status"] = "fail"
    else:
        res["status"] = "fail" if frac > FAIL else "warn" if frac > WARN else "pass"
    return res


def write_artifacts(res, out_dir, case, backend, renderer):
    """expected.png, actual.png, diff.png and meta.json for one failing frame."""
    d = Path(out_dir) / case / res["frame"]
    d.mkdir(parents=True, exist_ok=True)
    save_png(res["actual"], d / "actual.png")
    meta = {k: v for k, v in res.items() if k not in ("actual", "expected", "mask")}
    meta.update(case=case, backend=backend, renderer=renderer, update=UPDATE_COMMAND)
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
    return np.asarray(im.resize((width, h), Image.BILINEAR))


def write_report(results, out_dir, renderer, geometry=None):
    """``report.html`` and ``report.json`` for the run.

    Parameters
    ----------
    results : dict case -> list of ``compare_frame`` results
    geometry : dict case -> list of str, optional
        Geometry problems per case: a case with any fails, whatever its pixels say.

    The page counts pass / warn / fail, lists failing cases first (largest differences
    first), labels expected / actual / diff, shows thumbnails linked to the full images, and
    has a switch to show failures only; the JSON holds the same per frame.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    geometry = geometry or {}
    colors = {"pass": "#2a2", "warn": "#d90", "fail": "#d22", "missing": "#d22"}
    summary = {"renderer": renderer, "update": UPDATE_COMMAND, "cases": {}}
    counts = {"pass": 0, "warn": 0, "fail": 0}

    def case_status(case):
        st = {r["status"] for r in results.get(case, [])}
        if geometry.get(case) or st & {"fail", "missing"}:
            return "fail"
        return "warn" if "warn" in st else "pass"

    def worst(case):
        return max([r.get("fraction") or 0.0 for r in results.get(case, [])] + [0.0])
    cases = sorted(set(results) | set(geometry),
                   key=lambda c: ({"fail": 0, "warn": 1, "pass": 2}[case_status(c)], -worst(c), c))
    body = []
    for case in cases:
        st = case_status(case)
        counts[st] += 1
        frames = sorted(results.get(case, []),
                        key=lambda r: ({"fail": 0, "missing": 0, "warn": 1, "pass": 2}[r["status"]],
                                       -(r.get("fraction") or 0.0)))
        summary["cases"][case] = {"status": st, "geometry": list(geometry.get(case, [])),
                                  "frames": [{k: r.get(k) for k in ("frame", "status", "how",
                                                                    "fraction", "reference")}
                                             for r in frames]}
        body.append(f"<div class='case {st}'><h2 style='color:{colors[st]}'>"
                    f"{html.escape(case)}: {st}</h2>")
        for g in geometry.get(case, []):
            body.append(f"<p style='color:{colors['fail']}'>geometry: {html.escape(g)}</p>")
        body.append("<table><tr><th>frame</th><th>expected</th><th>actual</th><th>diff</th></tr>")
        strip = []
        for r in frames:
            p = out / "images" / case
            cells = []
            for label in ("expected", "actual", "diff"):
                img = r.get(label)
                if label == "diff" and "mask" in r and r.get("expected") is not None and \
                        r["expected"].shape == r["actual"].shape:
                    img = diff_image(r["actual"], r["expected"], r["mask"])
                if img is None:
                    cells.append("<td></td>")
                    continue
                full = p / f"{r['frame']}.{label}.png"
                thumb = p / f"{r['frame']}.{label}.thumb.png"
                save_png(img, full)
                save_png(_thumb(img), thumb)
                cells.append(f"<td><a href='{full.relative_to(out)}'><img src="
                             f"'{thumb.relative_to(out)}'></a></td>")
            if r["frame"].startswith("morph"):
                t = (p / f"{r['frame']}.actual.thumb.png").relative_to(out)
                strip.append(f"<img src='{t}' width=160>")
            frac = r.get("fraction")
            fs = "" if frac is None else f"<br>{100 * frac:.4f} % of pixels"
            body.append(f"<tr class='{r['status']}'><td style='color:{colors[r['status']]}'>"
                        f"<b>{r['status']}</b><br>{html.escape(r['frame'])}<br>"
                        f"{r.get('how', '')}{fs}</td>" + "".join(cells) + "</tr>")
        body.append("</table>")
        if strip:
            body.append("<p>morph:</p><div>" + "".join(strip) + "</div>")
        body.append("</div>")
    summary["counts"] = counts
    head = (f"<h1>sketchdeform image harness</h1><p>GL_RENDERER: {html.escape(renderer)}</p>"
            f"<p><b>{counts['fail']} fail, {counts['warn']} warn, {counts['pass']} pass</b> "
            f"(cases)</p><p>Update references: <code>{UPDATE_COMMAND}</code></p>"
            "<label><input type='checkbox' onchange=\"document.querySelectorAll('.case.pass')"
            ".forEach(e => e.style.display = this.checked ? 'none' : '')\"> failures and "
            "warnings only</label>")
    path = out / "report.html"
    path.write_text("<html><body style='font-family:sans-serif'>" + head + "\n".join(body)
                    + "</body></html>")
    (out / "report.json").write_text(json.dumps(summary, indent=1) + "\n")
    return path


def out_dir():
    return Path(os.environ.get("SKETCHDEFORM_HARNESS_OUT", ROOT / "harness_out"))
