"""Vessel parameters from a YAML file: load, convert to SI, validate, derive M, D (and a
mismatched copy for a model that is not the plant's: :func:`scaled_vessel`).

A user adds a vessel by writing a YAML file (see ``config/vessels/``); no code.
The hydrodynamic matrices may be given non-dimensionally in Fossen's Bis system
(Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion Control, sec. 7.2.2),
as the MSS ``supply.m`` model is, or dimensionally in SI.

Bis system, as MSS ``VESSELS/supply.m`` applies it (T = diag(1, 1, 1/L)):

    M = m * Tinv^2 * (T * M'' * Tinv)  = m * diag(1, 1, L) M'' diag(1, 1, L)
    D = m * sqrt(g/L) * diag(1, 1, L) D'' diag(1, 1, L)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_gnc_common.schemas import VesselFile, number_check, validate
from ship_gnc_common.units import Where, to_si

_TOP_KEYS = {
    "name", "description", "source", "length", "beam", "draft", "mass", "gravity",
    "rigid_body", "mass_matrix_bis", "damping_matrix_bis", "mass_matrix_si",
    "damping_matrix_si", "quadratic_damping", "thrusters", "windage",
}
_REQUIRED_TOP = _TOP_KEYS - {"mass_matrix_bis", "damping_matrix_bis", "mass_matrix_si",
                             "damping_matrix_si", "description"}
_FORCE3 = ["force", "force", "moment"]
_RATE3 = ["force_rate", "force_rate", "moment_rate"]


@dataclass(frozen=True)
class ThrusterLimits:
    """First-order thruster model (thesis 2.31-2.33), per DOF [surge, sway, yaw]."""

    time_constants_s: np.ndarray
    min_force: np.ndarray  # [N, N, N*m]
    max_force: np.ndarray  # [N, N, N*m]
    max_rate: np.ndarray  # [N/s, N/s, N*m/s]
    astern_max_force_n: float  # the largest surge force astern, a magnitude (N)


@dataclass(frozen=True)
class Windage:
    """Projected wind areas and constant coefficients of Fossen's simple wind model."""

    frontal_area_m2: float
    lateral_area_m2: float
    cx: float
    cy: float
    cn: float


@dataclass(frozen=True)
class Vessel:
    """All physical parameters of one vessel, in SI, frames FRD/NED (Fossen)."""

    name: str
    source: str
    length_m: float
    beam_m: float
    draft_m: float
    mass_kg: float
    mass_matrix: np.ndarray  # M = M_RB + M_A, 3x3
    rigid_body_mass_matrix: np.ndarray  # M_RB, 3x3 (thesis 2.29)
    added_mass_matrix: np.ndarray  # M_A, 3x3
    x_g_m: float
    damping_matrix: np.ndarray  # linear D, 3x3
    quadratic_damping: np.ndarray  # [X_|u|u kg/m, Y_|v|v kg/m, N_|r|r kg*m^2]
    thrusters: ThrusterLimits
    windage: Windage

    @property
    def astern_max_force_n(self) -> float:
        """The largest surge force astern (N, a magnitude): what sailing stern first may use."""
        return self.thrusters.astern_max_force_n

    @property
    def linear_time_constants_s(self) -> np.ndarray:
        """1/|lambda| of the eigenvalues of M^-1 D, sorted fastest first (inf: undamped)."""
        return _time_constants(self.mass_matrix, self.damping_matrix)


MISMATCH_SCALE_RANGE = (0.25, 4.0)  # a model's damping or added mass off by up to 4x either way


