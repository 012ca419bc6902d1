"""ADCS control laws: pure algorithms, no bus, no plant.

Modules
    ``bdot``              B-dot detumbling (Stickler & Alfriend 1976; gain of Avanzini & Giulietti 2012)
                          and the ESL Y-Thomson spin variant.
    ``momentum_dump``     cross-product magnetic momentum dumping, m = K (h_err x B) / |B|^2.
    ``attitude_control``  quaternion feedback wheel control (Wie, Weiss & Arapostathis 1989) with an
                          eigenaxis rate limit, wheel torque and speed limits, wheel speed commands.
    ``reference``         reference attitudes: nadir (ORC), sun tracking, FMC imaging, target tracking.

The magnetic laws return a continuous dipole (A m^2, body frame); its saturation and the 10 ms on-time
grid are ``flightsw.mtq.on_time``'s job, which scales the whole vector so that m x B keeps its direction.

Conventions (shared with ``flightsw.adcs.quaternion`` and the plant): quaternions scalar last,
``q_ba`` is frame b relative to frame a and ``A(q_ba)`` maps a-components to b-components; the product
is Shuster's, ``A(p (x) q) = A(p) A(q)``.  ``q_bi`` is the body (SBC) attitude relative to inertial
(ECI J2000), ``q_ti`` a target attitude, rates ``w_xy_z`` are of frame x relative to y in z axes (rad/s).
SI units throughout; names carry a unit suffix where they could be misread.

Parameters live in frozen dataclasses (one per law) whose defaults are traced to
docs/reference.md (tagged seed / derived) or marked *assumed*; a bad value raises ValueError
naming the field (the flight side's argument checks, flightsw/checks.py).
"""
