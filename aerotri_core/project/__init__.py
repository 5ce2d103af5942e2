"""The project: its typed records (``model``), the CSV tables (``tables``) and the reader
that builds and checks them (``reader``)."""

from .model import (
    IO_MODELS,
    Camera,
    CameraKind,
    Control,
    ControlType,
    FiducialMarks,
    ImagePoints,
    Options,
    PhotoInfo,
    Project,
    Strip,
    Weights,
    group_rows,
)
from .reader import read_project, replace_control

__all__ = ["IO_MODELS", "Camera", "CameraKind", "Control", "ControlType", "FiducialMarks", "ImagePoints", "Options",
           "PhotoInfo", "Project", "Strip", "Weights", "group_rows", "read_project", "replace_control"]
