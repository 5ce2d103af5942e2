"""The comparator's state without Qt: the project being measured, the measurements of the
session, the results of the automatic steps and which task runs — testable with plain pytest
(``tests/session/``), driven by the dock's panels.

What it holds (and nothing else holds): the project file and its scans (``core.read_scan_project``),
the positions measured in this session (point → photo → scan px) and the predicted ones, the
fiducial result with its flags at the chosen threshold, the control points of the project's
control table and their image rows, the last solution's residual rows and summary, and the
residual exaggeration chosen once for the project.

**Tasks.** At most one core call runs at a time. :meth:`begin` gives a :class:`Ticket` for the
project as it is open now; :meth:`finish` says whether the result still belongs to it. The
project cannot be changed while a task runs (:meth:`open` raises :class:`Busy`), and a result
whose ticket is stale is dropped — the fix of issue 29's bug, where a second project opened
during a task received the first one's fiducials (or the task, reading the path late, measured
the second).

Every request and every write is a core call through the façade ``plugin/core.py``; the
choices offered (template styles, point types, the default mark size, threshold and points per
model) are the core's own (``core.measure_choices``). Nothing here is photogrammetry: the
numbers shown are the core's, re-flagging a mark compares the core's residual with the threshold
as docs/format.md §3.3 defines ``flagged``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from ... import core

VECTOR_SCREEN_PX = 40.0  # the default exaggeration draws the largest residual about this long at zoom 1


class Busy(RuntimeError):
    """A task runs: the request waits until it ends or is cancelled."""


@dataclass(frozen=True)
class Ticket:
    """A running task: what it is and for which opening of which project."""

    kind: str
    generation: int
    project: str


@dataclass
class ResidualRow:
    """One observation after a solve, in scan px (vx, vy: measured − predicted, the core's
    ``vx_meas``/``vy_meas``); w-tests NaN where the method computes none."""

    photo: str
    point: str
    vx_px: float
    vy_px: float
    w_x: float
    w_y: float
    flagged: bool
    measured_px: tuple[float, float] | None

    @property
    def v_px(self) -> float:
        return math.hypot(self.vx_px, self.vy_px)

    @property
    def w_max(self) -> float:
        ws = [abs(w) for w in (self.w_x, self.w_y) if not math.isnan(w)]
        return max(ws) if ws else math.nan

    @property
    def reprojected_px(self) -> tuple[float, float] | None:
        if self.measured_px is None:
            return None
        return self.measured_px[0] - self.vx_px, self.measured_px[1] - self.vy_px


@dataclass
class SolveSummary:
    method: str
    sigma0: float
    redundancy: object
    check_n: int
    check_rmse_m: tuple[float, float, float]
    flagged: int
    observations: int
    w_tests: bool  # False: the method computes no w-tests (the strip method)


@dataclass
class Written:
    """A write of the session: the tables written and the backups of the ones they replaced."""

    written: list[Path] = field(default_factory=list)
    backups: list[Path] = field(default_factory=list)


def _num(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _backups(tables) -> list[Path]:
    """Backups of the tables about to be replaced (those that exist)."""
    made: list[Path] = []
    try:
        for table in tables:
            backup = core.backup_table(table)
            if backup is not None:
                made.append(Path(backup))
    except BaseException:
        discard_backups(made)
        raise
    return made


def discard_backups(backups) -> None:
    """Remove backups of a write that did not happen (the tables are as they were)."""
    for backup in backups:
        try:
            Path(backup).unlink()
        except OSError:
            pass


def _flagged(value) -> bool:
    return str(value or "").strip().lower() in ("true", "1", "yes")


@dataclass
class AutoDecision:
    """A person's verdict on one automatic control point in this session (the point is then a
    person's, ``source = manual``, and the core no longer lists it as automatic)."""

    point: str
    state: str  # "accepted", "rejected" or "moved"
    photos: list[str]
    enh: tuple[float, float, float]
    sigma_m: tuple[float, float, float]
    moved_on: str = ""  # the photo whose position the person clicked (state "moved")


