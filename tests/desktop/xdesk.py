"""The desktop under Xvfb as a person meets it: a screen, a window manager (openbox: windows get
focus, so dock shortcuts fire), QGIS with its agent, real X events (xdotool) and screenshots of
the whole screen (``xwd -root``, converted here: no ImageMagick needed).

Only ``/usr/bin/python3`` with Pillow is needed to run the driver; QGIS runs in its own process.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import signal
import struct
import subprocess
import time
from pathlib import Path

from PIL import Image


def xwd_to_png(data: bytes, path: Path) -> None:
    """An X window dump (ZPixmap, 24/32 bits per pixel, as ``xwd -root`` writes it) as a PNG."""
    fields = struct.unpack(">25I", data[:100])
    header_size, _version, pixmap_format, _depth, width, height = fields[:6]
    byte_order, bits_per_pixel, bytes_per_line = fields[7], fields[11], fields[12]
    ncolors = fields[19]
    if pixmap_format != 2 or bits_per_pixel not in (24, 32):
        raise ValueError(f"xwd: ZPixmap 24/32 bpp expected, got format {pixmap_format}, {bits_per_pixel} bpp")
    start = header_size + 12 * ncolors
    pixels = data[start:start + bytes_per_line * height]
    raw = ("BGRX" if byte_order == 0 else "XRGB") if bits_per_pixel == 32 else ("BGR" if byte_order == 0 else "RGB")
    Image.frombuffer("RGB", (width, height), pixels, "raw", raw, bytes_per_line, 1).save(path)


class Desktop:
    """Xvfb + openbox + QGIS (with ``agent.py``), driven by xdotool; ``ask`` queries the agent."""

    def __init__(self, home: Path, shots: Path, size=(1600, 1000), display: int = 77) -> None:
        self.home, self.shots, self.size = home, shots, size
        self.display = f":{display}"
        self.agent_dir = home / "agent"
        self.procs: dict[str, subprocess.Popen] = {}
        self._n = itertools.count(int(time.time() * 1000) % 10**9)  # a driver attached again does not reuse names
        self.log: list[str] = []
        self.shots_taken: list[tuple[str, str]] = []

    # --- processes ------------------------------------------------------------------------
    @property
    def env(self) -> dict:
        return {**os.environ, "DISPLAY": self.display, "HOME": str(self.home), "XDG_RUNTIME_DIR": str(self.home),
                "AEROTRI_AGENT_DIR": str(self.agent_dir), "QT_QPA_PLATFORM": "xcb", "PROJ_DATA": "/usr/share/proj",
                "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8"}

    def start_screen(self) -> None:
        w, h = self.size
        self.procs["xvfb"] = subprocess.Popen(["Xvfb", self.display, "-screen", "0", f"{w}x{h}x24", "-nolisten",
                                               "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(1.0)
        self.procs["openbox"] = subprocess.Popen(["openbox"], env=self.env, stdout=subprocess.DEVNULL,
                                                 stderr=subprocess.DEVNULL)
        time.sleep(1.0)

    def start_qgis(self, *args: str, agent: Path) -> None:
        shutil.rmtree(self.agent_dir, ignore_errors=True)
        self.agent_dir.mkdir(parents=True)
        log = open(self.home / "qgis.log", "a", encoding="utf-8")  # noqa: SIM115 - lives as long as QGIS
        self.procs["qgis"] = subprocess.Popen(["qgis", "--nologo", "--noversioncheck", *args, "--code", str(agent)],
                                              env=self.env, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.time() + 180
        while not (self.agent_dir / "ready").exists():
            if self.procs["qgis"].poll() is not None or time.time() > deadline:
                raise RuntimeError(f"QGIS did not start (see {self.home / 'qgis.log'})")
            time.sleep(0.5)
        time.sleep(3.0)  # the main window shows, plugins load

    def stop_qgis(self, timeout: float = 60) -> int:
        proc = self.procs.pop("qgis")
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGTERM)
            return proc.wait(30)

    def stop(self) -> None:
        for name in ("qgis", "openbox", "xvfb"):
            proc = self.procs.pop(name, None)
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(20)
                except subprocess.TimeoutExpired:
                    proc.kill()

    # --- the agent --------------------------------------------------------------------------
    def ask(self, code: str, timeout: float = 240):
        """Run ``code`` in QGIS (it sets ``result``); its result. :raises RuntimeError: its error."""
        n = next(self._n)
        path = self.agent_dir / f"{n:010d}.py"
        path.with_suffix(".tmp").write_text(code, encoding="utf-8")
        os.replace(path.with_suffix(".tmp"), path)
        out = path.with_suffix(".json")
        deadline = time.time() + timeout
        while not out.exists():
            if self.procs.get("qgis") is not None and self.procs["qgis"].poll() is not None:
                raise RuntimeError("QGIS ended")
            if time.time() > deadline:
                raise TimeoutError(f"the agent did not answer: {code[:200]}")
            time.sleep(0.1)
        answer = json.loads(out.read_text(encoding="utf-8"))
        if not answer["ok"]:
            raise RuntimeError(answer["error"])
        return answer["result"]

    def wait_for(self, code: str, timeout: float = 300, every: float = 0.5):
        """Ask ``code`` until its result is truthy; that result."""
        deadline = time.time() + timeout
        while True:
            got = self.ask(code)
            if got:
                return got
            if time.time() > deadline:
                raise TimeoutError(f"not reached in {timeout} s: {code[:200]}")
            time.sleep(every)

    # --- a person's hands ---------------------------------------------------------------------
    def xdo(self, *args: str) -> None:
        subprocess.run(["xdotool", *args], env=self.env, check=True)
        self.log.append("xdotool " + " ".join(args))

    def click(self, x: int, y: int, button: int = 1, double: bool = False) -> None:
        self.xdo("mousemove", "--sync", str(int(x)), str(int(y)))
        time.sleep(0.15)
        if double:
            self.xdo("click", "--repeat", "2", "--delay", "80", str(button))
        else:
            self.xdo("click", str(button))
        time.sleep(0.4)

    def drag(self, x0: int, y0: int, x1: int, y1: int) -> None:
        self.xdo("mousemove", "--sync", str(int(x0)), str(int(y0)))
        self.xdo("mousedown", "1")
        for k in range(1, 11):
            self.xdo("mousemove", "--sync", str(int(x0 + (x1 - x0) * k / 10)), str(int(y0 + (y1 - y0) * k / 10)))
            time.sleep(0.03)
        self.xdo("mouseup", "1")
        time.sleep(0.5)

    def wheel(self, x: int, y: int, clicks: int) -> None:
        """Mouse wheel at (x, y): up (zoom in) for positive ``clicks``."""
        self.xdo("mousemove", "--sync", str(int(x)), str(int(y)))
        time.sleep(0.1)
        self.xdo("click", "--repeat", str(abs(clicks)), "--delay", "120", "4" if clicks > 0 else "5")
        time.sleep(0.4)

    def key(self, *keys: str) -> None:
        self.xdo("key", "--delay", "80", *keys)
        time.sleep(0.4)

    def type(self, text: str) -> None:
        self.xdo("type", "--delay", "25", "--", text)
        time.sleep(0.3)

    def fill(self, x: int, y: int, text: str) -> None:
        """Click into a text field, select what is there, type ``text``."""
        self.click(x, y)
        self.key("ctrl+a")
        self.type(text)

    # --- the eyes ---------------------------------------------------------------------------------
    def shot(self, name: str, what: str) -> Path:
        """The whole screen as it is now (``xwd -root``) → ``<shots>/<name>.png``."""
        time.sleep(0.8)
        path = self.shots / f"{name}.png"
        try:  # Qt's grab of the root window: xwd shows some dialogs of QGIS black under Xvfb
            self.ask(f"result = grab_screen({str(path)!r})", timeout=20)
        except (TimeoutError, RuntimeError):  # QGIS busy or gone: the X server's own dump
            data = subprocess.run(["xwd", "-root", "-silent"], env=self.env, check=True, capture_output=True).stdout
            xwd_to_png(data, path)
        self.shots_taken.append((str(path), what))
        return path
