"""Drive the real MeshLab GUI: a private HOME (no first-run dialog, no network), the float
sketchdeform plugin in its extra-plugins folder, a private Xvfb display, and xdotool for keys
and clicks (tests/test_meshlab_gui.py, tests/test_meshlab_gui_tool.py). MeshLab prints its log
on standard output (``LOG: 0 Applied filter: ...``): the driver waits on it."""
from __future__ import annotations

import datetime
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

from .xdrive import Display

#: The float MeshLab's extra-plugins folder, below XDG_DATA_HOME.
PLUGIN_FOLDER = Path("VCG") / "MeshLab_64bit_fp" / "MeshLabExtraPlugins" / "2025.07"


def missing_tools() -> list:
    """The programs the GUI test needs that are not on the PATH."""
    return [t for t in ("Xvfb", "xdotool", "xclip", "import") if shutil.which(t) is None]


def private_home(folder: Path, plugin: Path) -> dict:
    """A HOME for MeshLab in ``folder``: its settings seeded so that the first start asks
    nothing and checks nothing online, and ``plugin`` (with the edit tool built beside it) in
    its extra-plugins folder. Returns the
    environment variables that point MeshLab there."""
    home = folder / "home"
    config, data = home / ".config", home / ".local" / "share"
    (config / "VCG").mkdir(parents=True, exist_ok=True)
    # QDate::toString()'s default (Qt::TextDate), as MeshLab writes the date it last checked
    today = datetime.date.today()
    text_date = f"{today:%a %b} {today.day} {today.year}"
    (config / "VCG" / "MeshLab_64bit_fp.conf").write_text(
        "[General]\ninformativeShown=true\ndontRemindMeToSendEmail=true\n"
        f"lastTimeMeshLabVersionCheckedOnStart={text_date}\n")
    plugins = data / PLUGIN_FOLDER
    plugins.mkdir(parents=True, exist_ok=True)
    shutil.copy(plugin, plugins / plugin.name)
    edit = plugin.with_name("libedit_sketchdeform.so")      # the edit tool, built beside it
    if edit.is_file():
        shutil.copy(edit, plugins / edit.name)
    run = folder / "run"
    run.mkdir(exist_ok=True)
    run.chmod(0o700)
    tmp = folder / "tmp"                 # what MeshLab and the plugins leave is seen here
    tmp.mkdir(exist_ok=True)
    return {"HOME": str(home), "XDG_CONFIG_HOME": str(config), "XDG_DATA_HOME": str(data),
            "XDG_CACHE_HOME": str(home / ".cache"), "XDG_RUNTIME_DIR": str(run),
            "TMPDIR": str(tmp)}


