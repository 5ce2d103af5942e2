"""The keys a project file may hold, and the check that it holds no others.

A typo in a key (``imge_um``) or a section (``[adjustmnet]``) would otherwise be ignored
and its default silently used; ``check_keys`` makes it an :class:`InputError` naming the
key and the nearest known one (difflib's ratio, the same ranking as Python's own
"did you mean" suggestions).
"""

from __future__ import annotations

import difflib

from ..errors import InputError

CAMERA_KEYS = frozenset({
    "focal_length_mm", "principal_point_mm", "fiducials_mm", "pixel_size_mm", "image_size_px",
    "interior_orientation", "radial_distortion_radius_mm", "radial_distortion_um", "radial_distortion_k",
    "decentering_p", "calibration_sigma", "fiducial_mark",
})
STRIP_KEYS = frozenset({"name", "photos", "flying_height_m", "ground_height_m"})

SECTIONS: dict[str, frozenset[str]] = {
    "project": frozenset({"name", "crs", "method"}),
    "camera": CAMERA_KEYS,
    "cameras": frozenset(),  # a table of camera tables, any names
    "strip": STRIP_KEYS,
    "strips": STRIP_KEYS,  # an array of strip tables
    "measurements": frozenset({"image_points", "fiducial_marks", "photos"}),
    "control": frozenset({"file"}),
    "photos": frozenset({"images"}),  # the scans: a path pattern with {photo}
    "corrections": frozenset({"refraction", "earth_curvature"}),
    "weights": frozenset({"image_um", "control_xy_m", "control_h_m", "gnss_xy_m", "gnss_h_m", "imu_deg"}),
    "adjustment": frozenset({"polynomial_degree", "reject_blunders", "max_iterations", "robust",
                             "interior_tolerance_um", "alpha", "calibrate", "datum", "scale_points",
                             "scale_distance_m", "level_prior_deg"}),
}


def nearest(word: str, known) -> str | None:
    """The known word most like ``word`` (difflib ratio ≥ 0.6), or None."""
    hits = difflib.get_close_matches(word, sorted(known), n=1, cutoff=0.6)
    if not hits:  # a case slip (Image_um) scores low on the ratio
        hits = [k for k in sorted(known) if k.lower() == word.lower()]
    return hits[0] if hits else None


def _unknown(file: str, where: str, key: str, known) -> InputError:
    guess = nearest(key, known)
    hint = f"; did you mean {guess!r}?" if guess else f"; known here: {', '.join(sorted(known))}"
    return InputError(f"{file}: unknown {where} {key!r}{hint}")


def _check_table(file: str, section: str, table, known) -> None:
    if not isinstance(table, dict):
        return  # the reader reports a section of the wrong type
    for key in table:
        if key not in known:
            raise _unknown(file, f"key in [{section}]:", str(key), known)


def check_keys(doc: dict, file: str) -> None:
    """Every section and key of the parsed project file must be known (InputError otherwise)."""
    for name, value in doc.items():
        if name not in SECTIONS:
            raise _unknown(file, "section", f"[{name}]" if isinstance(value, dict) else str(name),
                           [f"[{s}]" for s in SECTIONS] if isinstance(value, dict) else SECTIONS)
        if name == "cameras":
            if isinstance(value, dict):
                for cname, cam in value.items():
                    _check_table(file, f"cameras.{cname}", cam, CAMERA_KEYS)
        elif name == "strips":
            if isinstance(value, list):
                for i, s in enumerate(value):
                    _check_table(file, f"strips #{i + 1}", s, STRIP_KEYS)
        else:
            _check_table(file, name, value, SECTIONS[name])
