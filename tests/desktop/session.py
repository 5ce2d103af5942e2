#!/usr/bin/env python3
"""The operator's whole session in the real QGIS desktop, driven by real X events (issue 27).

    make desktop-session            # = make package; python3 tests/desktop/session.py --out /tmp/desktop/session

Xvfb (1600 × 1000) with openbox as the window manager, QGIS 3.22 in a fresh profile, xdotool's
clicks and keys — never a call into the plugin: the agent inside QGIS (``agent.py``) only says
where widgets are and what state they show. The steps, each with a screenshot of the whole
screen in ``--out``:

 1. the plugin installed from build/aerotri.zip (Plugins ▸ Manage and Install Plugins ▸ Install from ZIP);
 2. the operator's own layers added (the surveyed ground control, the DEM);
 3. a new project assembled from the folder of scans alone in the dialog (resources/sample_scans:
    scans, the camera certificate, the flight index; no table), then *Measure in the comparator*;
 4. the comparator docked at 400 px (the dock's edge dragged);
 5. the fiducial template learned from one click on one mark (zoomed in with the wheel), every
    scan's marks detected with it, accepted; 6. tie points matched;
 7. five control points, each chosen from the survey layer, clicked once on one photo (zoomed in
    with the wheel first) and matched by the core on the others, saved;
 8. solved with the bundle in the dock;
 9. the main dialog's Run (the project offered by the QGIS project);
10. orthorectified from the Processing toolbox's dialog (PROJECT and SOLUTION offered);
11. a control point made a check point in the attribute table, and *Solve again*;
12. the QGIS project saved, QGIS quit, and the project reopened in a fresh QGIS;
13. the Processing Toolbox closed to make room, another project opened in the dock (its file
    dialog): a rendered block georeferenced by ``aerotri measure control`` (run on the command
    line while the session goes on), its automatic control read, one point accepted, one
    rejected, one moved with a click.

After every step the operator's layers are still in the project (or the session stops there).
``session.json`` and ``session.md`` in ``--out`` list the screenshots with what each shows and
the numbers read off the desktop. Not part of ``make test``: it takes minutes and needs a display
server, a window manager and xdotool (``apt-get install openbox xdotool x11-apps``).
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))

from xdesk import Desktop  # noqa: E402

SAMPLE = REPO / "resources" / "sample_scans"
ZIP = REPO / "build" / "aerotri.zip"
CONTROL = ["1", "15", "27", "37", "13"]  # four XYZ along the strip and a check point, from the survey
MADE_CHECK = "15"  # the control point the operator turns into a check point in step 11
MARK_MM = 4.8  # the certificate's marks
LEARN_MARK = "5"  # the corner mark the operator clicks to learn the template from
ZOOM_STEPS = 18  # wheel steps (× 1.25 each) from a fitted view to about 10 screen px per scan px: a click is
# then within 0.05 scan px (15 µm on the film at 300 µm per pixel) of where the operator aims


class Session:
    def __init__(self, out: Path, keep: bool = False, auto_from: Path | None = None) -> None:
        self.out = out
        self.auto_from = auto_from  # a block measure control has already run on (step 13)
        self.only_auto_control = False  # --only-auto-control: steps 1 and 13
        self.keep = keep  # leave the desktop running when the session stops (to look at it)
        self.work = out / "work"
        self.home = out / "home"
        self.d = Desktop(self.home, out)
        self.steps: list[dict] = []
        self.user_layers: dict[str, str] = {}  # id → name of the layers the operator added
        self.numbers: dict = {}

    # --- helpers --------------------------------------------------------------------------
    def ask(self, code: str, timeout: float = 240):
        return self.d.ask(code, timeout)

    def step(self, name: str, what: str) -> None:
        """A screenshot of the step, and the operator's layers checked to be all there."""
        path = self.d.shot(name, what)
        have = self.ask("result = layers()")
        lost = {i: n for i, n in self.user_layers.items() if i not in have}
        self.steps.append({"step": name, "screenshot": str(path), "shows": what, "layers": sorted(have.values()),
                           "user_layers_lost": lost})
        print(f"[{len(self.steps):2d}] {name}: {what}" + (f"  LOST {lost}" if lost else ""), flush=True)
        if lost:
            raise SystemExit(f"step {name}: the operator's layers {lost} were lost")

    def click_widget(self, code: str, double: bool = False) -> None:
        """Click the centre of the widget ``code`` evaluates to (in the agent); a radio button or a
        check box on its indicator (only the indicator and the label take a click)."""
        self.reveal(code)
        x, y, w, h = self.ask(f"result = rect({code})")
        kind = self.ask(f"result = {code}.metaObject().className()")
        if kind in ("QRadioButton", "QCheckBox"):
            self.d.click(x + 9, y + h // 2, double=double)
        else:
            self.d.click(x + w // 2, y + h // 2, double=double)

    def reveal(self, code: str) -> None:
        """Scroll (with the wheel, as a person) until the widget is inside its scroll area's view."""
        last, still = None, 0
        for _ in range(30):
            state = self.ask(f"result = scroll_state({code})")
            if state is None:
                return
            (vx, vy, vw, vh), (x, y, w, h), bar = state
            if y >= vy and y + h <= vy + vh:
                return
            still = still + 1 if state == last else 0
            if still >= 3:  # the wheel moves nothing: say where, rather than click beside the widget
                raise SystemExit(f"cannot scroll {code} into view: it is at y {y}–{y + h}, its scroll area's view "
                                 f"at y {vy}–{vy + vh} and the wheel does not move it")
            last = state
            # over the scroll bar, as a person does over a form: the wheel over a field would change its value
            wx, wy = (bar[0] + bar[2] // 2, bar[1] + bar[3] // 2) if bar else (vx + vw // 2, vy + vh // 2)
            self.d.wheel(wx, wy, -2 if y + h > vy + vh else 2)

    def menu(self, *path: str) -> None:
        """Open a menu of the main window's menu bar and choose an item (nested menus too)."""
        self.d.click(*self.ask(f"result = action_centre(iface.mainWindow().menuBar(), {path[0]!r})"))
        for item in path[1:]:
            self.d.click(*self.d.wait_for(f"m = open_menu(); result = action_centre(m, {item!r}) if m else None",
                                          timeout=30))  # a loaded machine opens menus slowly

    def choose(self, combo_code: str, text: str) -> None:
        """Open a combo box and click its item ``text`` (once more when the click missed it)."""
        taken = f"t = as_combo({combo_code}).currentText(); result = t == {text!r} or t.startswith({text!r})"
        self.click_widget(f"as_combo({combo_code})")
        self.d.click(*self.d.wait_for(f"result = popup_item_centre({combo_code}, {text!r})", timeout=10))
        time.sleep(0.3)
        if self.ask(taken):
            return
        # the click missed the item (a short popup near the screen's edge): as a person, by the keyboard
        if self.ask(f"result = as_combo({combo_code}).view().isVisible()"):
            self.d.key("Escape")
        self.click_widget(f"as_combo({combo_code})")
        time.sleep(0.5)
        self.d.type(text)
        self.d.key("Return")
        time.sleep(0.3)
        if not self.ask(taken):
            raise SystemExit(f"the combo box {combo_code} did not take {text!r}")
        self.numbers.setdefault("combo_by_keyboard", []).append(text)

    def fill(self, widget_code: str, text: str, offset_x: int | None = None) -> None:
        self.reveal(widget_code)
        x, y, w, h = self.ask(f"result = rect({widget_code})")
        self.d.fill(x + (offset_x if offset_x is not None else w // 2), y + h // 2, text)
        self.d.key("Tab")

    def on_screen(self, view: str, x: float, y: float) -> list[int]:
        """Where a scan pixel is on the screen; dragged into the view first when it is outside (a person
        pans to the point)."""
        sx, sy = self.ask(f"result = scan_to_screen({view}, {x}, {y})")
        vx, vy, vw, vh = self.ask(f"result = rect({view}.viewport())")
        if vx + 10 <= sx <= vx + vw - 10 and vy + 10 <= sy <= vy + vh - 10:
            return [sx, sy]
        cx, cy = vx + vw // 2, vy + vh // 2
        px, py = min(max(sx, vx + 10), vx + vw - 10), min(max(sy, vy + 10), vy + vh - 10)
        self.d.drag(px, py, cx - (sx - px), cy - (sy - py))  # what is at the edge towards the point, to the centre
        return self.ask(f"result = scan_to_screen({view}, {x}, {y})")

    def wait_task(self, timeout: float = 600) -> None:
        time.sleep(0.5)
        self.d.wait_for("result = dock().task is None", timeout=timeout)

    # --- 1. the plugin ----------------------------------------------------------------------
    def install(self) -> None:
        d = self.d
        x, y, w, _h = self.ask("result = rect(iface.mainWindow())")
        d.click(x + w // 2, y - 12, double=True)  # the title bar: maximise
        self.menu("Plugins", "Manage and Install Plugins…")
        d.wait_for("result = top('QgsPluginManager') is not None")
        d.click(*d.wait_for("result = item_centre(top('QgsPluginManager').findChild(QListWidget, "
                            "'mOptionsListWidget'), 'Install from ZIP')".replace(
                                "QListWidget", "__import__('qgis.PyQt.QtWidgets', fromlist=['x']).QListWidget")))
        zip_widget = "top('QgsPluginManager').findChild(__import__('qgis.gui', fromlist=['x']).QgsFileWidget, " \
                     "'mZipFileWidget')"
        self.fill(zip_widget, str(ZIP), offset_x=100)
        self.click_widget("top('QgsPluginManager').findChild(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                          ".QPushButton, 'buttonInstallFromZip')")
        d.wait_for("result = top('QMessageBox') is not None", timeout=30)
        d.click(*self.ask("result = centre([b for b in top('QMessageBox').buttons() if b.text().replace('&', '') "
                          "== 'Yes'][0])"))
        d.wait_for("import qgis.utils; result = 'aerotri' in qgis.utils.active_plugins", timeout=60)
        time.sleep(1.5)
        self.step("01_installed_from_zip", "Plugins ▸ Manage and Install Plugins ▸ Install from ZIP: build/aerotri.zip "
                  "installed; the aerotri button is on the toolbar")
        self.click_widget("[b for b in top('QgsPluginManager').findChildren(__import__('qgis.PyQt.QtWidgets', "
                          "fromlist=['x']).QPushButton) if b.text().replace('&', '') == 'Close'][0]")

    # --- 2. the operator's layers -------------------------------------------------------------
    def add_layers(self) -> None:
        d = self.d
        for path, name in ((self.work / "ground_control.geojson", "ground_control"), (self.work / "dem.tif", "dem")):
            keys = "ctrl+shift+v" if path.suffix == ".geojson" else "ctrl+shift+r"
            d.click(800, 500)  # the map canvas has the focus
            d.key(keys)
            dlg = "top('QgsDataSourceManagerDialog')"
            d.wait_for(f"result = {dlg} is not None", timeout=30)
            time.sleep(1)
            page = "vector" if path.suffix == ".geojson" else "raster"
            edit = (f"[w for w in {dlg}.findChildren(__import__('qgis.gui', fromlist=['x']).QgsFileWidget) "
                    f"if w.isVisible()][0]")
            self.fill(edit, str(path), offset_x=100)
            self.click_widget(f"[b for b in {dlg}.findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                              f".QPushButton) if b.isVisible() and b.text().replace('&', '') == 'Add'][0]")
            d.wait_for(f"result = any(n == {name!r} for n in layers().values())", timeout=30)
            self.click_widget(f"[b for b in {dlg}.findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                              f".QPushButton) if b.isVisible() and b.text().replace('&', '') == 'Close'][0]")
            time.sleep(0.5)
            del page
        self.user_layers = {i: n for i, n in self.ask("result = layers()").items()}
        self.step("02_user_layers", "the operator's own layers: the surveyed ground control (GeoJSON) and the DEM "
                  "(Layer ▸ Add Layer); the map in EPSG:32616")

    # --- 3. a project from the scans -------------------------------------------------------------
    def assemble(self) -> None:
        d = self.d
        self.click_widget("[w for w in iface.mainWindow().findChildren(__import__('qgis.PyQt.QtWidgets', "
                          "fromlist=['x']).QToolButton) if w.defaultAction() is not None and "
                          "w.defaultAction().objectName() == 'aerotriRunAction' and w.isVisible()][0]")
        dlg = "plugin().dialog"
        d.wait_for(f"result = {dlg} is not None and {dlg}.isVisible()")
        time.sleep(1.5)  # the window manager places the new window
        self.click_widget(f"{dlg}.mode_scans")
        d.wait_for(f"result = {dlg}.mode_scans.isChecked() and {dlg}.scans_form.isVisible()", timeout=10)
        time.sleep(0.5)
        form = f"{dlg}.scans_form"
        self.fill(f"{form}.folder", str(self.work / "scans"), offset_x=100)
        cert = (self.work / "calibration" / "certificate.txt").read_text(encoding="utf-8")
        focal = cert.split("focal length: ")[1].split(" mm")[0]
        ppx = cert.split("x = ")[1].split(" mm")[0]
        ppy = cert.split("y = ")[1].split(" mm")[0]
        self.fill(f"{form}.focal", focal)
        self.fill(f"{form}.ppx", ppx)
        self.fill(f"{form}.ppy", ppy)
        self.fill(f"{form}.fiducials", str(self.work / "calibration" / "fiducials_mm.csv"), offset_x=100)
        self.fill(f"{form}.distortion", str(self.work / "calibration" / "distortion.csv"), offset_x=100)
        self.fill(f"{form}.index", str(self.work / "flight_index.csv"), offset_x=100)
        self.fill(f"{form}.ground", "220")
        self.fill(f"{form}.name", "Archive roll 7")
        self.choose(f"{form}.method", "bundle")
        # the CRS: the project's (EPSG:32616 since the first layer) from the selector's list
        self.choose(f"{form}.crs.findChild(__import__('qgis.PyQt.QtWidgets', fromlist=['x']).QComboBox)",
                    "Project CRS")
        self.fill(f"{form}.save_path", str(self.work / "project.toml"), offset_x=100)
        self.step("03_assemble_from_scans", "the dialog: Assemble a new project from a folder of scans — the scans "
                  "folder (4 scans found), the certificate's focal length, principal point, fiducials and distortion, "
                  "the flight index, the CRS; no table")
        self.click_widget(f"{dlg}.save_button")
        d.wait_for(f"result = __import__('os').path.isfile({str(self.work / 'project.toml')!r})", timeout=30)
        self.click_widget(f"{dlg}.measure_button")
        d.wait_for("result = dock() is not None and dock().isVisible() and dock().project_path is not None")
        time.sleep(1)
        self.numbers["project_toml"] = (self.work / "project.toml").read_text(encoding="utf-8")
        self.step("04_measure_in_comparator", "Save project (project.toml by the core's aerotri new), then Measure "
                  "in the comparator: the dock opens with the project's four scans")
        self.click_widget(f"[b for b in {dlg}.buttons.buttons() if b.text().replace('&', '') == 'Close'][0]")

    # --- 4. the dock at 400 px -------------------------------------------------------------------
    def dock_at_400(self) -> None:
        x, y, w, h = self.ask("result = rect(dock())")
        screen_w = self.d.size[0]
        self.d.drag(x - 3, y + h // 2, screen_w - 400 - 3, y + h // 2)  # the splitter between the map and the dock
        time.sleep(1)
        width = self.ask("result = dock().width()")
        self.numbers["dock_width_px"] = width
        self.step("05_docked_400px", f"the comparator docked at the right, dragged to {width} px: the views stacked, "
                  "the magnifier and the task menu below")

    # --- 5, 6. fiducials and ties ------------------------------------------------------------------------
    def open_panel(self, key: str) -> None:
        if self.ask(f"result = dock().stack.currentPanel() is dock().panel({key!r})"):
            return
        if not self.ask("result = dock().stack.currentPanel() is dock().menu"):
            self.click_widget("[b for b in dock().stack.findChildren(__import__('qgis.PyQt.QtWidgets', "
                              "fromlist=['x']).QToolButton) if b.isVisible()][0]")  # the back arrow
            time.sleep(0.5)
        self.click_widget(f"dock().menu.buttons[{key!r}]")
        time.sleep(0.5)

    def fiducials(self) -> None:
        """The template learned from one click: mark 5 chosen, *Learn from a click*, the mark zoomed
        in with the wheel on 1001 and clicked once; the core learns the template there and detects
        every scan's marks with it."""
        panel = "dock().panel('fiducials')"
        self.open_panel("fiducials")
        self.fill(f"{panel}.mark_size", str(MARK_MM))
        self.choose(f"{panel}.mark_combo", LEARN_MARK)
        self.click_widget(f"{panel}.reclick_button")
        if self.ask(f"result = {panel}.reclick_mark") != ["", LEARN_MARK]:
            raise SystemExit("Learn from a click: the panel does not wait for a click on mark " + LEARN_MARK)
        with open(self.work / "truth" / "truth_fiducials_px.csv", newline="", encoding="utf-8") as fh:
            truth = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(fh)}
        view = "dock().view_of('1001')"
        x, y = truth[("1001", LEARN_MARK)]
        for _ in range(ZOOM_STEPS):  # zoom in on the mark with the wheel, the cursor kept on it
            self.d.wheel(*self.on_screen(view, x, y), 1)
            time.sleep(0.2)
        self.d.click(*self.on_screen(view, x, y))
        self.wait_task()
        learned = self.ask("t = dock().session.clicked_template; result = None if t is None else "
                           "[t.kind, t.marks, t.source, t.photo, float(t.score)]")
        result = self.ask("r = dock().session.fiducial_result; result = None if r is None else "
                          "[sum(len(p.marks) for p in r.photos), len(r.flagged), [p.orientation for p in r.photos], "
                          "[(p.photo, m.mark, m.x_px, m.y_px) for p in r.photos for m in p.marks]]")
        if learned is None or result is None:
            raise SystemExit("fiducials: " + self.ask("result = dock().status.text()"))
        errors = [((mx - truth[(p, m)][0]) ** 2 + (my - truth[(p, m)][1]) ** 2) ** 0.5 for p, m, mx, my in result[3]]
        self.numbers["fiducials"] = {"learned": {"kind": learned[0], "marks": learned[1], "source": learned[2],
                                                 "photo": learned[3], "agreement": learned[4]},
                                     "marks": result[0], "flagged": result[1], "orientations": result[2],
                                     "max_error_px": max(errors)}
        self.step("06_template_learned", f"Learn from a click: mark {LEARN_MARK} clicked once on 1001 (zoomed in with "
                  f"the wheel); the core learned the {learned[0]} marks' template there (agreement {learned[4]:.2f}, "
                  f"shown beside the button) and found {result[0]} marks on 4 scans (orientations "
                  f"{', '.join(result[2])}), at most {max(errors):.2f} px from the truth; {result[1]} flagged")
        self.click_widget("[b for b in dock().findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                          ".QToolButton) if b.defaultAction() is dock().fit_action][0]")  # Fit: whole scans again
        # at 300 µm per pixel the solve's gate ([adjustment] interior_tolerance_um = 30 µm) is 0.1 px: the
        # learned marks (up to 0.1 px off) fail it on some scan, as a first session found; the certificate's
        # shape (a cross of 4.8 mm) drawn by the core fits the sample's marks closer: detected again with it
        self.choose(f"{panel}.template_combo", "cross")
        self.click_widget(f"{panel}.detect_button")
        self.wait_task()
        again = self.ask("r = dock().session.fiducial_result; result = None if r is None else "
                         "[(p.photo, m.mark, m.x_px, m.y_px) for p in r.photos for m in p.marks]")
        if again is None:
            raise SystemExit("fiducials (cross): " + self.ask("result = dock().status.text()"))
        errors = [((mx - truth[(p, m)][0]) ** 2 + (my - truth[(p, m)][1]) ** 2) ** 0.5 for p, m, mx, my in again]
        self.numbers["fiducials"]["cross_max_error_px"] = max(errors)
        self.click_widget(f"{panel}.accept_button")
        time.sleep(1)
        self.numbers["fiducials"]["status"] = self.ask("result = dock().status.text()")
        self.step("07_fiducials_accepted", f"Template cross (the certificate's shape), Detect fiducials again: at most "
                  f"{max(errors):.2f} px from the truth; Accept and write: fiducials.csv written, the status says so")

    def ties(self) -> None:
        self.open_panel("ties")
        self.click_widget("dock().panel('ties').match_button")
        self.wait_task()
        result = self.ask("r = dock().session.tie_result; result = None if r is None else "
                          "[len(r.points), min(r.per_model.values())]")
        if result is None:
            raise SystemExit("ties: " + self.ask("result = dock().status.text()"))
        self.numbers["ties"] = {"points": result[0], "min_per_model": result[1]}
        self.step("08_ties", f"Match tie points: {result[0]} tie points, at least {result[1]} per model, drawn green")

    # --- 7. control ----------------------------------------------------------------------------------------
    def control(self) -> None:
        panel = "dock().panel('control')"
        self.open_panel("control")
        self.choose(f"{panel}.layer_combo", "ground_control")
        time.sleep(0.5)
        with open(self.work / "truth" / "truth_image_points_px.csv", newline="", encoding="utf-8") as fh:
            truth = {(r["photo"], r["point"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(fh)}
        clicks = {}
        for k, point in enumerate(CONTROL):
            photo = next(p for p in ("1001", "1002", "1003", "1004") if (p, point) in truth)
            self.choose(f"{panel}.known", f"{point} (from")
            self.d.wait_for(f"result = {panel}.point_edit.text() == {point!r}", timeout=10)
            self.click_widget(f"{panel}.measure_button")
            if not self.ask(f"result = {panel}.measure_button.isChecked()"):
                raise SystemExit(f"point {point}: Measure is not pressed after the click")
            view = f"dock().view_of({photo!r})"
            if not self.ask(f"result = {view} is not None"):  # show the photo in the first view
                self.choose("dock().views[0].parentWidget().findChild(__import__('qgis.PyQt.QtWidgets', "
                            "fromlist=['x']).QComboBox)", photo)
                time.sleep(0.5)
            x, y = truth[(photo, point)]
            for _ in range(ZOOM_STEPS):  # zoom in on the point with the wheel, the cursor kept on it (it drifts)
                self.d.wheel(*self.on_screen(view, x, y), 1)
                time.sleep(0.2)
            sx, sy = self.on_screen(view, x, y)
            self.d.click(sx, sy)
            self.wait_task()
            if not self.ask(f"result = {photo!r} in dock().session.observations.get({point!r}, {{}})"):
                self.d.shot(f"zz_point_{point}_not_measured", "debug")
                raise SystemExit(f"point {point}: the click on {photo} measured nothing: "
                                 + self.ask("result = dock().status.text()"))
            obs = self.ask(f"result = dock().session.observations.get({point!r}, {{}})")
            clicks[point] = {"photo": photo, "clicked_px": obs.get(photo), "truth_px": [x, y],
                             "matched": {p: xy for p, xy in obs.items() if p != photo}}
            if k == 0:
                self.step("09_control_clicked", f"control point {point} chosen from the survey layer (E, N, H filled), "
                          f"Measure, zoomed in with the wheel and clicked once on {photo}: predicted and matched on "
                          f"{', '.join(sorted(clicks[point]['matched'])) or 'no other photo'}")
            self.click_widget(f"{panel}.save_button")
            time.sleep(0.8)
            self.click_widget("[b for b in dock().findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                              ".QToolButton) if b.defaultAction() is dock().fit_action][0]")  # Fit: whole scans again
        self.numbers["control"] = clicks
        self.numbers["control_status"] = self.ask("result = dock().status.text()")
        self.step("10_control_saved", f"{len(CONTROL)} points saved to the project (image_points.csv and "
                  "control.csv, each with a backup named in the status line); the project's control drawn as squares")

    # --- 8. solve in the dock ---------------------------------------------------------------------------------
    def solve_in_dock(self) -> None:
        self.open_panel("solution")
        self.choose("dock().panel('solution').method_combo", "bundle")
        self.click_widget("dock().panel('solution').solve_button")
        self.wait_task()
        s = self.ask("s = dock().session.summary; result = None if s is None else [s.method, s.sigma0, "
                     "s.redundancy, s.check_n, list(s.check_rmse_m), s.flagged, s.observations, "
                     "dock().session.exaggeration]")
        if s is None:
            raise SystemExit("solve: " + self.ask("result = dock().status.text()"))
        self.numbers["dock_solve"] = dict(zip(["method", "sigma0", "redundancy", "check_n", "check_rmse_m", "flagged",
                                                "observations", "exaggeration"], s))
        self.step("11_solved_in_dock", f"Solve (bundle) in the dock: σ0 {s[1]:.2f}, redundancy {s[2]}, check RMSE "
                  f"E, N, H {', '.join(f'{v:.3f}' for v in s[4])} m; residual vectors ×{s[7]:g}; the table sorted by "
                  "the residual")

    # --- 9. the dialog's run --------------------------------------------------------------------------------
    def run_dialog(self) -> None:
        d = self.d
        self.click_widget("[w for w in iface.mainWindow().findChildren(__import__('qgis.PyQt.QtWidgets', "
                          "fromlist=['x']).QToolButton) if w.defaultAction() is not None and "
                          "w.defaultAction().objectName() == 'aerotriRunAction' and w.isVisible()][0]")
        dlg = "plugin().dialog"
        d.wait_for(f"result = {dlg}.isVisible()")
        time.sleep(1.0)
        self.click_widget(f"{dlg}.mode_open")
        d.wait_for(f"result = {dlg}.mode_open.isChecked()", timeout=10)
        offered = self.ask(f"result = {dlg}.project_file.filePath()")
        self.numbers["dialog_offered_project"] = offered
        self.fill(f"{dlg}.output_dir", str(self.work / "run"), offset_x=100)
        self.click_widget(f"{dlg}.run_button")
        d.wait_for(f"result = not {dlg}.controller.is_running() and {dlg}.status.text().startswith(('done', "
                   "'failed'))", timeout=600)
        status = self.ask(f"result = {dlg}.status.text()")
        self.numbers["dialog_run"] = status
        if not status.startswith("done"):
            raise SystemExit("run: " + status)
        self.step("12_dialog_run", f"the dialog: the project offered ({offered}), Run: {status}")
        self.click_widget(f"[b for b in {dlg}.buttons.buttons() if b.text().replace('&', '') == 'Close'][0]")
        time.sleep(0.5)
        self.step("13_results_on_the_map", "the results group on the map (ground points by type, camera stations, "
                  "residual vectors, footprints) beside the operator's layers")

    # --- 10. orthorectify from the toolbox -----------------------------------------------------------------------
    def orthorectify(self) -> None:
        d = self.d
        d.click(800, 500)
        d.key("ctrl+alt+t")  # the Processing toolbox
        box = "[w for w in iface.mainWindow().findChildren(__import__('qgis.gui', fromlist=['x']).QgsFilterLineEdit) " \
              "if w.isVisible() and w.window() is iface.mainWindow() and 'Search' in w.placeholderText()][0]"
        d.wait_for(f"result = bool({box})".replace("[0]", ""), timeout=30)
        self.fill(box, "orthorectify")
        tree = "[w for w in iface.mainWindow().findChildren(__import__('qgis.gui', fromlist=['x']).QgsProcessingToolboxTreeView) if w.isVisible()][0]"  # noqa: E501
        d.click(*d.wait_for(f"v = {tree}; m = v.model(); ix = [m.index(r, 0, p) for p in "
                            "[m.index(0, 0), m.index(0, 0, m.index(0, 0))] for r in range(m.rowCount(p))]; "
                            "hits = [i for i in ix if 'Orthorectify' in str(i.data())]; "
                            "result = (lambda r: [v.viewport().mapToGlobal(r.center()).x(), "
                            "v.viewport().mapToGlobal(r.center()).y()])(v.visualRect(hits[0])) if hits else None",
                            timeout=30), double=True)
        dlg = "top('AlgorithmDialog')"
        d.wait_for(f"result = {dlg} is not None", timeout=30)
        time.sleep(2)
        wrappers = f"{dlg}.mainWidget().wrappers"
        offered = self.ask(f"w = {wrappers}; result = [w['PROJECT'].parameterValue(), w['SOLUTION'].parameterValue()]")
        self.numbers["ortho_offered"] = offered
        self.choose(f"{wrappers}['DEM'].wrappedWidget()", "dem")
        self.fill(f"{wrappers}['GSD'].wrappedWidget()", "2")
        self.fill(f"{wrappers}['DEFLATE_LEVEL'].wrappedWidget()", "6")  # GDAL's usual level, not the default 1
        self.step("14_orthorectify_dialog", f"Processing toolbox ▸ aerotri ▸ Orthorectify: PROJECT and SOLUTION "
                  f"offered ({offered[0]}, {offered[1]}); the operator's DEM chosen, GSD 2 m, DEFLATE level 6")
        self.click_widget(f"{dlg}.runButton()")
        d.wait_for("result = any(n == 'orthophoto mosaic' for n in layers().values())", timeout=900)
        time.sleep(2)
        report = json.loads((self.work / "ortho" / "ortho.json").read_text(encoding="utf-8"))
        self.numbers["ortho_compression"] = report["compression"]
        if report["compression"] != {"method": "deflate", "jpeg_quality": None, "deflate_level": 6}:
            raise SystemExit(f"the DEFLATE level typed in the dialog did not reach the run: {report['compression']}")
        self.step("15_orthorectified", "the algorithm's log; the mosaic and the seamlines loaded into the group "
                  "'Archive roll 7: orthophotos', styled (no stretch, outlines)")
        self.click_widget(f"[b for b in {dlg}.findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                          ".QPushButton) if b.isVisible() and b.text().replace('&', '') == 'Close'][0]")
        time.sleep(1)
        self.numbers["tree_after_ortho"] = self.ask("result = tree()")
        self.step("16_mosaic_on_the_map", "the mosaic with its seamlines over the results, the operator's layers "
                  "where they were")

    # --- 11. a point's type edited, solved again -----------------------------------------------------------
    def edit_and_solve_again(self) -> None:
        d = self.d
        for _ in range(3):  # open the groups above 'ground points' (QGIS had collapsed the results' group)
            group = self.ask("result = collapsed_ancestor('ground points')")
            if group is None:
                break
            self.numbers.setdefault("expanded_collapsed_groups", []).append(
                {"group": group, "row": self.ask(f"result = layer_node_rect({group!r})")})
            d.click(*self.ask(f"result = layer_node_centre({group!r}, 'arrow')"))  # its ▸ arrow opens it
            time.sleep(0.5)

        def active():
            return self.ask("result = iface.activeLayer().name() if iface.activeLayer() else None")

        for _ in range(3):  # the panel may still scroll after the groups open: its row asked for again
            at = self.ask("result = layer_node_centre('ground points')")
            if at is None:
                raise SystemExit("the row of 'ground points' does not show in the Layers panel after its groups "
                                 f"were opened: {self.ask('result = tree()')}; "
                                 f"{self.ask('result = layer_node_rect(' + repr('ground points') + ')')}")
            d.click(*at)
            time.sleep(0.5)
            if active() == "ground points":
                break
        else:  # as an operator would: the results' group clicked, then ↓ to its first layer
            d.click(*self.ask("result = layer_node_centre('Archive roll 7')"))
            d.key("Down")
            if active() != "ground points":
                at = self.ask("result = layer_node_centre('ground points')")
                probe = self.ask(f"result = under({at[0]}, {at[1]})") if at else None
                window = subprocess.run(["xdotool", "getactivewindow", "getwindowname"], capture_output=True,
                                        text=True, env=d.env).stdout.strip()
                self.numbers["click_not_taken"] = {"row": at, "under": probe, "x_active_window": window}
                raise SystemExit(f"the click on 'ground points' in the Layers panel did not select it: the row at "
                                 f"{at}; there: {probe}; X's active window {window!r}")
            self.numbers["ground_points_selected_by_key"] = True
        d.key("F6")
        table = "top('QgsAttributeTableDialog')"
        d.wait_for(f"result = {table} is not None", timeout=30)
        time.sleep(1)
        tool = f"[b for b in {table}.findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x']).QToolButton) " \
               "if b.isVisible() and b.defaultAction() is not None and b.defaultAction().objectName() == '{}'][0]"
        self.click_widget(tool.format("mActionToggleEditing"))
        view = "widgets('QgsAttributeTableView')[0]"
        cell = self.ask(f"""
v = {view}
m = v.model()
col_type = [c for c in range(m.columnCount()) if m.headerData(c, 1) == 'type'][0]
col_point = [c for c in range(m.columnCount()) if m.headerData(c, 1) == 'point'][0]
row = [r for r in range(m.rowCount()) if str(m.index(r, col_point).data()) == {MADE_CHECK!r}][0]
ix = m.index(row, col_type)
v.scrollTo(ix)
r = v.visualRect(ix)
p = v.viewport().mapToGlobal(r.center())
result = [p.x(), p.y()]
""")
        d.click(*cell, double=True)  # the cell's editor: the list of types (a value map, not free text)
        d.wait_for("result = open_list_item_centre('CHECK')", timeout=10)
        d.key("C")  # the list jumps to CHECK
        d.key("Return")  # chosen
        time.sleep(0.3)
        d.click(*self.ask(f"""
v = {view}
m = v.model()
c = [c for c in range(m.columnCount()) if m.headerData(c, 1) == 'point'][0]
ix = m.index(0, c)
r = v.visualRect(ix)
p = v.viewport().mapToGlobal(r.center())
result = [p.x(), p.y()]
"""))  # another cell: the edit is committed to the layer's edit buffer
        points = "[l for l in __import__('qgis.core', fromlist=['x']).QgsProject.instance().mapLayers().values() " \
                 "if l.name() == 'ground points'][0]"
        got = self.ask(f"result = [f['type'] for f in {points}.getFeatures() if f['point'] == {MADE_CHECK!r}][0]")
        if got != "CHECK":
            raise SystemExit(f"the attribute table edit did not take: point {MADE_CHECK} is {got}")
        self.step("17_check_point_edited", f"the attribute table of 'ground points': point {MADE_CHECK}'s type "
                  "XYZ → CHECK, chosen from the list (a value map, not free text)")
        self.click_widget(tool.format("mActionSaveEdits"))
        time.sleep(0.5)
        self.click_widget(tool.format("mActionToggleEditing"))
        time.sleep(0.5)
        if self.ask(f"result = {points}.isEditable() or {points}.isModified()"):
            raise SystemExit("the edits of 'ground points' were not saved")
        x, y, w, _h = self.ask(f"result = rect({table})")
        d.click(x + w - 10, y - 12)  # the table window's close button (the window manager's frame)
        time.sleep(0.5)
        self.click_widget("[w for w in iface.mainWindow().findChildren(__import__('qgis.PyQt.QtWidgets', "
                          "fromlist=['x']).QToolButton) if w.defaultAction() is not None and "
                          "w.defaultAction().objectName() == 'aerotriRunAction' and w.isVisible()][0]")
        dlg = "plugin().dialog"
        d.wait_for(f"result = {dlg}.isVisible()")
        self.click_widget(f"{dlg}.solve_again_button")
        d.wait_for(f"result = not {dlg}.controller.is_running() and {dlg}.status.text().startswith(('done', "
                   "'failed'))", timeout=600)
        status = self.ask(f"result = {dlg}.status.text()")
        summary = self.ask(f"result = {dlg}.summary.text()")
        self.numbers["solve_again"] = {"status": status, "summary": summary}
        if not status.startswith("done"):
            raise SystemExit("solve again: " + status)
        with open(self.work / "control.csv", newline="", encoding="utf-8") as fh:
            written = {r["point"]: r["type"] for r in csv.DictReader(fh)}
        if written.get(MADE_CHECK) != "CHECK":
            raise SystemExit(f"Solve again did not write the edit: control.csv has {MADE_CHECK} as "
                             f"{written.get(MADE_CHECK)}")
        self.numbers["solve_again"]["control_csv"] = written
        self.numbers["solve_again"]["backups"] = sorted(p.name for p in self.work.glob("control.csv.bak-*"))
        self.step("18_solved_again", f"Solve again: the edit written into control.csv (with a backup), solved; "
                  f"{status}")
        self.click_widget(f"[b for b in {dlg}.buttons.buttons() if b.text().replace('&', '') == 'Close'][0]")
        time.sleep(0.5)
        self.numbers["tree_after_solve_again"] = tree = self.ask("result = tree()")
        if not any(line.endswith("Archive roll 7: orthophotos") for line in tree):
            raise SystemExit(f"Solve again renamed or removed the orthophotos' group: {tree}")
        self.step("19_after_solve_again", "the map after Solve again: the results replaced in place, the orthophotos' "
                  "group and the operator's layers untouched")

    # --- 12. save, quit, reopen ---------------------------------------------------------------------------------
    def save_and_reopen(self) -> None:
        d = self.d
        qgz = self.work / "session.qgz"
        d.click(800, 500)
        d.key("ctrl+s")
        dlg = "[w for w in __import__('qgis.PyQt.QtWidgets', fromlist=['x']).QApplication.topLevelWidgets() " \
              "if w.isVisible() and w.metaObject().className() == 'QFileDialog']"
        d.wait_for(f"result = bool({dlg})", timeout=30)
        time.sleep(1)
        d.key("ctrl+a")
        d.type(str(qgz))
        d.key("Return")
        d.wait_for(f"result = __import__('os').path.isfile({str(qgz)!r})", timeout=60)
        time.sleep(1)
        before = {"layers": sorted(self.ask("result = layers()").values()), "tree": self.ask("result = tree()")}
        self.step("20_saved", f"Project ▸ Save: {qgz.name}")
        self.menu("Project", "Exit QGIS")
        time.sleep(5)
        if d.procs["qgis"].poll() is None and self.ask("result = top('QMessageBox') is not None", timeout=20):
            # QGIS takes layers under /tmp for temporary ones and asks before closing: the operator says Yes
            self.numbers["on_exit"] = self.ask("result = top('QMessageBox').text()")
            self.d.shot("20b_on_exit", f"Exit QGIS: QGIS asks: {self.numbers['on_exit']} — Yes")
            d.click(*self.ask("result = centre([b for b in top('QMessageBox').buttons() "
                              "if b.text().replace('&', '') == 'Yes'][0])"))
        code = d.stop_qgis(timeout=120)
        self.numbers["qgis_exit_code"] = code
        d.start_qgis(str(qgz), agent=HERE / "agent.py")
        x, y, w, _h = self.ask("result = rect(iface.mainWindow())")
        if w < d.size[0] - 10:
            d.click(x + w // 2, y - 12, double=True)
        time.sleep(3)
        after = {"layers": sorted(self.ask("result = layers()").values()), "tree": self.ask("result = tree()")}
        self.numbers["reopened"] = {"before": before, "after": after}
        self.numbers["reopened"]["crs"] = self.ask(
            "result = {l.name(): [l.crs().authid(), l.isValid()] for l in "
            "__import__('qgis.core', fromlist=['x']).QgsProject.instance().mapLayers().values()}")
        self.numbers["reopened"]["project_crs"] = self.ask("result = __import__('qgis.core', fromlist=['x'])"
                                                           ".QgsProject.instance().crs().authid()")
        bad = {n: c for n, c in self.numbers["reopened"]["crs"].items() if c[1] is False or
               (c[0] not in ("EPSG:32616", "") and n not in ("dem", "ground_control"))}
        if bad:
            raise SystemExit(f"reopened: layers without their CRS or invalid: {bad}")
        # the user's layers by id (the project file keeps the ids)
        have = self.ask("result = layers()")
        lost = {i: n for i, n in self.user_layers.items() if i not in have}
        if lost:
            raise SystemExit(f"reopened: the operator's layers {lost} were lost")
        self.step("21_reopened_fresh_qgis", "a fresh QGIS opened with session.qgz: every layer back where it was, "
                  "the results drawn in their CRS")
        self.click_widget("[w for w in iface.mainWindow().findChildren(__import__('qgis.PyQt.QtWidgets', "
                          "fromlist=['x']).QToolButton) if w.defaultAction() is not None and "
                          "w.defaultAction().objectName() == 'aerotriRunAction' and w.isVisible()][0]")
        d.wait_for("result = plugin().dialog is not None and plugin().dialog.isVisible()")
        offered = self.ask("result = plugin().dialog.project_file.filePath()")
        self.numbers["reopened"]["dialog_offers"] = offered
        self.step("22_reopened_dialog_offers_project", f"the dialog of the fresh QGIS offers the project again: "
                  f"{offered}")

    # --- 13. automatic control reviewed in the dock ---------------------------------------------------------------
    def start_auto_control(self) -> None:
        """Another person's step, on the command line while the session runs: a rendered block with a
        reference orthophoto (a fifth of its ground changed) and ``aerotri measure control``."""
        block = self.out / "auto" / "block"
        (self.out / "auto").mkdir(parents=True, exist_ok=True)
        if self.auto_from is not None:  # made before (the same two commands): copied, nothing to run
            shutil.copytree(self.auto_from, block)
            self.auto_prep = (subprocess.Popen(["true"]), open(self.out / "auto" / "prepare.log", "w"), block)
            return
        python = REPO / ".venv" / "bin" / "python"
        script = (f"set -e; {python} -m aerotri_core simulate --out {block} --photos 5 --scale 5000 --noise-um 3 "
                  f"--seed 11 --control none --n-check 6 --render --scan-resolution-um 200 --reference; "
                  f"{python} -m aerotri_core measure control {block}/project.toml --reference {block}/reference.tif "
                  f"--dem {block}/reference_dem.tif --reference-sigma-m 0.3 --dem-sigma-m 1.0 --quiet")
        env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin", "PROJ_DATA": "/usr/share/proj", "HOME": str(self.home)}
        log = open(self.out / "auto" / "prepare.log", "w", encoding="utf-8")  # noqa: SIM115 - closed in review
        self.auto_prep = (subprocess.Popen(["bash", "-c", script], env=env, stdout=log, stderr=subprocess.STDOUT),
                          log, block)

    def review_auto_control(self) -> None:
        d = self.d
        proc, log, block = self.auto_prep
        if proc.wait(timeout=1800) != 0:
            raise SystemExit("measure control on the rendered block failed: see auto/prepare.log")
        log.close()
        project = block / "project.toml"
        if self.ask("result = plugin().dialog is not None and plugin().dialog.isVisible()"):
            self.click_widget("[b for b in plugin().dialog.buttons.buttons() "
                              "if b.text().replace('&', '') == 'Close'][0]")
        # the reopened QGIS gives the docks of the right column equal heights: the comparator's task menu shows
        # one row; as a person makes room, the Processing Toolbox (used, done with) is closed by its × button
        toolbox = ("[w for w in iface.mainWindow().findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                   ".QDockWidget) if w.windowTitle() == 'Processing Toolbox' and w.isVisible()]")
        if self.ask(f"result = bool({toolbox})"):
            d.click(*self.ask(f"result = centre({toolbox}[0].findChild(__import__('qgis.PyQt.QtWidgets', "
                              "fromlist=['x']).QAbstractButton, 'qt_dockwidget_closebutton'))"))
            time.sleep(0.5)
            self.numbers["toolbox_closed_for_room"] = not self.ask(f"result = bool({toolbox})")
        self.menu("Plugins", "aerotri")  # the submenu: its item from the action's own menu
        d.click(*d.wait_for("ws = [w for w in plugin().comparator_action.associatedWidgets() if w.isVisible()]; "
                            "result = action_centre(ws[0], 'Comparator (measure on the scans)…') if ws else None",
                            timeout=30))
        d.wait_for("result = dock() is not None and dock().isVisible()")
        self.click_widget("[b for b in dock().findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                          ".QToolButton) if b.defaultAction() is dock().open_action][0]")
        d.wait_for("result = top('QFileDialog') is not None", timeout=30)
        time.sleep(1)
        d.key("ctrl+a")
        d.type(str(project))
        d.key("Return")
        d.wait_for(f"result = dock().project_path == {str(project.resolve())!r}", timeout=60)
        panel = "dock().panel('auto_control')"
        self.open_panel("auto_control")
        self.click_widget(f"{panel}.auto_read_button")
        self.wait_task()
        rows = self.ask("result = [[r.point, r.state, r.photos, r.reason] for r in dock().session.auto_rows()]")
        if not rows:
            raise SystemExit("automatic control: none read — " + self.ask("result = dock().status.text()"))
        rejected = [r for r in rows if r[1] == "rejected"]
        in_use = [r for r in rows if r[1] == "in use"]
        self.numbers["auto_control"] = {"read": len(rows), "in_use": len(in_use), "rejected": len(rejected),
                                        "reasons": sorted({r[3] for r in rejected})[:3]}
        self.step("23_auto_control_read", f"Open project… (the file dialog) → a block georeferenced by aerotri measure "
                  f"control; 4 · Automatic control, Read: {len(rows)} points, {len(in_use)} in use, "
                  f"{len(rejected)} rejected by the core (in red, with its reason)")

        def select(point: str) -> None:
            time.sleep(0.5)  # the list refilled after the last verdict
            d.click(*self.ask(f"result = table_row_centre(dock().auto_table, {point!r})"))
            d.wait_for(f"result = {panel}.selected() == [{point!r}]", timeout=10)

        plan = []
        if rejected:
            plan.append((rejected[0][0], "auto_accept_button", "1"))
        plan.append((in_use[0][0], "auto_reject_button", "0"))
        for point, button, use in plan:
            select(point)
            self.click_widget(f"{panel}.{button}")
            self.wait_task()
        moved = in_use[1]
        select(moved[0])
        self.click_widget(f"{panel}.auto_move_button")
        photo = moved[2][0]
        if not self.ask(f"result = dock().view_of({photo!r}) is not None"):
            self.choose("dock().views[0].parentWidget().findChild(__import__('qgis.PyQt.QtWidgets', "
                        "fromlist=['x']).QComboBox)", photo)
            time.sleep(0.5)
        x, y = self.ask(f"result = list(next(p for p in dock().session.auto_control if p.point == {moved[0]!r})"
                        f".observations[{photo!r}].xy_px)")
        view = f"dock().view_of({photo!r})"
        x += 1.0  # the person puts it one scan pixel to the right of where the core had it
        for _ in range(ZOOM_STEPS):
            self.d.wheel(*self.on_screen(view, x, y), 1)
            time.sleep(0.2)
        self.d.click(*self.on_screen(view, x, y))
        self.wait_task()
        with open(block / "control.csv", newline="", encoding="utf-8") as fh:
            control = {r["point"]: r for r in csv.DictReader(fh)}
        with open(block / "image_points.csv", newline="", encoding="utf-8") as fh:
            images = [r for r in csv.DictReader(fh)]
        checked = {}
        for point, _button, use in [*plan, (moved[0], "", "1")]:
            row = control[point]
            checked[point] = [row.get("source"), row.get("use")]
            if (row.get("source"), row.get("use")) != ("manual", use):
                raise SystemExit(f"automatic control: point {point} is {checked[point]} in control.csv, "
                                 f"not manual/{use}")
        at = next(r for r in images if r["point"] == moved[0] and r["photo"] == photo)
        self.numbers["auto_control"].update(decided=checked, moved={"point": moved[0], "photo": photo,
                                                                    "clicked": [float(at["x"]), float(at["y"])],
                                                                    "aimed": [x, y]})
        self.click_widget("[b for b in dock().findChildren(__import__('qgis.PyQt.QtWidgets', fromlist=['x'])"
                          ".QToolButton) if b.defaultAction() is dock().fit_action][0]")
        time.sleep(0.5)
        self.step("24_auto_control_decided", "accepted " + (f"{rejected[0][0]} (the core had rejected it), " if rejected
                                                           else "") +
                  f"rejected {in_use[0][0]}, moved {moved[0]} on {photo} (clicked {float(at['x']) - x:+.2f}, "
                  f"{float(at['y']) - y:+.2f} px from where aimed): control.csv says manual for each; the list keeps "
                  "them in grey with the verdicts")

    # --- the whole session ----------------------------------------------------------------------------------
    def run(self) -> int:
        if self.out.exists():
            shutil.rmtree(self.out)
        self.out.mkdir(parents=True)
        self.home.mkdir()
        shutil.copytree(SAMPLE, self.work)
        d = self.d
        ok = False
        d.start_screen()
        try:
            self.start_auto_control()
            d.start_qgis(agent=HERE / "agent.py")
            stages = (self.install, self.add_layers, self.assemble, self.dock_at_400, self.fiducials, self.ties,
                      self.control, self.solve_in_dock, self.run_dialog, self.orthorectify,
                      self.edit_and_solve_again, self.save_and_reopen, self.review_auto_control)
            if self.only_auto_control:
                stages = (self.install, self.review_auto_control)
            for stage in stages:
                stage()
            ok = True
        except (SystemExit, Exception) as exc:  # noqa: BLE001 - the session's outcome, written below
            ok = False
            self.numbers["failure"] = f"{type(exc).__name__}: {exc}"
            try:
                self.d.shot("zz_failure", f"where the session stopped: {exc}")
            except Exception:  # noqa: BLE001
                pass
        finally:
            if ok or not self.keep:
                d.stop()
            else:
                (self.out / "pids.json").write_text(json.dumps({k: p.pid for k, p in d.procs.items()}),
                                                    encoding="utf-8")
        report = {"ok": ok, "steps": self.steps, "numbers": self.numbers, "user_layers": self.user_layers}
        (self.out / "session.json").write_text(json.dumps(report, indent=1, default=str), encoding="utf-8")
        lines = ["# The operator's session (tests/desktop/session.py)", "",
                 f"outcome: {'complete' if ok else 'STOPPED'}", ""]
        lines += [f"{i + 1}. `{Path(s['screenshot']).name}`: {s['shows']}" for i, s in enumerate(self.steps)]
        (self.out / "session.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(("complete" if ok else "STOPPED: " + self.numbers.get("failure", "")) + f"; see {self.out}/session.md")
        return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="/tmp/desktop/session",
                    help="screenshots, session.json, session.md, the work folder (replaced)")
    ap.add_argument("--keep", action="store_true", help="leave Xvfb and QGIS running when the session stops")
    ap.add_argument("--auto-control-block", type=Path, default=None,
                    help="step 13 on a copy of this folder (a rendered block with --reference on which measure "
                         "control has run) instead of making one while the session runs")
    ap.add_argument("--only-auto-control", action="store_true", help="only steps 1 (install) and 13")
    args = ap.parse_args()
    if not ZIP.is_file():
        print(f"{ZIP} is missing: make package first", file=sys.stderr)
        return 2
    session = Session(Path(args.out), args.keep, args.auto_control_block)
    session.only_auto_control = args.only_auto_control
    return session.run()


if __name__ == "__main__":
    sys.exit(main())