class MeshLabGUI:
    """The ``meshlab`` executable on a mesh, in a window on ``display``."""

    def __init__(self, exe, display: Display, folder: Path, plugin: Path, mesh: Path,
                 sketchdeform_exe: str):
        self.display, self.folder = display, Path(folder)
        self.env = {k: v for k, v in os.environ.items()
                    if k not in ("PYTHONPATH", "QT_QPA_PLATFORM", "LD_LIBRARY_PATH")}
        self.env.update(private_home(self.folder, Path(plugin)))
        self.env.update(DISPLAY=display.name, SKETCHDEFORM_EXE=sketchdeform_exe,
                        QT_QPA_PLATFORM="xcb", LC_ALL="C")
        self._fields: dict = {}
        self.raised = 0              # clicks that needed their window raised first (click)
        self.log_path = self.folder / "meshlab.log"
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen([str(exe), str(mesh)], env=self.env, stdout=self._log,
                                     stderr=subprocess.STDOUT, cwd=self.folder)
        self.window = self._find_window("MeshLab")
        self.wait_for_log("Opened mesh")

    # -- X -----------------------------------------------------------------------------------

    def xdo(self, *args, check=True) -> str:
        r = subprocess.run(["xdotool", *map(str, args)], env=self.env, capture_output=True,
                           text=True, timeout=60)
        if check and r.returncode != 0:
            raise RuntimeError(f"xdotool {' '.join(map(str, args))}: {r.stderr.strip()}")
        return r.stdout.strip()

    def _find_window(self, name, timeout=60.0, exclude=()) -> str:
        t_end = time.time() + timeout
        while time.time() < t_end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"meshlab exited ({self.proc.returncode}): "
                                   f"{self.read_log()[-2000:]}")
            ids = self.xdo("search", "--onlyvisible", "--name", name, check=False).split()
            ids = [i for i in ids if i not in exclude]
            if ids:
                return ids[-1]
            time.sleep(0.2)
        raise RuntimeError(f"no window named {name!r} appeared; log: {self.read_log()[-2000:]}")

    def focus(self, window=None):
        self.xdo("windowfocus", "--sync", window or self.window)

    def key(self, *keys, window=None, refocus=True):
        """Press ``keys`` in turn, after focusing ``window`` (the main window by default;
        ``refocus=False`` keeps the widget that has the focus now: focusing a dialog again
        gives its first field the focus)."""
        if refocus:
            self.focus(window)
        for k in keys:
            self.xdo("key", "--clearmodifiers", k)
            time.sleep(0.15)

    def type(self, text, window=None):
        self.focus(window)
        self.xdo("type", "--delay", "2", text)

    def paste(self, text):
        """Put ``text`` on the clipboard (xclip) and paste it with Ctrl+V into the widget that
        has the focus (a long JSON value in a line edit: exact and fast), replacing its text."""
        subprocess.Popen(["xclip", "-selection", "clipboard", "-loops", "1"],
                         stdin=subprocess.PIPE, env=self.env,
                         start_new_session=True).communicate(text.encode(), timeout=30)
        time.sleep(0.2)
        self.key("ctrl+a", "ctrl+v", refocus=False)

    def clipboard(self) -> str:
        return subprocess.run(["xclip", "-selection", "clipboard", "-o"], env=self.env,
                              capture_output=True, text=True, timeout=30).stdout

    def click(self, window, x, y):
        """A left click at (x, y) of ``window``. Where another window lies over that point
        (without a window manager nothing keeps a dialog above the main window, or above a
        window that opened meanwhile), ``window`` is raised first, so the click cannot land
        on another window's button; ``self.raised`` counts how often that was needed."""
        for _ in range(3):
            self.xdo("mousemove", "--window", window, x, y)
            time.sleep(0.1)
            if self.window_under_pointer() == str(window):
                break
            self.raised += 1
            self.xdo("windowraise", window, check=False)
            time.sleep(0.3)
        self.xdo("click", "1")

    def window_under_pointer(self) -> str:
        """The id of the top-level window under the pointer ("" over the root window)."""
        out = self.xdo("getmouselocation", "--shell", check=False)
        g = dict(line.split("=", 1) for line in out.splitlines() if "=" in line)
        return g.get("WINDOW", "")

    def geometry(self, window) -> tuple:
        """(x, y, width, height) of ``window`` on the screen."""
        out = self.xdo("getwindowgeometry", "--shell", window)
        g = dict(line.split("=", 1) for line in out.splitlines() if "=" in line)
        return int(g["X"]), int(g["Y"]), int(g["WIDTH"]), int(g["HEIGHT"])

    def screenshot(self, path) -> Path:
        """The whole screen as a PNG (ImageMagick's import)."""
        subprocess.run(["import", "-window", "root", str(path)], env=self.env, check=True,
                       timeout=60)
        return Path(path)

    def window_image(self, window):
        """(h, w, 3) uint8 pixels of ``window`` (ImageMagick's import)."""
        from PIL import Image
        path = self.folder / "window.png"
        subprocess.run(["import", "-window", str(window), str(path)], env=self.env,
                       check=True, timeout=60)
        with Image.open(path) as im:
            import numpy as np
            return np.asarray(im.convert("RGB"))

    def text_fields(self, window) -> list:
        """The (x, y) centres of a filter dialog's one-line text fields, top to bottom: white
        boxes 12-30 px high in the column two thirds across (its labels stand left of them,
        on the dialog's grey). Found once per dialog, while the fields are still empty (a
        field with text in it is no longer white across)."""
        import numpy as np
        if window in self._fields:
            return self._fields[window]
        img = self.window_image(window)
        x = int(img.shape[1] * 0.67)
        white = np.all(img[:, x] == 255, axis=1).astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], white, [0]])))
        runs = edges.reshape(-1, 2)
        found = [(x, int((a + b) // 2)) for a, b in runs if 12 <= b - a <= 30]
        self._fields[window] = found
        return found

    def fill(self, window, values):
        """Type ``values`` (texts, in order) into the dialog's text fields, each by a click into
        it and a paste (Tab does not move the focus in a floating dock without a window
        manager)."""
        fields = self.text_fields(window)
        if len(fields) < len(values):
            raise RuntimeError(f"the dialog shows {len(fields)} text fields, not {len(values)}")
        for (x, y), text in zip(fields, values, strict=False):
            if text is None:
                continue
            self.click(window, x, y)
            time.sleep(0.2)
            self.paste(text)

    #: The height of a row of MeshLab 2025.07's filter dialog (its parameter rows' pitch).
    ROW_PX = 31

    def get_shot(self, window, camera_field=2):
        """Press Get shot (Current Trackball) in a filter dialog's View row, the row below its
        Camera field (the ``camera_field``-th text field), at the button's left end."""
        import numpy as np
        x, y = self.text_fields(window)[camera_field]
        row = np.all(self.window_image(window)[y - 6] == 255, axis=1)   # above any text
        left = x
        while left > 0 and row[left - 1]:
            left -= 1
        self.click(window, left + 30, y + self.ROW_PX)

    def dialog_button(self, window, name):
        """Click a filter dialog's button: Apply, Close, or the PyMeshLab call's Copy (at their
        places in MeshLab 2025.07's dialog, from its bottom right corner)."""
        _, _, w, h = self.geometry(window)
        x, y = {"Apply": (w - 99, h - 22), "Close": (99, h - 22),
                "Copy": (w // 2, h - 95)}[name]
        self.click(window, x, y)

    def view_origin(self, width, height) -> tuple:
        """The screen position of MeshLab's 3D view, the child window of ``width`` x
        ``height`` pixels (the size its camera says)."""
        out = subprocess.run(["xwininfo", "-tree", "-id", self.window], env=self.env,
                             capture_output=True, text=True, timeout=30).stdout
        found = re.findall(rf"\b{int(width)}x{int(height)}\+-?\d+\+-?\d+\s+\+(-?\d+)\+(-?\d+)",
                           out)
        if not found:
            raise RuntimeError(f"no {width}x{height} view among MeshLab's windows: {out[:2000]}")
        return int(found[-1][0]), int(found[-1][1])

    def select_layer(self, row, current=0):
        """Click the layer dialog's row ``row`` (0 the first layer), making it MeshLab's
        current mesh; the rows are found from the current layer's (``current``) highlight, a
        run of Qt's selection blue right of the 3D view."""
        import numpy as np
        img = self.window_image(self.window).astype(int)
        blue = (np.abs(img - [48, 140, 198]).max(axis=2) < 12)
        rows = np.flatnonzero(blue.sum(axis=1) > 200)
        if len(rows) == 0:
            raise RuntimeError("no highlighted layer row in MeshLab's window")
        top = int(rows[0])
        h = int(np.argmax(np.diff(np.append(rows, rows[-1] + 2)) > 1)) + 1   # its first run
        x = int(np.flatnonzero(blue[top + h // 2])[0]) + 60
        self.click(self.window, x, int(top + h * (row - current) + h // 2))

    def drag(self, origin, points, pause=0.02):
        """A left-button drag through ``points`` (pixels of the window at ``origin``), a
        motion event per point, ``pause`` seconds apart (a hand's pace)."""
        ox, oy = origin
        P = [(int(round(ox + x)), int(round(oy + y))) for x, y in points]
        self.xdo("mousemove", *P[0])
        time.sleep(0.1)
        self.xdo("mousedown", "1")
        for p in P[1:]:
            self.xdo("mousemove", *p)
            time.sleep(pause)
        self.xdo("mouseup", "1")

    # -- MeshLab -----------------------------------------------------------------------------

    def read_log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait_for_log(self, text, count=1, timeout=120.0) -> str:
        t_end = time.time() + timeout
        while time.time() < t_end:
            log = self.read_log()
            if log.count(text) >= count:
                return log
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise RuntimeError(f"MeshLab's log never said {text!r} ({count}x): "
                           f"{self.read_log()[-3000:]}")

    def open_filter(self, label) -> str:
        """Open a filter's dialog through MeshLab's filter search (Ctrl+F): its window id."""
        before = set(self.xdo("search", "--onlyvisible", "--name", label, check=False).split())
        self.key("ctrl+f")
        time.sleep(0.5)
        self.xdo("type", "--delay", "20", label)
        time.sleep(0.8)
        self.xdo("key", "Down")
        time.sleep(0.3)
        self.xdo("key", "Return")
        return self._find_window(label, exclude=before)

    def run_filter_script(self, mlx, count=1):
        """Filters > Show current filter script, Open Script (``mlx``), Apply Script; waits
        for MeshLab's "Re-Applied filter" (the ``count``-th time). MeshLab 2025.07 does not
        redraw the view after a script (the document is changed all the same)."""
        self.key("alt+l")                         # the Filters menu: its first enabled item
        time.sleep(0.8)
        self.xdo("key", "Return")
        dialog = self._find_window("Dialog")
        time.sleep(0.5)
        _, _, w, h = self.geometry(dialog)
        self.click(dialog, 141, h - 27)           # Open Script
        self._choose_file("Open Filter Script File", mlx)
        self.wait_for_log("Reading filter with name", count=count)   # the list is filled
        time.sleep(0.5)
        self.click(dialog, w - 260, h - 27)       # Apply Script
        return self.wait_for_log("Re-Applied filter", count=count)

    def _choose_file(self, title, path):
        """In the file dialog whose title holds ``title``: the name field's text replaced by
        ``path``, then Return."""
        dialog = self._find_window(title)
        time.sleep(0.5)
        self.focus(dialog)
        self.key("ctrl+a", refocus=False)
        self.xdo("type", "--delay", "5", str(path))
        time.sleep(0.3)
        self.xdo("key", "Return")
        self._wait_gone(dialog)
        time.sleep(0.5)

    def _wait_gone(self, window, timeout=60.0):
        """Wait until ``window`` is no longer shown (a dialog closing, on a busy machine)."""
        t_end = time.time() + timeout
        while time.time() < t_end:
            shown = self.xdo("search", "--onlyvisible", "--name", ".", check=False).split()
            if window not in shown:
                return
            time.sleep(0.1)
        raise RuntimeError(f"the window {window} stayed open")

    def export(self, path, count=1):
        """File > Export Mesh As (Ctrl+Shift+E) to ``path`` (a new file: the dialog proposes
        the input itself), its save options as they are; waits for MeshLab's "Saved Mesh"
        (the ``count``-th time)."""
        before = set(self.xdo("search", "--onlyvisible", "--name", ".", check=False).split())
        self.key("ctrl+shift+e")
        self._choose_file("Layer", path)          # the dialog 'Save "NAME" Layer'
        options = self._find_window(".", exclude=before)   # the format's save options
        time.sleep(0.3)
        self.key("Return", window=options)        # as they are
        self.wait_for_log("Saved Mesh", count=count)
        return Path(path)

    def apply(self, window, label, timeout=120.0) -> str:
        """Click Apply in the dialog ``window`` of the filter ``label`` and wait for MeshLab's
        "Applied filter" line; a failure's message box is closed and raised as the error with
        the line MeshLab logged."""
        done = self.read_log().count(f"Applied filter: {label}") + 1
        self.dialog_button(window, "Apply")
        t_end = time.time() + timeout
        while time.time() < t_end:
            log = self.read_log()
            if log.count(f"Applied filter: {label}") >= done:
                return log
            if self.xdo("search", "--onlyvisible", "--name", "Failure", check=False):
                self.dismiss_message("Failure")
                log = self.wait_for_log(f"{label} failed: ")
                raise RuntimeError(log.split(f"{label} failed: ")[-1].splitlines()[0])
            if self.proc.poll() is not None:
                break
            time.sleep(0.2)
        raise RuntimeError(f"{label} did not finish: {self.read_log()[-3000:]}")

    def workers(self) -> list:
        """The process ids of MeshLab's ``sketchdeform meshlab-worker`` children."""
        found = []
        for d in Path("/proc").iterdir():
            if not d.name.isdigit():
                continue
            try:
                stat = (d / "stat").read_text()
                cmd = (d / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid == self.proc.pid and b"meshlab-worker" in cmd:
                found.append(int(d.name))
        return sorted(found)

    def applied_msec(self, label) -> list:
        """How long each run of the filter ``label`` took, as MeshLab logged it."""
        import re
        return [int(m) for m in re.findall(rf"Applied filter: {re.escape(label)} in (\d+) msec",
                                           self.read_log())]

    def dismiss_message(self, title_part="Failure"):
        """Close a modal message box (a failed filter's) with Return; its window id."""
        box = self._find_window(title_part)
        self.key("Return", window=box)
        return box

    def quit_by_key(self, key="ctrl+q", tries=3, timeout=30.0) -> int:
        """Quit MeshLab as a user does, with ``key`` in its main window; its exit status. The
        key is pressed again while MeshLab still runs after ``timeout / tries`` seconds: sent
        just after a dialog closed, it can reach Qt while no window of it is active, and the
        window's shortcut then does nothing (seen: a second press quit in 0.2 s). Raises
        ``subprocess.TimeoutExpired`` if MeshLab still runs after the last."""
        for k in range(tries):
            self.key(key)
            try:
                return self.proc.wait(timeout / tries)
            except subprocess.TimeoutExpired:
                if k == tries - 1:
                    raise
        raise ValueError(f"tries must be at least 1, got {tries}")

    def quit(self, timeout=30.0) -> int:
        self.proc.terminate()
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(timeout)
        finally:
            self._log.close()
