"""The length unit of a scan file, told from its size (no bpy).

Scanners write metres, centimetres or millimetres without saying which. A head is
about 0.15 to 0.35 m across, so the largest extent of a face or head scan says the
unit: read as metres, a millimetre scan is a few hundred metres wide and a centimetre
scan a few tens. Head-and-shoulders scans are at most about 1 m, so the bands below
leave a factor of three or more between units.
"""

import numpy as np

from .errors import InputError

# Unit name -> metres per unit.
METRES_PER_UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001}
# Largest extent (in file units) from which a scan is read as cm, then as mm.
CM_FROM = 3.0
MM_FROM = 30.0


def guess_unit(V):
    """'m', 'cm' or 'mm' for #V by 3 scan coordinates, from their largest extent.

    Raises InputError for an empty scan or one with non-finite coordinates.
    """
    V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
    if len(V) == 0:
        raise InputError("The scan has no vertices: its unit cannot be told.")
    if not np.isfinite(V).all():
        raise InputError("The scan has NaN or infinite coordinates.")
    extent = float((V.max(axis=0) - V.min(axis=0)).max())
    if extent >= MM_FROM:
        return "mm"
    if extent >= CM_FROM:
        return "cm"
    return "m"


def metres_per_unit(unit):
    """Metres per `unit` ('m', 'cm' or 'mm'); raises InputError naming the units for another name."""
    if unit not in METRES_PER_UNIT:
        raise InputError(f"Scan unit must be one of {', '.join(METRES_PER_UNIT)}, got '{unit}'.")
    return METRES_PER_UNIT[unit]
