"""OBC driver of the star tracker: STR_STAR1..3 in, three measured body vectors with their references.

Frame to value (bus/adcs.dbc, BO_ 820 / 948 / 1076): centroid x, y = X, Y raw * LSB (the DBC scale,
0.1 um = 1e-4 mm), STAR_ID the id in the shared catalogue (bus/star_catalogue.py).  Pinhole inverse:

    u_s   = [x, y, f] / |[x, y, f]|          sensor frame, f = focal_length_mm (6.28 mm, seed)
    u_sbc = M_sb^T u_s                       body frame
    r_eci = star_catalogue.direction_eci(STAR_ID)       reference (ECI, J2000)

so that u_sbc ~ A_BI r_eci.  Mounting M_sb (rows X_s, Y_s, Z_s in body axes) is a flight-software
parameter built from the boresight b by the construction the tracker measures in, shared with it
(bus/star_tracker_frame.py ``sensor_from_body``: Z_s = b, X_s = body X projected normal to b, Y_s =
Z_s x X_s).  Default b = [0, 1/sqrt2, -1/sqrt2] (seed).  A calibrated ``m_sb`` may be given instead.

One sample is the three frames of one tracker solution: same arrival tick and same alive COUNTER
(the three transmitters count together).  Frames of an older tick still waiting when a newer one
arrives are an incomplete sample (counted in ``incomplete``).  The sample is valid only when all
three VALID = 1, the ids are distinct and in the catalogue.  ``sigma_rad``: 0.02 deg (1 sigma,
across the boresight, seed) for the estimator's vector measurements; the error about the boresight
(the roll of the image) is larger and is not a per-vector error.

Timing as the magnetometer driver: sample_tick = arrival_tick - 1, arrival_tick = last SYNC seen + 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bus.catalogue import Catalogue
from flightsw.drivers.freshness import Freshness
from bus.star_catalogue import StarCatalogue, default_star_catalogue
from bus.star_tracker_frame import NOMINAL_BORESIGHT_SBC, sensor_from_body

FRAMES = ("STR_STAR1", "STR_STAR2", "STR_STAR3")
FOCAL_LENGTH_MM = 6.28                                  # seed
BORESIGHT_SBC = NOMINAL_BORESIGHT_SBC                   # seed (bus/star_tracker_frame.py)
SIGMA_DEG = 0.02                                        # seed: across-boresight, 1 sigma
DEFAULT_STALE_TICKS = 300                               # three missed samples at 2 Hz
ORTHONORMAL_TOL = 1e-9


@dataclass(frozen=True)
class StarSample:
    star_ids: tuple[int, int, int]
    body_sbc: np.ndarray            # (3, 3) measured unit vectors, one per row
    ref_eci: np.ndarray             # (3, 3) catalogue unit vectors, same rows
    sample_tick: int
    arrival_tick: int


class StarTrackerDriver(Freshness):
    """The OBC's view of the star tracker."""

    name = "OBC star tracker driver"

    def __init__(self, catalogue: Catalogue, stale_ticks: int = DEFAULT_STALE_TICKS,
                 focal_length_mm: float = FOCAL_LENGTH_MM, boresight_sbc=BORESIGHT_SBC, m_sb=None,
                 sigma_deg: float = SIGMA_DEG, stars: StarCatalogue | None = None) -> None:
        self.start_freshness(stale_ticks)
        if isinstance(focal_length_mm, bool) or not isinstance(focal_length_mm, (int, float)) \
                or not 0.0 < focal_length_mm < 1000.0:
            raise ValueError(f"focal_length_mm: {focal_length_mm!r} must be in (0, 1000) mm")
        if isinstance(sigma_deg, bool) or not isinstance(sigma_deg, (int, float)) or not 0.0 < sigma_deg < 10.0:
            raise ValueError(f"sigma_deg: {sigma_deg!r} must be an angle in (0, 10) deg")
        if m_sb is None:
            m = sensor_from_body(boresight_sbc)
        else:
            m = np.asarray(m_sb, dtype=float)
            if m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=ORTHONORMAL_TOL) \
                    or not np.linalg.det(m) > 0:
                raise ValueError("m_sb: must be a proper orthonormal 3x3 matrix (rows X_s, Y_s, Z_s in body)")
        self.focal_length_mm = float(focal_length_mm)
        self.m_sb = m
        self.sigma_rad = math.radians(sigma_deg)
        self.stars = default_star_catalogue() if stars is None else stars
        specs = [catalogue[n] for n in FRAMES]
        names = specs[0].field_names
        if any(s.field_names != names for s in specs):
            raise ValueError(f"{', '.join(FRAMES)}: must share one signal layout in the DBC")
        sig = {s.name: s for s in specs[0].signals}
        if sig["X"].unit != "mm" or sig["Y"].unit != "mm":
            raise ValueError(f"{FRAMES[0]}: X and Y must be in mm in the DBC")
        counter = specs[0].signals[specs[0].counter_index].name
        self._star_fields = specs[0].getter("STAR_ID", "VALID", "X", "Y", counter)   # (id, valid, x, y, counter)
        self._sx, self._sy = sig["X"].scale, sig["Y"].scale
        self._slots: list[tuple[int, tuple] | None] = [None, None, None]
        self.sample: StarSample | None = None          # latest valid sample
        self.samples = self.not_valid = self.incomplete = self.bad_ids = 0

    def subscriptions(self):
        return {name: self._handler(i) for i, name in enumerate(FRAMES)}

    def _handler(self, slot: int):
        def handle(fields: tuple) -> None:
            arrival = self.frame_arrived()
            slots = self._slots
            if any(s is not None and s[0] != arrival for s in slots):
                self.incomplete += 1
                self.latest_valid = False
                slots[:] = [None, None, None]
            if slots[slot] is not None:                 # a second frame of one slot in a tick
                self.incomplete += 1
                self.latest_valid = False
            slots[slot] = (arrival, self._star_fields(fields))
            if all(s is not None for s in slots):
                group = [s[1] for s in slots]
                slots[:] = [None, None, None]
                self._complete(group, arrival)
        return handle

    def _complete(self, group: list[tuple], arrival: int) -> None:
        self.samples += 1
        self.latest_valid = False
        if len({counter for _id, _valid, _x, _y, counter in group}) != 1:
            self.incomplete += 1
            return
        if any(valid != 1 for _id, valid, _x, _y, _c in group):
            self.not_valid += 1
            return
        ids = tuple(int(star_id) for star_id, _v, _x, _y, _c in group)
        if len(set(ids)) != 3 or max(ids) >= len(self.stars):
            self.bad_ids += 1
            return
        f = self.focal_length_mm
        v = np.array([[x * self._sx, y * self._sy, f] for _id, _v, x, y, _c in group])
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        self.accept(tuple(n for star_id, _v, x, y, _c in group for n in (star_id, x, y)),
                    StarSample(ids, v @ self.m_sb, self.stars.directions_eci[list(ids)].copy(), arrival - 1, arrival),
                    arrival)
        self.latest_valid = True