def scaled_vessel(vessel: Vessel, damping: float = 1.0, added_mass: float = 1.0) -> Vessel:
    """The vessel with its damping (D and d) times ``damping`` and its added mass M_A times
    ``added_mass`` (M = M_RB + M_A follows): a model that differs from the plant's, e.g. the
    estimator's (a mismatch is a parameter, not a code change).  The vessel itself for 1, 1.
    Raises ValueError for a factor outside :data:`MISMATCH_SCALE_RANGE`."""
    lo, hi = MISMATCH_SCALE_RANGE
    for name, value in (("damping", damping), ("added_mass", added_mass)):
        if not (isinstance(value, (int, float)) and _finite(value) and lo <= value <= hi):
            raise ValueError(f"{name} scale {value!r} is outside the accepted range [{lo:g}, {hi:g}]")
    if damping == 1.0 and added_mass == 1.0:
        return vessel
    added = vessel.added_mass_matrix * float(added_mass)
    return dataclasses.replace(vessel, damping_matrix=vessel.damping_matrix * float(damping),
                               quadratic_damping=vessel.quadratic_damping * float(damping),
                               added_mass_matrix=added, mass_matrix=vessel.rigid_body_mass_matrix + added)


def _time_constants(mass_matrix: np.ndarray, damping_matrix: np.ndarray) -> np.ndarray:
    eig = np.abs(np.linalg.eigvals(np.linalg.solve(mass_matrix, damping_matrix)).real)
    with np.errstate(divide="ignore"):
        return np.sort(np.where(eig > 0.0, 1.0 / np.where(eig > 0.0, eig, 1.0), np.inf))


# Physical ranges of the SI values (estimates, generous on purpose: a tug to the largest
# ships afloat, ~460 m and ~6e8 kg).  MIN_TIME_CONSTANT_S: the fastest linear mode of
# M^-1 D; a ship's are tens of seconds, and one below half a second (e.g. a damping of
# 1e300) makes the plant's fixed-step RK4 diverge to NaN.  QUADRATIC_PER_MASS: X_|u|u / M11
# and Y_|v|v / M22 in 1/m (a ship's are 1e-4 to 1e-1: S C_T / 2V and C_D / 2B) and
# N_|r|r / M33 (dimensionless; the ferry's is 0.9).
VESSEL_RANGES = {
    "length": (1.0, 500.0, "m"), "beam": (0.5, 100.0, "m"), "draft": (0.1, 40.0, "m"),
    "mass": (1.0e3, 1.0e9, "kg"), "gravity": (9.7, 9.9, "m/s^2"),
}
BIS_ENTRY_MAX = 100.0  # a non-dimensional M'' or D'' entry; supply.m's are below 2
MIN_TIME_CONSTANT_S = 0.5
QUADRATIC_PER_MASS = (0.5, 0.5, 100.0)
THRUST_MAX = (1.0e8, 1.0e8, 1.0e11)  # |min|, |max| per DOF: N, N, N*m
THRUST_RATE_MAX = (1.0e9, 1.0e9, 1.0e12)  # N/s, N/s, N*m/s
THRUSTER_TIME_CONSTANT_S = (0.1, 600.0)
WIND_AREA_MAX_M2 = 1.0e5
WIND_COEFFICIENT_MAX = 5.0


