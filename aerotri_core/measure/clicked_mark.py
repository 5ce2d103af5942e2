"""The patch a template is cut from when a person clicks a fiducial mark (the comparator's
*Re-click*): its size in scan pixels, from the mark's size on the film and the scan's resolution.

Kept out of the plugin, which does no photogrammetry: the conversion mm → µm → scan px is the
scan's geometry. ``templates.template_from_scan`` cuts the patch.
"""

from __future__ import annotations

import math

UNKNOWN_RESOLUTION_PX = 31  # no resolution known yet (nothing detected): a patch wide enough for a
# 2 mm mark up to ~80 µm/px scans and still small beside the film's margin
MARGIN = 1.3  # the patch holds the mark and a ring of its uniform ground (for the NCC's mean and spread)
MIN_PX = 9  # below this a template's NCC has too few pixels to tell a mark from noise


def clicked_template_px(mark_size_mm: float | None, resolution_um: float | None) -> int:
    """The odd side (scan px) of the patch around a clicked mark: ``MARGIN`` × the mark
    (``mark_size_mm`` · 1000 / ``resolution_um``), at least ``MIN_PX``;
    :data:`UNKNOWN_RESOLUTION_PX` when the size or the resolution is not known or not positive."""
    if not mark_size_mm or not resolution_um or mark_size_mm <= 0 or resolution_um <= 0 \
            or not math.isfinite(mark_size_mm * resolution_um):
        return UNKNOWN_RESOLUTION_PX
    mark_px = mark_size_mm * 1000.0 / resolution_um
    return max(int(math.ceil(MARGIN * mark_px)) | 1, MIN_PX)
