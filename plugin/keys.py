"""The live window's keys: one table the controller dispatches on, the window registers and
the command line's help prints (a module of its own, so that ``--help`` imports nothing
heavy)."""
from __future__ import annotations

#: Every key: its action (a mode, or a command) and what the key map says of it. The
#: controller dispatches on this table and the live window registers its keys from it.
KEY_BINDINGS = {
    "n": ("navigate", "navigate (drag orbit, right/shift-drag pan, scroll zoom)"),
    "b": ("bend", "bend"),
    "t": ("twist", "twist"),
    "c": ("scale", "scale"),
    "p": ("partition", "cut lines for the next bend"),
    "f": ("toggle_refine", "refine bends on/off"),
    "o": ("toggle_smooth", "smoothing on/off (paper 5.4)"),
    "m": ("play_morph", "play the last bend's morph (kept in the session)"),
    "u": ("undo", "undo"), "z": ("undo", "undo"),
    "r": ("redo", "redo"), "y": ("redo", "redo"),
    "s": ("save", "save"),
    "escape": ("cancel", "cancel the stroke"),
    "h": ("help", "this key map"),
    "q": ("quit", "quit (saves)"),
}


def key_map(pairs=None) -> str:
    """The key map of ``pairs`` ((key, text); default :data:`KEY_BINDINGS`), keys of one
    action together."""
    if pairs is None:
        pairs = [(key, text) for key, (_, text) in KEY_BINDINGS.items()]
    seen: dict = {}
    for key, text in pairs:
        seen.setdefault(text, []).append("Esc" if key == "escape" else key)
    return "keys: " + " | ".join(f"{'/'.join(keys)} {text}" for text, keys in seen.items())


KEY_MAP = key_map()
