"""Sensor model of the simulated rig (SPEC §2): noise, quantisation and first-order filters.

The scalar helpers use only ``math`` so the same source runs in Python (generic runner)
and compiled with numba (closed-loop kernel).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import check_finite

__all__ = ["SensorParams"]


@dataclass(frozen=True)
class SensorParams:
    """Sensor noise, quantisation and filters of the simulated rig (SPEC §2).

    Parameters
    ----------
    position_noise_m : float
        Standard deviation of the position noise [m] (a magnetostrictive transducer: 5 µm).
    pressure_noise_Pa : float
        Standard deviation of each chamber-pressure noise [Pa] (0.2 bar).
    position_quantum_m : float
        Position quantisation step [m]; 0 for none.
    pressure_quantum_Pa : float
        Pressure quantisation step [Pa]; 0 for none.
    pressure_filter_rad_per_s : float or None
        Cut-off ωf of the first-order pressure filter [rad/s] (paper: 80); None or 0 for
        none.
    position_filter_rad_per_s : float or None
        Cut-off of a first-order position filter [rad/s]; None (default) or 0 for none — it
        would lag by ẏ/ωf (8 mm at 0.66 m/s for 80 rad/s).
    velocity_filter_rad_per_s : float or None
        Cut-off of a first-order filter on the differentiated velocity [rad/s]; None
        (default) or 0 for none. Its lag enters the KD·s term: at 500 rad/s the CC tracking
        error roughly triples on the paper run.

    Notes
    -----
    Every control period the rig samples the true position and chamber pressures, adds
    Gaussian noise (drawn up front from ``numpy.random.default_rng(seed)``, so a run is
    reproducible) and quantises. The log keeps these raw measurements; the controller
    receives

    * position: the raw measurement, or its first-order filtered value when
      ``position_filter_rad_per_s`` is set;
    * velocity: the backward difference of that position over ts (0 at the first sample),
      optionally first-order filtered (``velocity_filter_rad_per_s``);
    * load pressure pΔ = pa − pb of the pressures filtered at ``pressure_filter_rad_per_s``.

    Filters are the exact zero-order-hold discretisation of ωf/(s + ωf),
    ``x[k] = a·x[k−1] + (1 − a)·u[k−1]`` with ``a = exp(−ωf·ts)`` (the same as
    ``scipy.signal.cont2discrete(..., method="zoh")``), started at the first sample.
    """

    position_noise_m: float = 5e-6
    pressure_noise_Pa: float = 2e4
    position_quantum_m: float = 0.0
    pressure_quantum_Pa: float = 0.0
    pressure_filter_rad_per_s: float | None = 80.0
    position_filter_rad_per_s: float | None = None
    velocity_filter_rad_per_s: float | None = None

    def __post_init__(self) -> None:
        check_finite(self)
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name.endswith("_filter_rad_per_s"):
                continue
            if f.name.endswith("_filter_rad_per_s"):
                if not value >= 0:
                    raise ParameterError(f"SensorParams.{f.name}",
                                         f"must be > 0, or 0 / None (no filter), got {value}")
            elif not value >= 0:
                raise ParameterError(f"SensorParams.{f.name}", f"must be ≥ 0, got {value}")

    def to_dict(self) -> dict[str, Any]:
        """Field values (None = filter off), for metadata."""
        return asdict(self)

    def _config(self, ts_s: float) -> np.ndarray:
        """Kernel parameters: ts, (a, on) for position, velocity and pressure filters, quanta."""
        out = [ts_s]
        for omega in (self.position_filter_rad_per_s, self.velocity_filter_rad_per_s,
                      self.pressure_filter_rad_per_s):
            if not omega:  # None or 0: no filter
                out += [0.0, 0.0]
            else:
                out += [math.exp(-omega * ts_s), 1.0]
        out += [self.position_quantum_m, self.pressure_quantum_Pa]
        return np.array(out, dtype=np.float64)

    def _noise(self, n: int, seed: int) -> np.ndarray:
        """(n, 3) noise on (y [m], pa [Pa], pb [Pa]), from ``default_rng(seed)``."""
        rng = np.random.default_rng(seed)
        scale = np.array([self.position_noise_m, self.pressure_noise_Pa,
                          self.pressure_noise_Pa])
        return np.ascontiguousarray(rng.standard_normal((n, 3)) * scale)


# Length of the sensor state vector used by `_sensor_step`.
SENSOR_STATE_SIZE = 8


def _quantise(x, q):
    """Round ``x`` to the nearest multiple of ``q`` (unchanged when q ≤ 0)."""
    if q > 0.0:
        return q * math.floor(x / q + 0.5)
    return x


def _sensor_step(first, ym, pam, pbm, sp, st):
    """Controller signals from this sample's raw measurements.

    Parameters
    ----------
    first : bool
        First sample (filters start at the measurement, velocity is 0).
    ym, pam, pbm : float
        Raw (noisy, quantised) position [m] and chamber pressures [Pa].
    sp : array of float
        ``SensorParams._config(ts)``.
    st : array of float, length SENSOR_STATE_SIZE
        Filter state, updated in place: (yc, ym, vc, vr, pac, pam, pbc, pbm) of the last call.

    Returns
    -------
    yc, vc, p_delta : float
        Position [m], velocity [m/s] and filtered load pressure pa − pb [Pa] for the controller.
    """
    ts = sp[0]
    if first:
        yc = ym
        vr = 0.0
        vc = 0.0
        pac = pam
        pbc = pbm
    else:
        if sp[2] > 0.5:
            yc = sp[1] * st[0] + (1.0 - sp[1]) * st[1]
        else:
            yc = ym
        vr = (yc - st[0]) / ts
        if sp[4] > 0.5:
            vc = sp[3] * st[2] + (1.0 - sp[3]) * st[3]
        else:
            vc = vr
        if sp[6] > 0.5:
            pac = sp[5] * st[4] + (1.0 - sp[5]) * st[5]
            pbc = sp[5] * st[6] + (1.0 - sp[5]) * st[7]
        else:
            pac = pam
            pbc = pbm
    st[0] = yc
    st[1] = ym
    st[2] = vc
    st[3] = vr
    st[4] = pac
    st[5] = pam
    st[6] = pbc
    st[7] = pbm
    return yc, vc, pac - pbc