@dataclass
class AutoRow:
    """One line of the automatic-control review: the core's state of a point, or this session's
    verdict on it."""

    point: str
    state: str  # "in use" / "rejected" (the core's, source = auto) / "accepted" / "rejected by you" / "moved"
    reason: str
    photos: list[str]
    enh: tuple[float, float, float]
    sigma_m: tuple[float, float, float]
    pending: bool  # still automatic: accept, reject or move it


class ComparatorSession:
    """See the module docstring."""

    def __init__(self) -> None:
        self.choices = core.measure_choices()
        self.project_path: str | None = None
        self.scans = None
        self.photos: list[str] = []
        self.generation = 0
        self.ticket: Ticket | None = None
        self.threshold_um: float = self.choices["threshold_um"]
        self.exaggeration: float | None = None
        self._reset()

    def _reset(self) -> None:
        self.observations: dict[str, dict[str, tuple[float, float]]] = {}
        self.predictions: dict[str, dict[str, tuple[float, float]]] = {}
        self.fiducial_result = None
        self.tie_result = None
        self.solution = None
        self.residuals: list[ResidualRow] = []
        self.summary: SolveSummary | None = None
        self.control: dict[str, dict[str, str]] = {}
        self.image_rows: list[dict[str, str]] = []
        self.last_prediction = None  # the core's last PredictResult
        self.solved_block = None  # the last solve in memory (core RunFolder), for predictions
        self.auto_control: list = []  # the core's AutoControlPoint of the project (source = auto), as read
        self.auto_decided: dict[str, AutoDecision] = {}  # point → this session's verdict on it
        self.clicked_template = None  # the core's MarkTemplate learned from the last click on a mark

    # --- the project ----------------------------------------------------------------------
    def open(self, path) -> None:
        """Open a project's scans (its tables read as they are).

        :raises Busy: a task runs. :raises AerotriError: the core's message (the project, a scan)."""
        if self.ticket is not None:
            raise Busy(self.ticket.kind)
        scans = core.read_scan_project(path)
        for photo in scans.photos:
            scans.image_path(photo)  # [photos] images must name the scans
        self.project_path, self.scans, self.photos = str(Path(path).resolve()), scans, list(scans.photos)
        self.generation += 1
        self._reset()
        self.exaggeration = None
        self.reload_tables()

    def reload_tables(self) -> None:
        """The control table and the image-point rows again (after a write of the session or the core)."""
        if self.scans is None:
            return
        self.control = core.control_rows(self.project_path)
        self.image_rows = list(core.image_point_rows(self.scans.image_points_path).rows)

    def measured_control(self, photo: str) -> list[tuple[str, str, tuple[float, float]]]:
        """(point, type, scan px) of every control point of the table measured on ``photo``."""
        out = []
        for row in self.image_rows:
            point = row.get("point", "")
            if row.get("photo") == photo and point in self.control and row.get("use", "") != "0":
                out.append((point, self.control[point].get("type", ""), (_num(row["x"]), _num(row["y"]))))
        return out

    def control_on_photos(self, point: str) -> list[str]:
        """The photos on which a point has an image row in the table."""
        return sorted({r["photo"] for r in self.image_rows if r.get("point") == point},
                      key=core.natural_key)

    # --- tasks ----------------------------------------------------------------------------
    def begin(self, kind: str) -> Ticket:
        """:raises Busy: another task runs."""
        if self.ticket is not None:
            raise Busy(self.ticket.kind)
        self.ticket = Ticket(kind, self.generation, self.project_path or "")
        return self.ticket

    def finish(self, ticket: Ticket) -> bool:
        """The task of ``ticket`` ended; True when its result belongs to the project open now."""
        if self.ticket == ticket:
            self.ticket = None
        return ticket.generation == self.generation and ticket.project == (self.project_path or "")

    @property
    def busy(self) -> bool:
        return self.ticket is not None

    # --- fiducials ------------------------------------------------------------------------
    def fiducial_request(self, template, mark_size_mm: float, progress=None, cancel=None):
        """The core's request for the open project (made now, on the GUI thread: never a path
        read later by the worker). Nothing is written (``write=False``): *Accept* writes. The marks
        come back whatever their fit (``check_interior=False``), flagged, so a person sees the one
        to re-click; *Accept* applies the interior orientation's gate."""
        return core.measure_api().FiducialRequest(self.project_path, template=template, mark_size_mm=mark_size_mm,
                                                  threshold_um=self.threshold_um, write=False, check_interior=False,
                                                  progress=progress, cancel=cancel)

    def fiducials_found(self, result) -> None:
        self.fiducial_result = self._reflagged(result, self.threshold_um)

    def set_threshold(self, threshold_um: float) -> None:
        """Flag again at another threshold: a mark is flagged when the length of its residual of
        the interior-orientation fit exceeds it (docs/format.md §3.3)."""
        self.threshold_um = float(threshold_um)
        if self.fiducial_result is not None:
            self.fiducial_result = self._reflagged(self.fiducial_result, self.threshold_um)

    @staticmethod
    def _reflagged(result, threshold_um: float):
        photos, flagged = [], []
        for pf in result.photos:
            marks = []
            for m in pf.marks:
                size = math.hypot(float(m.residual_um[0]), float(m.residual_um[1]))
                marks.append(dataclasses.replace(m, flagged=size > threshold_um))
                if size > threshold_um:
                    flagged.append((pf.photo, m.mark, size))
            photos.append(dataclasses.replace(pf, marks=marks))
        return dataclasses.replace(result, photos=photos, flagged=flagged)

    def accept_fiducials(self) -> Written:
        """Write the fiducial table (the one it replaces kept as a backup).

        :raises AerotriError: nothing to accept, or the table cannot be written (the core's message)."""
        if self.fiducial_result is None or self.scans is None or self.scans.fiducials_path is None:
            raise core.InputError("no fiducials to accept: detect them first (a film camera's project)")
        core.measure_api().check_fiducial_fits(self.fiducial_result, self.scans)  # run's gate: before any write
        backups = _backups([self.scans.fiducials_path])
        try:
            path = core.write_fiducial_table(self.fiducial_result, self.scans.fiducials_path)
        except BaseException:
            discard_backups(backups)
            raise
        return Written([Path(path)], backups)

    # --- a template from one click on a mark (measure.learn_from_click) --------------------
    def marks_of(self, photo: str) -> list[str]:
        """The fiducial marks of ``photo``'s camera (``[camera.fiducials_mm]``), in natural order."""
        if self.scans is None or photo not in self.scans.photo_camera:
            return []
        return sorted(self.scans.camera_of(photo).fiducials_mm, key=core.natural_key)

    def learn_request(self, photo: str, mark: str, x: float, y: float, template, mark_size_mm: float,
                      progress=None, cancel=None) -> dict:
        """The click and the fiducial request that uses it (``template_from``), made on the GUI thread."""
        api = core.measure_api()
        click = api.TemplateClick(str(photo), str(mark), float(x), float(y))
        fid = dataclasses.replace(self.fiducial_request(template, mark_size_mm, progress, cancel), template_from=click)
        return {"project": self.project_path, "click": click, "fiducials": fid}

    @staticmethod
    def learn_and_detect(request: dict):
        """The task's work: the template of the clicked mark's kind learned by the core
        (``learn_from_click``), then every scan's marks detected with it (``FiducialRequest.template_from``).
        (MarkTemplate, FiducialResult)."""
        api = core.measure_api()
        template = api.learn_from_click(request["project"], request["click"])
        if request["fiducials"].cancel is not None and request["fiducials"].cancel():
            raise core.Cancelled("the run was cancelled")
        return template, api.measure_fiducials(request["fiducials"])

    def learned(self, result) -> None:
        template, fiducials = result
        self.clicked_template = template
        self.fiducials_found(fiducials)

    # --- automatic control (measure control, docs/format.md §3.2 source/use/reason) --------
    @staticmethod
    def read_auto(project: str) -> list:
        """The task's work: the core's automatic control of ``project``."""
        return core.read_auto_control(project)

    def auto_read(self, points) -> None:
        self.auto_control = list(points)

    def decide_request(self, accept=(), reject=()) -> dict:
        """A verdict (made on the GUI thread): the points' rows before it, for the session's list."""
        known = {p.point: p for p in self.auto_control}
        for point in [*accept, *reject]:
            if point not in known:
                raise core.InputError(f"point {point} is not automatic control of this project (read it again)")
        return {"project": self.project_path, "accept": [str(p) for p in accept],
                "reject": [str(p) for p in reject], "before": {p: known[p] for p in [*accept, *reject]},
                "tables": [t for t in (self.scans.control_path, self.scans.image_points_path) if t is not None]}

    def move_request(self, point: str, photo: str, xy) -> dict:
        """Moving a point on one photo (the person's click): its position there recorded, the point accepted."""
        request = self.decide_request(accept=[point])
        request["move"] = (str(photo), (float(xy[0]), float(xy[1])))
        return request

    @staticmethod
    def decide(request: dict):
        """The task's work: backups of both tables, the moved position recorded (``record_point``,
        the image row becomes a person's), the core's verdict written (``decide_auto_control``),
        the automatic control read again. (Written, [AutoControlPoint])."""
        backups = _backups(request["tables"])
        try:
            written: list[Path] = []
            if request.get("move"):
                photo, xy = request["move"]
                point = request["accept"][0]
                written += core.record_point(core.record_request(project=request["project"], point=point,
                                                                 observations={photo: xy})).written
            decisions = core.decide_auto_control(request["project"], request["accept"], request["reject"])
        except BaseException:
            discard_backups(backups)
            raise
        written += [w for w in decisions.written if w not in written]
        return Written(sorted(set(written)), backups), core.read_auto_control(request["project"])

    def decided(self, request: dict, result) -> Written:
        written, points = result
        moved = request.get("move")
        for point, before in request["before"].items():
            state = "rejected" if point in request["reject"] else ("moved" if moved else "accepted")
            self.auto_decided[point] = AutoDecision(point, state, sorted(before.observations, key=core.natural_key),
                                                    tuple(float(v) for v in before.enh),
                                                    tuple(float(v) for v in before.sigma_m), moved[0] if moved else "")
        self.auto_control = list(points)
        self.reload_tables()
        return written

    def auto_rows(self) -> list[AutoRow]:
        """The review's lines: the points still automatic (the core's state), then this session's verdicts."""
        rows = [AutoRow(p.point, "in use" if p.use else "rejected", p.reason,
                        sorted(p.observations, key=core.natural_key), tuple(float(v) for v in p.enh),
                        tuple(float(v) for v in p.sigma_m), True)
                for p in sorted(self.auto_control, key=lambda p: core.natural_key(p.point))]
        still = {r.point for r in rows}
        for d in self.auto_decided.values():
            if d.point in still:
                continue
            state = {"rejected": "rejected by you", "moved": f"moved on {d.moved_on}, accepted"}.get(d.state, d.state)
            rows.append(AutoRow(d.point, state, "", d.photos, d.enh, d.sigma_m, False))
        return rows

    # --- tie points -----------------------------------------------------------------------
    def tie_request(self, per_model: int, progress=None, cancel=None):
        return core.measure_api().TieRequest(self.project_path, per_model=per_model, progress=progress,
                                             cancel=cancel)

    def backup_image_points(self) -> list[Path]:
        """A backup of the image-point table before the tie matching replaces it."""
        return _backups([self.scans.image_points_path]) if self.scans is not None else []

    def ties_found(self, result) -> None:
        self.tie_result = result
        for tp in result.points:
            self.predictions.pop(tp.point, None)
        self.reload_tables()

    # --- measuring a point ----------------------------------------------------------------
    def set_observation(self, point: str, photo: str, xy) -> tuple[float, float] | None:
        """Set (``xy`` None: clear) the session's position of ``point`` on ``photo``; the old one.
        A measured position replaces the prediction on that photo."""
        obs = self.observations.setdefault(point, {})
        old = obs.get(photo)
        if xy is None:
            obs.pop(photo, None)
        else:
            obs[photo] = (float(xy[0]), float(xy[1]))
            self.predictions.get(point, {}).pop(photo, None)
        return old

    def is_first(self, point: str) -> bool:
        return not self.observations.get(point)

    def predict_request(self, point: str, photo: str, xy, dem: str | None):
        """The core's prediction of a point clicked on ``photo`` onto the other photos: from the
        last solve's orientation in memory (its own frame, whatever was saved since), else from
        the tie points."""
        api = core.measure_api()
        return api.PredictRequest(self.project_path, photo, (float(xy[0]), float(xy[1])),
                                  targets=[p for p in self.photos if p != photo], solution=self.solved_block,
                                  dem=dem)

    def predicted(self, point: str, result) -> list:
        """Keep the predictions of ``result`` for the photos the point is not measured on yet; the
        predictions whose match succeeded (to be set as observations)."""
        self.last_prediction = result
        measured = self.observations.get(point, {})
        self.predictions[point] = {p.photo: (float(p.predicted_px[0]), float(p.predicted_px[1]))
                                   for p in result.predictions if p.photo not in measured}
        return [p for p in result.predictions if p.refined_px is not None and p.photo not in measured]

    def save_point(self, point: str, ground_enh, point_type: str) -> Written:
        """Write the point's positions of the session (and its control row) into the project's
        tables, each replaced table kept as a backup.

        :raises AerotriError: the core's message (no positions, a bad type, a table that cannot be written)."""
        obs = dict(self.observations.get(point, {}))
        tables = [self.scans.image_points_path]
        if ground_enh is not None and self.scans.control_path is not None:
            tables.append(self.scans.control_path)
        backups = _backups(tables)
        try:
            result = core.record_point(core.record_request(project=self.project_path, point=point,
                                                           observations=obs, ground_enh=ground_enh,
                                                           point_type=point_type))
        except BaseException:
            discard_backups(backups)
            raise
        self.predictions.pop(point, None)
        self.reload_tables()
        return Written(list(result.written), backups)

    # --- after a solve --------------------------------------------------------------------
    def solve_request(self, method: str | None, progress=None, cancel=None) -> dict:
        return {"project_path": self.project_path, "method": method, "progress": progress, "cancel": cancel}

    @staticmethod
    def solve(request: dict):
        """The task's work: the core's run of the project, and the solved block in memory for the
        prediction of a clicked point (``RunFolder``, the solve's own frame). (solution, block)."""
        project = core.read_project(request["project_path"], request.get("method"))
        solution = core.solve(project, progress=request.get("progress"), cancel=request.get("cancel"))
        return solution, core.run_folder_from_solution(solution, project)

    def solved(self, solution, block=None) -> None:
        """The solution's residual rows (with the measured positions of the table) and summary;
        the exaggeration chosen on the first solve of the project, kept after."""
        self.solution = solution
        self.solved_block = block
        self.reload_tables()
        measured = {(r["photo"], r["point"]): (_num(r["x"]), _num(r["y"])) for r in self.image_rows}
        self.residuals = [ResidualRow(str(r["photo"]), str(r["point"]), _num(r.get("vx_meas")),
                                      _num(r.get("vy_meas")), _num(r.get("w_x")), _num(r.get("w_y")),
                                      _flagged(r.get("blunder")), measured.get((str(r["photo"]), str(r["point"]))))
                          for r in solution.image_residuals]
        report = solution.report if isinstance(solution.report, dict) else {}
        checks = report.get("check_points") if isinstance(report.get("check_points"), dict) else {}
        self.summary = SolveSummary(
            method=str(solution.method), sigma0=_num(report.get("sigma0")), redundancy=report.get("redundancy"),
            check_n=int(checks.get("n", 0) or 0), check_rmse_m=tuple(_num(checks.get(f"rmse_{a}")) for a in "ENH"),
            flagged=sum(r.flagged for r in self.residuals), observations=len(self.residuals),
            w_tests=any(not math.isnan(r.w_x) for r in self.residuals))
        self.predictions.clear()
        if self.exaggeration is None:
            self.exaggeration = self.default_exaggeration()

    def default_exaggeration(self) -> float:
        """A 1, 2, 5 × 10^k factor drawing the largest residual about ``VECTOR_SCREEN_PX`` long."""
        biggest = max((r.v_px for r in self.residuals if not math.isnan(r.v_px)), default=0.0)
        return core.nice_factor(VECTOR_SCREEN_PX / biggest) if biggest > 0 else 1.0
