"""quintet's Python side: the quintuplet dataset loader, the flowgen stream reader and transforms.

``__version__``'s major number is the dataset contract's (``CONTRACT_VERSION``): quintet 1.x reads
"quintuplet/1" samples (docs/dataset-format.md).
"""

__version__ = "1.0.0"
CONTRACT_VERSION = "quintuplet/1"

# The loader's names, imported from quintet.dataset on first use (PEP 562), so that
# `python -m quintet.dataset` does not find its module already imported by the package.
_FROM_DATASET = (
    "ChecksumError",
    "FormatError",
    "QuintupletDataset",
    "read_frame",
    "read_meta",
    "read_quintuplet",
    "to_chw",
    "verify_files",
)


def __getattr__(name):
    if name in _FROM_DATASET:
        from . import dataset

        return getattr(dataset, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_FROM_DATASET))

__all__ = [
    "CONTRACT_VERSION",
    "ChecksumError",
    "FormatError",
    "QuintupletDataset",
    "__version__",
    "read_frame",
    "read_meta",
    "read_quintuplet",
    "to_chw",
    "verify_files",
]
