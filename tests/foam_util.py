"""Shared helpers of the OpenFOAM tests: is interFoam here, and the skip marker."""
from __future__ import annotations

import pytest


def foam_missing_reason() -> str | None:
    """None when interFoam can run here, else why not."""
    try:
        from foam_cases.runner import openfoam_version

        openfoam_version()
    except Exception as e:  # any failure to set up OpenFOAM means: skip, and say why
        return f"OpenFOAM (interFoam) not available: {e}"
    return None


_REASON = foam_missing_reason()
needs_foam = pytest.mark.skipif(_REASON is not None, reason=_REASON or "")
