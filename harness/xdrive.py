"""Drive a real live-session window: a private Xvfb display, the ``sketchdeform live``
process, and xdotool for keys and mouse drags (window tests and bench/bench_live.py)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

COW_CAMERA = {"width": 800, "height": 600, "eye": [2.2, -0.05, 0.0],
              "target": [0.0, -0.05, 0.0], "up": [0.0, 1.0, 0.0], "fov_y": 40.0}

#: The cow's front leg in that view (the recorded cow_leg session's strokes, coarser).
LEG_REFERENCE = [(325, 418), (324, 440), (323, 460), (322, 480), (321, 500), (320, 516)]
LEG_TARGET = [(325, 418), (322, 440), (316, 460), (305, 478), (290, 490), (275, 495),
              (260, 497)]


def missing_tools() -> list:
    """Names of the programs a window test needs that are not on PATH."""
    return [t for t in ("Xvfb", "xdotool") if shutil.which(t) is None]


def start_session(folder, mesh="builtin:cow", camera=None) -> Path:
    """A session with a camera and no operations, for ``sketchdeform live`` to start from."""
    p = Path(folder) / "start.strokes.json"
    p.write_text(json.dumps({"format": "sketchdeform-strokes", "version": 1, "mesh": str(mesh),
                             "camera": camera or COW_CAMERA, "operations": []}))
    return p


class Display:
    """A private Xvfb server (its own display number, found by -displayfd). It never resets:
    by default Xvfb resets when its last client leaves, and a client that connects during the
    reset is refused (``xdotool`` asking whether it answers is such a last client; the live
    window starting right after it was refused once in CI, under load)."""

    def __init__(self, size="1280x1024x24"):
        r, w = os.pipe()
        self.proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", size,
                                      "-nolisten", "tcp", "-noreset"], pass_fds=(w,),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(w)
        with os.fdopen(r) as f:
            line = f.readline().strip()
        if not line:
            self.proc.kill()
            raise RuntimeError("Xvfb did not start")
        self.name = f":{line}"
        self.wait_until_it_answers()

    def wait_until_it_answers(self, timeout=10.0):
        """Wait until an X client can connect (xdotool asks for the screen's size)."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            r = subprocess.run(["xdotool", "getdisplaygeometry"], capture_output=True,
                               env=dict(os.environ, DISPLAY=self.name))
            if r.returncode == 0:
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise RuntimeError(f"Xvfb on {self.name} does not answer")

    def env(self, tmp) -> dict:
        e = dict(os.environ, DISPLAY=self.name, XDG_RUNTIME_DIR=str(tmp))
        return e

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class _NoDisplay(RuntimeError):
    """The live window fell back to an offscreen context: it found no X display."""


class LiveProcess:
    """``sketchdeform live`` in a window on ``display``, with xdotool to drive it."""

    TITLE = "sketchdeform live"

    def __init__(self, display: Display, folder, session, max_seconds=120, screenshots=True,
                 extra=()):
        self.folder = Path(folder)
        self.env = display.env(self.folder)
        self.out = self.folder / "out.strokes.json"
        self.shots = self.folder / "shots"
        self.shown = self.folder / "shown.npy"
        self.stats = self.folder / "stats.json"
        self.args = [sys.executable, "-m", "sketchdeform.cli", "live", str(session), "-o",
                     str(self.out), *(["--screenshots", str(self.shots)] if screenshots else []),
                     "--dump-vertices", str(self.shown), "--stats", str(self.stats),
                     "--max-seconds", str(max_seconds), *map(str, extra)]
        self._start()
        try:
            self.window = self._find_window()
        except _NoDisplay:
            # the window found no X display although Xvfb answered (seen in CI under load,
            # before the display ran with -noreset): once more, on the same display, after it
            # answers again
            self.proc.kill()
            self.proc.wait()
            display.wait_until_it_answers()
            self._start()
            self.window = self._find_window()

    proc: subprocess.Popen
    log: Any

    def _start(self):
        if getattr(self, "log", None) is not None and not self.log.closed:
            self.log.close()
        self.log = open(self.folder / "live.log", "w")
        self.proc = subprocess.Popen(self.args, env=self.env, stdout=self.log,
                                     stderr=subprocess.STDOUT, cwd=self.folder)

    def _xdo(self, *args):
        return subprocess.run(["xdotool", *map(str, args)], env=self.env, check=True,
                              capture_output=True, text=True, timeout=30).stdout

    def _find_window(self, timeout=60.0) -> str:
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.proc.poll() is not None:
                if "does not answer" in self.read_log():       # refused by the display
                    raise _NoDisplay(self.read_log())
                raise RuntimeError(f"the live process ended early: {self.read_log()}")
            r = subprocess.run(["xdotool", "search", "--name", self.TITLE], env=self.env,
                               capture_output=True, text=True)
            if r.stdout.strip():
                return r.stdout.split()[0]
            if "No display detected" in self.read_log():
                raise _NoDisplay(self.read_log())
            time.sleep(0.1)
        raise RuntimeError(f"no live window after {timeout} s: {self.read_log()}")

    def read_log(self) -> str:
        if not self.log.closed:
            self.log.flush()
        return (self.folder / "live.log").read_text()

    def key(self, k):
        self._xdo("key", "--window", self.window, k)

    def drag(self, points, pause=0.02):
        (x, y), rest = points[0], points[1:]
        self._xdo("mousemove", "--window", self.window, x, y)
        time.sleep(pause)
        self._xdo("mousedown", "1")
        for x, y in rest:
            time.sleep(pause)
            self._xdo("mousemove", "--window", self.window, x, y)
        time.sleep(pause)
        self._xdo("mouseup", "1")

    def wait_for_shots(self, n, timeout=60.0):
        """Wait until the window has written ``n`` screenshots."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.shots.is_dir() and len(list(self.shots.glob("*.png"))) >= n:
                time.sleep(0.2)                 # let the file be written out
                return sorted(self.shots.glob("*.png"))
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise RuntimeError(f"waited for {n} screenshots: {self.read_log()}")

    def wait_for_log(self, text, count=1, timeout=60.0):
        """Wait until the window's log holds ``text`` ``count`` times."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.read_log().count(text) >= count:
                time.sleep(0.2)                 # let the frame that shows it be drawn
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f"waited for {text!r} in the log: {self.read_log()}")

    def wait_for_mesh_shots(self, n, timeout=60.0):
        """Wait until ``n`` screenshots of a changed mesh (not of a drag frame) are written."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            if len(list(self.shots.glob("*_mesh.png"))) >= n:
                time.sleep(0.2)
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise RuntimeError(f"waited for {n} mesh screenshots: {self.read_log()}")

    def draw_leg_bend(self, pause=0.02):
        """The cow's leg bend drawn in the window: mode b, the reference stroke, then (once the
        region shows) the target stroke (``pause`` seconds between mouse moves), until the
        window says the bend is applied."""
        self.wait_for_shots(1)
        self.key("b")
        self.drag(LEG_REFERENCE)
        self.wait_for_shots(2)
        self.drag(LEG_TARGET, pause=pause)
        self.wait_for_log("bend applied")

    def quit(self, timeout=60.0) -> int:
        # the window may close between the key's press and release, which xdotool reports as
        # a failure: the exit status of the process is what counts
        subprocess.run(["xdotool", "key", "--window", self.window, "q"], env=self.env,
                       capture_output=True, timeout=30)
        try:
            return self.proc.wait(timeout)
        finally:
            self.log.close()

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if not self.log.closed:
            self.log.close()
