"""Base curves of the curve-based progressive method (CBPM, section 4 of the paper).

:class:`Curve` (:mod:`.curve`) is a base curve: an ordered polyline in world coordinates, built
from a NURBS (:mod:`.nurbs`), a USD curve prim (:mod:`.read`) or a plane section of the
surface (:mod:`.sections`), pulled onto the surface, extended, split and divided.
:func:`crossing` (:mod:`.crossing`) finds where two base curves cross.
"""

from .crossing import crossing
from .curve import Curve

__all__ = ["Curve", "crossing"]
