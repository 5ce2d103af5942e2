"""The command line: ``aerotri …`` and ``python -m aerotri_core …``."""
from .main import main

__all__ = ["main"]
