"""Reading warpgrid USD stages in tests: flattened colours, pxr.UsdValidation errors."""

import numpy as np
import pytest
from pxr import Usd, UsdGeom


def flat_color(stage, path, time):
    """(K, 3) the displayColor of prim ``path`` at ``time``, flattened (palette[indices])."""
    primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath(path)).GetPrimvar("displayColor")
    return np.asarray(primvar.ComputeFlattened(time))


def validation_errors(path):
    """Messages of the errors every registered pxr.UsdValidation validator finds in the stage."""
    UsdValidation = pytest.importorskip("pxr.UsdValidation")
    if not hasattr(UsdValidation, "ValidationContext"):
        pytest.skip("pxr.UsdValidation lacks ValidationContext in this usd-core")
    context = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    stage = Usd.Stage.Open(str(path))
    return [f"{e.GetName()}: {e.GetMessage()}" for e in context.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]
