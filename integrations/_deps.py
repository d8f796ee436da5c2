"""Lazy imports of optional libraries with an error that names the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType


def require(module: str, extra: str) -> ModuleType:
    """``importlib.import_module(module)``, or ImportError naming ``pip install swarmzoo[extra]``."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ImportError(
            f"{module} is needed here but could not be imported ({e}); install it "
            f"with: pip install 'swarmzoo[{extra}]'"
        ) from e
