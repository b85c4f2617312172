"""The file protocol between a GUI driver (xdotool, outside Blender) and the script inside Blender.

The driver writes ``request-N.json``; Blender's timer (:func:`serve`) answers each with
``response-N.json``, a request's handler being a generator that yields timer intervals
(so it can wait for Blender's event loop) and returns the answer.  Files are written
whole (a ``.tmp`` then a rename), so neither side reads half a file.  Used by
``gui_clicks.py`` / ``gui_drive.py`` and ``gui_series.py`` / ``gui_series_drive.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import traceback


def write_json(work: str, name: str, data) -> None:
    path = os.path.join(work, name)
    with open(path + ".tmp", "w") as f:
        json.dump(data, f)
    os.replace(path + ".tmp", path)  # the other side never reads half a file


# ----------------------------------------------------------------------------- inside Blender

def quit_blender(out: dict) -> None:
    """Print the script's ``RESULT`` line, then quit Blender from a timer (not inside an operator)."""
    import bpy

    print("RESULT " + json.dumps(out), flush=True)
    bpy.app.timers.register(lambda: bpy.ops.wm.quit_blender() and None, first_interval=0.1)


def _quit(out: dict):
    yield 0.0
    quit_blender(out)
    return {"bye": True}


def server(work: str, out: dict, handle):
    """A ``bpy.app.timers`` function answering the driver's requests with ``handle(request)``
    (``{"cmd": "quit"}`` is answered here); an exception goes into ``out["error"]`` and the
    response, then Blender quits."""
    pending = {"n": 0, "job": None, "name": None}

    def serve():
        try:
            if pending["job"] is None:
                path = os.path.join(work, f"request-{pending['n']}.json")
                if not os.path.exists(path):
                    return 0.05
                request = json.load(open(path))
                pending["name"] = f"response-{pending['n']}.json"
                pending["job"] = _quit(out) if request.get("cmd") == "quit" else handle(request)
            try:
                return next(pending["job"])
            except StopIteration as done:
                write_json(work, pending["name"], done.value)
                pending.update(n=pending["n"] + 1, job=None)
                return 0.0
        except Exception:  # noqa: BLE001 - reported to the test
            out["error"] = traceback.format_exc()
            if pending["name"]:
                write_json(work, pending["name"], {"error": out["error"]})
            quit_blender(out)
            return None

    return serve


# ----------------------------------------------------------------------------- the driver

class Driver:
    """The driver's side: requests to Blender, xdotool, screenshots (``xwd | convert``)."""

    def __init__(self, work: str, seconds: float = 120, stamp: bool = False):
        self.work, self.seconds, self.stamp, self.n = work, seconds, stamp, 0

    def _log(self, *words) -> None:
        print(*((f"{time.time():.2f}",) if self.stamp else ()), *words, flush=True)

    def wait_for(self, path: str, seconds: float) -> None:
        deadline = time.time() + seconds
        while not os.path.exists(path):
            if time.time() > deadline:
                sys.exit("timed out waiting for " + os.path.basename(path))
            time.sleep(0.05)

    def ask(self, request: dict, seconds: float | None = None) -> dict:
        """One request to Blender, one answer; a failure inside Blender ends the driver."""
        n, self.n = self.n, self.n + 1
        write_json(self.work, f"request-{n}.json", request)
        answer_path = os.path.join(self.work, f"response-{n}.json")
        self.wait_for(answer_path, self.seconds if seconds is None else seconds)
        answer = json.load(open(answer_path))
        self._log("ask", request, "->", answer)
        if "error" in answer:
            sys.exit("Blender failed on %r:\n%s" % (request, answer["error"]))
        return answer

    def blender_window(self) -> tuple[str, int, int]:
        """Blender's main window: its X id and the screen position of its top-left pixel
        (kept for :meth:`at`)."""
        window = subprocess.run(["xdotool", "search", "--onlyvisible", "--class", "blender"], capture_output=True,
                                text=True).stdout.split()
        if not window:
            sys.exit("no Blender window found")
        geometry = subprocess.run(["xdotool", "getwindowgeometry", "--shell", window[0]], capture_output=True,
                                  text=True).stdout
        pos = dict(line.split("=") for line in geometry.split() if "=" in line)
        self.left, self.top = int(pos["X"]), int(pos["Y"])
        return window[0], self.left, self.top

    def at(self, x: float, y: float) -> tuple[int, int]:
        """Window pixels (origin top left) -> screen pixels."""
        return self.left + round(x), self.top + round(y)

    def find(self, want: str, row: str | None = None) -> dict:
        """Where the sidebar button ``want`` is (Blender's hit test, ``{"cmd": "locate"}``); scroll
        the sidebar a page at a time (down, then up) until it shows.  Page Down/Up with the
        pointer over a button of the sidebar is Blender's own key for it: one event per page, so
        the content never slides a list under the pointer between events (the mouse wheel over a
        list scrolls the list, not the sidebar)."""
        answer = self.ask({"cmd": "locate", "want": want, "row": row})
        for key in ["Page_Down"] * 3 + ["Page_Up"] * 6:
            if answer["found"] or "scroll_at" not in answer:
                break
            self.xdo("mousemove", *self.at(*answer["scroll_at"]))
            self.xdo("key", key)
            time.sleep(0.3)
            answer = self.ask({"cmd": "locate", "want": want, "row": row})
        if answer["found"]:
            return answer
        sys.exit("button %r not found in the sidebar; seen: %r" % (want, answer["seen"]))

    @staticmethod
    def xdo(*args) -> None:
        subprocess.run(["xdotool"] + [str(a) for a in args], check=True)
        time.sleep(0.15)

    def screenshot(self, name: str) -> None:
        subprocess.run("xwd -root -silent | convert xwd:- %s" % os.path.join(self.work, name), shell=True, check=True)
        self._log("screenshot", name)
