"""Control in the local frame, and the checks of control against the project CRS."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry.frames import LocalFrame
from ..project import Project
from ..records import ControlLocal, Ground


def gnss_origin(project: Project):
    """The origin of a block without control E, N or H: the mean GNSS camera position of the
    photos file, at the strips' mean ground height (None without GNSS positions)."""
    enh = [project.photo_info.enh[p] for p in project.photos if p in project.photo_info.enh]
    if not enh:
        return None
    mean = np.mean(np.asarray(enh, float), axis=0)
    return np.array([mean[0], mean[1], float(np.mean([s.ground_height_m for s in project.strips]))])


def has_partial_control(project: Project) -> bool:
    used = project.control.type != "CHECK"
    return bool(np.isnan(project.control.enh[used]).any())



def local_control(project: Project, frame: LocalFrame, ground: Ground | None) -> ControlLocal:
    """Control in the local frame; XY- and Z-only points are completed from ``ground`` if given."""
    c = project.control
    enh = c.enh.copy()
    if ground is not None:
        idx = {p: i for i, p in enumerate(ground.point_ids.tolist())}
        solved = frame.crs_from_local(ground.points)
        for k, pid in enumerate(c.point.tolist()):
            if pid in idx and np.isnan(enh[k]).any():
                enh[k] = np.where(np.isnan(enh[k]), solved[idx[pid]], enh[k])
        xyz = frame.local_from_crs_partial(enh)
        xyz[np.isnan(c.enh[:, 2]), 2] = np.nan
        xyz[np.isnan(c.enh[:, :2]).any(axis=1), :2] = np.nan
    else:
        xyz = frame.local_from_crs_partial(enh)
    return ControlLocal(c.point, c.type, c.enh, xyz, c.sigma, c.type != "CHECK")



def check_area(project: Project, frame: LocalFrame) -> None:
    """Control far (> 1°) outside the CRS's area of use means a wrong CRS or zone: an input error."""
    lat, lon = frame.origin_lat_lon_h[0], frame.origin_lat_lon_h[1]
    a = frame.area
    margin = 1.0
    if a.west <= a.east:
        inside_lon = a.west - margin <= lon <= a.east + margin
    else:  # the area crosses the antimeridian
        inside_lon = lon >= a.west - margin or lon <= a.east + margin
    if not (a.south - margin <= lat <= a.north + margin and inside_lon):
        raise InputError(
            f"the control lies outside the area of use of {project.crs} ({a.name.split('.')[0]}: "
            f"lat {a.south:g}..{a.north:g}, lon {a.west:g}..{a.east:g}); its mean is at lat {lat:.4f}, "
            f"lon {lon:.4f}. Check the CRS (UTM zone?) and the order of E and N in the control file"
        )
