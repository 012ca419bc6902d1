"""The star tracker's sensor frame: the frame the STR_STAR centroids (X, Y) are measured in.

Part of the interface: the tracker (plant/devices/star_tracker.py) reports centroids in this frame,
and the OBC driver (flightsw/drivers/star_tracker.py) can turn them back into body vectors only by
building the same frame from the same boresight, so the construction has one definition, here.
The boresight itself is a parameter of each side (the flight model's may differ from the truth's,
tools/scenario.py ``flight_model``); both default to the nominal mounting below.

Fixed construction from the boresight b (body frame):
    Z_s = b / |b|,
    X_s = body X projected onto the plane normal to Z_s, normalised (body Y instead when b is within
          ``AXIS_FALLBACK_DEG`` of body X),
    Y_s = Z_s x X_s.
``M_sb`` has rows X_s, Y_s, Z_s: ``v_sensor = M_sb v_sbc`` and ``v_sbc = M_sb^T v_sensor``.  For the
nominal boresight [0, 1/sqrt2, -1/sqrt2] (seed: 45 deg between +Y and -Z): X_s = [1, 0, 0],
Y_s = [0, -1/sqrt2, -1/sqrt2].
"""
from __future__ import annotations

import math

import numpy as np

INV_SQRT2 = 1.0 / math.sqrt(2.0)
NOMINAL_BORESIGHT_SBC = (0.0, INV_SQRT2, -INV_SQRT2)   # seed: 45 deg between +Y and -Z
AXIS_FALLBACK_DEG = 1.0                                # sensor X from body Y when b is this near body X


def sensor_from_body(boresight_sbc=NOMINAL_BORESIGHT_SBC) -> np.ndarray:
    """M_sb (3, 3), rows X_s, Y_s, Z_s in body axes, of the construction above; ValueError unless
    ``boresight_sbc`` is a finite non-zero 3-vector."""
    z = np.asarray(boresight_sbc, dtype=float)
    if z.shape != (3,) or not np.all(np.isfinite(z)) or not np.linalg.norm(z) > 0:
        raise ValueError(f"boresight_sbc: {boresight_sbc!r} must be a finite non-zero 3-vector")
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0.0, 0.0])
    if abs(float(z @ ref)) > math.cos(math.radians(AXIS_FALLBACK_DEG)):
        ref = np.array([0.0, 1.0, 0.0])
    x = ref - float(ref @ z) * z
    x /= np.linalg.norm(x)
    return np.array([x, np.cross(z, x), z])
