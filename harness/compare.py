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


def write_report(results, out_dir, renderer):
    """One report.html for the run: every case, pass / warn / fail, images side by side,
    morph frames as a strip."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = [f"<h1>sketchdeform image harness</h1><p>GL_RENDERER: {html.escape(renderer)}</p>",
            f"<p>Update references: <code>{UPDATE_COMMAND}</code></p>"]
    colors = {"pass": "#2a2", "warn": "#d90", "fail": "#d22", "missing": "#d22"}
    for case, frames in results.items():
        rows.append(f"<h2>{html.escape(case)}</h2><table>")
        strip = []
        for r in frames:
            p = out / "images" / case
            act = p / f"{r['frame']}.actual.png"
            save_png(r["actual"], act)
            cells = [f"<td><img src='{act.relative_to(out)}' width=320></td>"]
            if "expected" in r:
                exp = p / f"{r['frame']}.expected.png"
                save_png(r["expected"], exp)
                cells.insert(0, f"<td><img src='{exp.relative_to(out)}' width=320></td>")
            if r["frame"].startswith("morph"):
                strip.append(f"<img src='{act.relative_to(out)}' width=200>")
            frac = r.get("fraction")
            fs = "" if frac is None else f" {100 * frac:.4f} %"
            rows.append(f"<tr><td style='color:{colors[r['status']]}'><b>{r['status']}</b>"
                        f"<br>{html.escape(r['frame'])}<br>{r.get('how', '')}{fs}</td>"
                        + "".join(cells) + "</tr>")
        rows.append("</table>")
        if strip:
            rows.append("<p>morph:</p><div>" + "".join(strip) + "</div>")
    path = out / "report.html"
    path.write_text("<html><body style='font-family:sans-serif'>" + "\n".join(rows)
                    + "</body></html>")
    return path


def out_dir():
    return Path(os.environ.get("SKETCHDEFORM_HARNESS_OUT", ROOT / "harness_out"))
