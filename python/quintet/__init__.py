"""quintet's Python side: the quintuplet dataset loader and the flowgen stream reader."""

from .dataset import (
    ChecksumError,
    FormatError,
    QuintupletDataset,
    read_frame,
    read_meta,
    read_quintuplet,
    to_chw,
    verify_files,
)

__all__ = [
    "ChecksumError",
    "FormatError",
    "QuintupletDataset",
    "read_frame",
    "read_meta",
    "read_quintuplet",
    "to_chw",
    "verify_files",
]