def load_vessel(path: str | Path) -> Vessel:
    """Load and validate a vessel YAML file (safe loader, no code is evaluated)."""
    source = str(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or set(doc) != {"vessel"}:
        raise ConfigError(source, "", "expected one top-level key 'vessel'")
    return vessel_from_dict(doc["vessel"], source)


def _in_range(value: float, where: Where, lo: float, hi: float, unit: str = "", **open_ends: bool) -> float:
    try:
        return number_check(lo, hi, unit, **open_ends)(value)
    except ValueError as exc:
        raise ConfigError(where.source, where.key, str(exc)) from None


def vessel_from_dict(raw: object, source: str) -> Vessel:
    """Build a :class:`Vessel` from the mapping under ``vessel:``; see :func:`load_vessel`."""
    root = Where(source, "vessel")
    validate(VesselFile, {"vessel": raw}, source)  # structure and strict types, one line
    data = _mapping(raw, root, required=_REQUIRED_TOP, allowed=_TOP_KEYS | {"description"})
    si = {}
    for key, dim in (("length", "length"), ("beam", "length"), ("draft", "length"), ("mass", "mass"),
                     ("gravity", "acceleration")):
        where = root.child(key)
        si[key] = _positive(to_si(data[key], dim, where), where)
        _in_range(si[key], where, *VESSEL_RANGES[key])
    length, beam, draft, mass, gravity = (si[k] for k in ("length", "beam", "draft", "mass", "gravity"))
    if beam >= length:
        raise ConfigError(source, root.child("beam").key, f"must be less than the length ({length:g} m), got {beam:g}")

    rb_where = root.child("rigid_body")
    rb = _mapping(data["rigid_body"], rb_where, required={"x_g", "radius_of_gyration_z"})
    x_g = _in_range(float(to_si(rb["x_g"], "length", rb_where.child("x_g"))), rb_where.child("x_g"),
                    -0.5 * length, 0.5 * length, "m (half the length either side)")
    r_z = _positive(
        to_si(rb["radius_of_gyration_z"], "length", rb_where.child("radius_of_gyration_z")),
        rb_where.child("radius_of_gyration_z"),
    )
    _in_range(r_z, rb_where.child("radius_of_gyration_z"), 0.0, length, "m (up to the length)", lo_open=True)
    for key in ("mass_matrix_bis", "damping_matrix_bis"):
        if key in data:
            entries = np.abs(_matrix3(data[key], root.child(key)))  # its type checked first: no numpy traceback
            if np.max(entries) > BIS_ENTRY_MAX:
                i, j = np.unravel_index(int(np.argmax(entries)), entries.shape)
                raise ConfigError(source, f"{root.child(key).key}[{i}][{j}]",
                                  f"{data[key][i][j]!r} is outside the accepted range "
                                  f"[-{BIS_ENTRY_MAX:g}, {BIS_ENTRY_MAX:g}] (non-dimensional)")

    bis_scale = np.diag([1.0, 1.0, length])
    mass_matrix = _matrix_choice(data, root, "mass_matrix", mass * bis_scale, bis_scale)
    damping_matrix = _matrix_choice(
        data, root, "damping_matrix", mass * math.sqrt(gravity / length) * bis_scale, bis_scale
    )

    m_where = root.child("mass_matrix_bis" if "mass_matrix_bis" in data else "mass_matrix_si")
    if not np.allclose(mass_matrix, mass_matrix.T, rtol=1e-9, atol=0.0):
        raise ConfigError(m_where.source, m_where.key, "mass matrix is not symmetric")
    if np.min(np.linalg.eigvalsh(mass_matrix)) <= 0.0:
        raise ConfigError(m_where.source, m_where.key, "mass matrix is not positive definite")
    d_where = root.child(
        "damping_matrix_bis" if "damping_matrix_bis" in data else "damping_matrix_si"
    )
    if np.min(np.linalg.eigvalsh(damping_matrix + damping_matrix.T)) < 0.0:
        raise ConfigError(
            d_where.source, d_where.key, "damping is not dissipative (D + D^T not positive semidefinite)"
        )

    fastest = float(_time_constants(mass_matrix, damping_matrix)[0])
    if fastest < MIN_TIME_CONSTANT_S:
        raise ConfigError(d_where.source, d_where.key,
                          f"the fastest time constant of M^-1 D is {fastest:.3g} s, accepted >= "
                          f"{MIN_TIME_CONSTANT_S} s (a ship's are tens of seconds)")

    inertia_z = mass * r_z**2
    rigid = np.array([[mass, 0.0, 0.0], [0.0, mass, mass * x_g], [0.0, mass * x_g, inertia_z]])
    added = mass_matrix - rigid
    if np.min(np.diag(added)) < 0.0:
        raise ConfigError(
            rb_where.source, rb_where.key,
            "rigid-body mass/inertia exceed the total mass matrix (negative added mass); "
            "check radius_of_gyration_z and x_g",
        )

    qd_where = root.child("quadratic_damping")
    qd = _mapping(data["quadratic_damping"], qd_where, required={"surge", "sway", "yaw"})
    quadratic = np.array([
        _non_negative(to_si(qd["surge"], "mass_per_length", qd_where.child("surge")), qd_where.child("surge")),
        _non_negative(to_si(qd["sway"], "mass_per_length", qd_where.child("sway")), qd_where.child("sway")),
        _non_negative(to_si(qd["yaw"], "inertia", qd_where.child("yaw")), qd_where.child("yaw")),
    ])
    for i, (dof, unit) in enumerate((("surge", "kg/m"), ("sway", "kg/m"), ("yaw", "kg*m^2"))):
        bound = QUADRATIC_PER_MASS[i] * mass_matrix[i, i]
        _in_range(float(quadratic[i]), qd_where.child(dof), 0.0, bound,
                  f"{unit} ({QUADRATIC_PER_MASS[i]:g} x the mass matrix's diagonal)")

    return Vessel(
        name=_string(data["name"], root.child("name")),
        source=_string(data["source"], root.child("source")),
        length_m=length, beam_m=beam, draft_m=draft, mass_kg=mass,
        mass_matrix=mass_matrix, rigid_body_mass_matrix=rigid, added_mass_matrix=added,
        x_g_m=x_g, damping_matrix=damping_matrix, quadratic_damping=quadratic,
        thrusters=_thrusters(data["thrusters"], root.child("thrusters")),
        windage=_windage(data["windage"], root.child("windage")),
    )


def _thrusters(raw: object, where: Where) -> ThrusterLimits:
    data = _mapping(raw, where, required={"time_constants", "min", "max", "max_rate"},
                    allowed={"time_constants", "min", "max", "max_rate", "astern_max_force_n"})
    tc = np.array(to_si(data["time_constants"], ["time"] * 3, where.child("time_constants")))
    lo = np.array(to_si(data["min"], _FORCE3, where.child("min")))
    hi = np.array(to_si(data["max"], _FORCE3, where.child("max")))
    rate = np.array(to_si(data["max_rate"], _RATE3, where.child("max_rate")))
    if np.any(tc <= 0.0):
        raise ConfigError(where.source, where.child("time_constants").key, "time constants must be > 0")
    if np.any(lo >= hi):
        raise ConfigError(where.source, where.child("min").key, "min must be below max in every DOF")
    for i in range(3):  # zero thrust is the safe state every node falls back to: it must be allowed
        if not lo[i] < 0.0 < hi[i]:
            raise ConfigError(where.source, where.child("min" if lo[i] >= 0.0 else "max").child(i).key,
                              f"min < 0 < max in every DOF (zero thrust must be possible), got min {lo[i]:g}, "
                              f"max {hi[i]:g}")
    if np.any(rate <= 0.0):
        raise ConfigError(where.source, where.child("max_rate").key, "rate limits must be > 0")
    units = ("N", "N", "N*m")
    for i in range(3):
        _in_range(float(tc[i]), where.child("time_constants").child(i), *THRUSTER_TIME_CONSTANT_S, "s")
        for key, values in (("min", lo), ("max", hi)):
            _in_range(float(values[i]), where.child(key).child(i), -THRUST_MAX[i], THRUST_MAX[i], units[i])
        _in_range(float(rate[i]), where.child("max_rate").child(i), 0.0, THRUST_RATE_MAX[i], f"{units[i]}/s",
                  lo_open=True)
    astern_where = where.child("astern_max_force_n")
    astern_limit = max(-float(lo[0]), 0.0)
    astern = data.get("astern_max_force_n")
    astern = astern_limit if astern is None else float(astern)
    if astern > astern_limit or astern <= 0.0:
        raise ConfigError(where.source, astern_where.key,
                          f"{astern:g} is outside the accepted range (0, {astern_limit:g}] N "
                          "(up to the surge bound of 'min', which must be negative)")
    return ThrusterLimits(time_constants_s=tc, min_force=lo, max_force=hi, max_rate=rate, astern_max_force_n=astern)


def _windage(raw: object, where: Where) -> Windage:
    data = _mapping(raw, where, required={"frontal_area", "lateral_area", "cx", "cy", "cn"})
    areas = {k: _in_range(to_si(data[k], "area", where.child(k)), where.child(k), 0.0, WIND_AREA_MAX_M2, "m^2")
             for k in ("frontal_area", "lateral_area")}
    # Fossen (2011, 8.1, the plant's model.py): X = -cx cos(gamma) ..., Y = cy sin(gamma) ...: cx and cy
    # are drag magnitudes (0.5-0.9 and 0.7-0.95 there), so >= 0 (a negative one made the wind
    # pull the ship upwind, issue 18); cn's sign says whether the lateral area's centre lies
    # ahead of or behind midships, so either sign is physical
    coeff = {k: _in_range(to_si(data[k], "dimensionless", where.child(k)), where.child(k),
                          0.0 if k in ("cx", "cy") else -WIND_COEFFICIENT_MAX, WIND_COEFFICIENT_MAX,
                          "(a drag coefficient: not negative)" if k in ("cx", "cy") else "")
             for k in ("cx", "cy", "cn")}
    return Windage(areas["frontal_area"], areas["lateral_area"], coeff["cx"], coeff["cy"], coeff["cn"])


def _matrix_choice(data: dict, root: Where, stem: str, bis_factor: np.ndarray,
                   bis_scale: np.ndarray) -> np.ndarray:
    bis_key, si_key = f"{stem}_bis", f"{stem}_si"
    if (bis_key in data) == (si_key in data):
        raise ConfigError(root.source, f"{root.key}.{bis_key}",
                          f"give exactly one of '{bis_key}' (non-dimensional) or '{si_key}' (SI)")
    if bis_key in data:
        bis = _matrix3(data[bis_key], root.child(bis_key))
        return bis_factor @ bis @ bis_scale
    return _matrix3(data[si_key], root.child(si_key))


def _matrix3(raw: object, where: Where) -> np.ndarray:
    ok = isinstance(raw, list) and len(raw) == 3 and all(
        isinstance(row, list) and len(row) == 3 for row in raw)
    if not ok:
        raise ConfigError(where.source, where.key, "expected a 3x3 list of lists")
    for i, row in enumerate(raw):
        for j, value in enumerate(row):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
                raise ConfigError(where.source, f"{where.key}[{i}][{j}]", f"{str(value)[:40]} is not a finite number")
    return np.array(raw, dtype=float)


def _finite(value: int | float) -> bool:
    """Finite as a float (an integer beyond the float range, e.g. 10**400, is not)."""
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _mapping(raw: object, where: Where, required: set[str], allowed: set[str] | None = None) -> dict:
    if not isinstance(raw, dict):
        raise ConfigError(where.source, where.key, "expected a mapping")
    allowed = required if allowed is None else allowed
    for key in sorted(set(raw) - allowed):
        raise ConfigError(where.source, where.child(key).key, "unknown key")
    for key in sorted(required - set(raw)):
        raise ConfigError(where.source, where.child(key).key, "missing key")
    return raw


def _string(raw: object, where: Where) -> str:
    if not isinstance(raw, str) or not raw.strip():
        raise ConfigError(where.source, where.key, "expected a non-empty string")
    return raw


def _positive(value: float, where: Where) -> float:
    if value <= 0.0:
        raise ConfigError(where.source, where.key, f"must be > 0, got {value}")
    return float(value)


def _non_negative(value: float, where: Where) -> float:
    if value < 0.0:
        raise ConfigError(where.source, where.key, f"must be >= 0, got {value}")
    return float(value)
