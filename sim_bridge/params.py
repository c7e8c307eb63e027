"""Typed simulator parameters, loaded from a TOML rig description.

The TOML file uses engineering units in unit-suffixed keys (``clearance_um``,
``mass_kg``, ``stiffness_n_per_m``); the dataclasses hold SI values (m, kg,
N/m, rad, Pa). Every key is listed in :data:`SCHEMA`; unknown keys are errors,
and physically impossible values are refused with a message naming the key and
the limit (:class:`ConfigError`, a ``ValueError``).

Conventions (docs/simulator.md): model frame x̃ down (along gravity), ỹ
horizontal, angles θ from +x̃ toward +ỹ, rotation in +θ. One bearing carries
half the rotor: ``rotor.mass_kg`` and ``imbalance.mg_mm`` are per bearing.

Infinite stiffness is written ``inf`` in TOML: ``shell.stiffness_n_per_m = inf``
is a rigidly mounted (fixed) shell, ``pads.radial_stiffness_n_per_m = inf`` a
pad without radial compliance. These limits are settings, not code forks: the
corresponding degrees of freedom are simply held at zero.

Example
-------
>>> from sim_bridge.params import load_config, apply_overrides
>>> p = load_config("rig")
>>> round(p.bearing.clearance_m * 1e6, 1)
33.0
>>> apply_overrides(p, ["bearing.clearance_um=35"]).bearing.clearance_m
3.5e-05
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "BearingParams",
    "ConfigError",
    "MAX_GRID_VALUES",
    "DAMPING_MODELS",
    "GasParams",
    "GridParams",
    "ImbalanceParams",
    "LoadParams",
    "PadParams",
    "RotorParams",
    "SCHEMA",
    "ShellParams",
    "SimParams",
    "SolverParams",
    "apply_overrides",
    "load_config",
    "params_from_dict",
    "params_to_dict",
    "parse_grid_values",
]


class ConfigError(ValueError):
    """A rig description that cannot be simulated (names the key and the limit)."""


@dataclass(frozen=True)
class RotorParams:
    """Rigid rotor, per bearing (half the rotor)."""

    mass: float  # kg, per bearing
    radius: float  # m (journal radius R)
    inner_radius: float  # m (0 for a solid rotor)
    density: float  # kg/m^3
    youngs_modulus: float  # Pa
    poisson_ratio: float
    growth: bool  # centrifugal growth on/off

    def growth_m(self, omega_rad_s: float) -> float:
        """Radial centrifugal growth (plane stress, Timoshenko & Goodier), in m.

        ``r_g = ρ ω² R / (4E) · [(1 − ν) R² + (3 + ν) Ri²]``; 0 when growth is off.
        """
        if not self.growth:
            return 0.0
        r, ri, nu = self.radius, self.inner_radius, self.poisson_ratio
        return (self.density * omega_rad_s**2 * r / (4.0 * self.youngs_modulus)
                * ((1.0 - nu) * r**2 + (3.0 + nu) * ri**2))


@dataclass(frozen=True)
class ImbalanceParams:
    """Imbalance per bearing, kg·m, and its angle.

    ``phase`` (rad) is measured in the rotation direction from the position the
    imbalance has when the tach fires: 0 = the imbalance shares the tach mark.
    """

    moment: float  # kg m
    phase: float = 0.0  # rad


@dataclass(frozen=True)
class BearingParams:
    """Tilting-pad bearing geometry (docs/simulator.md)."""

    n_pads: int
    pad_arc: float  # rad
    first_pad: float  # rad, leading edge of pad 1
    pivot_offset: float  # fraction of the arc from the leading edge
    clearance: float  # m, nominal clearance C
    preload: float  # m, preload radius rp
    shim: float  # m, split between the bearing halves
    length: float  # m, axial length L

    @property
    def clearance_m(self) -> float:
        return self.clearance

    def leading_edges(self) -> list[float]:
        """Leading-edge angle of every pad, rad."""
        return [self.first_pad + 2.0 * math.pi * k / self.n_pads for k in range(self.n_pads)]

    def pivot_angles(self) -> list[float]:
        """Pivot angle θp of every pad, rad."""
        return [t + self.pivot_offset * self.pad_arc for t in self.leading_edges()]


@dataclass(frozen=True)
class PadParams:
    """Pad dynamics; per-pad tuples have one value per pad."""

    mass: float  # kg
    tilt_inertia: float  # kg m^2
    tilt_stiffness: float  # N m / rad
    radial_stiffness: tuple[float, ...]  # N/m, beam (inf = no radial compliance)
    damper_stiffness: tuple[float, ...]  # N/m, behind-pad damper (adds to k_delta)
    damper_loss_factor: tuple[float, ...]  # structural loss factor of the damper
    radial_damping: tuple[float, ...]  # N s/m, explicit viscous damping
    loss_ref_hz: float  # reference frequency of the structural damping model
    damping_model: str = "maxwell"  # "maxwell" (causal constant loss) | "reference" (c = ηk/ω_r)

    def k_delta(self) -> tuple[float, ...]:
        """Total radial stiffness k_δ = k_beam + k_damper per pad, N/m."""
        return tuple(k + kd for k, kd in zip(self.radial_stiffness, self.damper_stiffness,
                                             strict=True))

    def c_delta(self) -> tuple[float, ...]:
        """Viscous radial damping per pad, N s/m: c_explicit, plus η k_damper / ω_ref
        with ``damping_model = "reference"`` (the Maxwell model adds internal DOFs
        instead, :mod:`sim_bridge.damping`)."""
        if self.damping_model != "reference":
            return tuple(self.radial_damping)
        w = 2.0 * math.pi * self.loss_ref_hz
        return tuple(eta * kd / w + c for kd, eta, c in
                     zip(self.damper_stiffness, self.damper_loss_factor, self.radial_damping,
                         strict=True))


@dataclass(frozen=True)
class ShellParams:
    """Bearing shell: fixed (stiffness inf) or elastically supported."""

    mass: float  # kg
    stiffness: float  # N/m (inf = fixed shell)
    loss_factor: float
    damping: float  # N s/m, explicit viscous damping
    loss_ref_hz: float
    damping_model: str = "maxwell"  # "maxwell" | "reference", as PadParams

    @property
    def fixed(self) -> bool:
        return math.isinf(self.stiffness)

    def c_shell(self) -> float:
        """Viscous shell damping, N s/m (0 for a fixed shell): c_explicit, plus
        η k_BS / ω_ref with ``damping_model = "reference"``."""
        if self.fixed:
            return 0.0
        if self.damping_model != "reference":
            return self.damping
        return self.loss_factor * self.stiffness / (2.0 * math.pi * self.loss_ref_hz) + self.damping


@dataclass(frozen=True)
class GasParams:
    viscosity: float  # Pa s
    ambient_pressure: float  # Pa


@dataclass(frozen=True)
class LoadParams:
    gravity: float  # m/s^2 along +x̃
    force_x: float  # N, static external load on the half rotor, model frame
    force_y: float  # N


@dataclass(frozen=True)
class GridParams:
    n_theta: int  # nodes per pad in θ (edges included)
    n_z: int  # nodes per half pad in Z (mid-plane and edge included)


@dataclass(frozen=True)
class SolverParams:
    steps_per_rev: int  # minimum implicit time steps per revolution
    max_step: float  # s, upper bound on the time step (resolves the fast pad modes)
    newton_tol: float  # on max |ΔP| and max |Δq|/C (update size)
    newton_max_iter: int
    couette_shear: bool  # Couette shear on pad translation


@dataclass(frozen=True)
class SimParams:
    """Complete, validated description of one bearing of the rig."""

    rotor: RotorParams
    imbalance: ImbalanceParams
    bearing: BearingParams
    pads: PadParams
    shell: ShellParams
    gas: GasParams
    load: LoadParams
    grid: GridParams
    solver: SolverParams
    name: str = field(default="", compare=False)

    def omega(self, speed_rpm: float) -> float:
        return speed_rpm * 2.0 * math.pi / 60.0

    def bearing_number(self, speed_rpm: float) -> float:
        """Λ = (6 μ ω / pa)(R/C)²."""
        r, c = self.rotor.radius, self.bearing.clearance
        return 6.0 * self.gas.viscosity * self.omega(speed_rpm) / self.gas.ambient_pressure \
            * (r / c) ** 2

    def check_speed(self, speed_rpm: float) -> None:
        """Refuse a speed at which the centred, grown rotor would touch a pad."""
        if not (math.isfinite(speed_rpm) and speed_rpm > 0.0):
            raise ConfigError(f"speed_rpm must be finite and > 0 (got {speed_rpm!r})")
        rg = self.rotor.growth_m(self.omega(speed_rpm))
        csb = self.bearing.clearance - self.bearing.preload
        if rg >= csb:
            raise ConfigError(
                f"rotor.growth: centrifugal growth {rg * 1e6:.2f} um at "
                f"{speed_rpm / 1e3:.1f} krpm reaches the set-bore clearance "
                f"C - rp = {csb * 1e6:.2f} um (the limit); lower the speed or set "
                "rotor.growth = false")


# --------------------------------------------------------------------------- schema
# TOML key -> (field name, scale to SI, kind, default). kind: "float", "int", "bool",
# "pads" (scalar or one value per pad), "str".
_DEG = math.pi / 180.0
DAMPING_MODELS = ("maxwell", "reference")
"""Structural damping models (:mod:`sim_bridge.damping`)."""
SCHEMA: dict[str, dict[str, tuple[str, float, str, Any]]] = {
    "rotor": {
        "mass_kg": ("mass", 1.0, "float", None),
        "diameter_mm": ("radius", 0.5e-3, "float", None),
        "inner_diameter_mm": ("inner_radius", 0.5e-3, "float", 0.0),
        "density_kg_per_m3": ("density", 1.0, "float", 7900.0),
        "youngs_modulus_gpa": ("youngs_modulus", 1e9, "float", 193.0),
        "poisson_ratio": ("poisson_ratio", 1.0, "float", 0.29),
        "growth": ("growth", 1.0, "bool", True),
    },
    "imbalance": {
        "mg_mm": ("moment", 1e-9, "float", 0.0),
        "phase_deg": ("phase", _DEG, "float", 0.0),
    },
    "bearing": {
        "n_pads": ("n_pads", 1.0, "int", 4),
        "pad_arc_deg": ("pad_arc", _DEG, "float", None),
        "first_pad_deg": ("first_pad", _DEG, "float", 0.0),
        "pivot_offset": ("pivot_offset", 1.0, "float", 0.5),
        "clearance_um": ("clearance", 1e-6, "float", None),
        "preload_um": ("preload", 1e-6, "float", 0.0),
        "shim_um": ("shim", 1e-6, "float", 0.0),
        "length_mm": ("length", 1e-3, "float", None),
    },
    "pads": {
        "mass_kg": ("mass", 1.0, "float", None),
        "tilt_inertia_kg_m2": ("tilt_inertia", 1.0, "float", None),
        "tilt_stiffness_n_m_per_rad": ("tilt_stiffness", 1.0, "float", 0.0),
        "radial_stiffness_n_per_m": ("radial_stiffness", 1.0, "pads", math.inf),
        "damper_stiffness_n_per_m": ("damper_stiffness", 1.0, "pads", 0.0),
        "damper_loss_factor": ("damper_loss_factor", 1.0, "pads", 0.0),
        "radial_damping_n_s_per_m": ("radial_damping", 1.0, "pads", 0.0),
        "loss_ref_hz": ("loss_ref_hz", 1.0, "float", 500.0),
        "damping_model": ("damping_model", 1.0, "str", "maxwell"),
    },
    "shell": {
        "mass_kg": ("mass", 1.0, "float", 0.0),
        "stiffness_n_per_m": ("stiffness", 1.0, "float", math.inf),
        "loss_factor": ("loss_factor", 1.0, "float", 0.0),
        "damping_n_s_per_m": ("damping", 1.0, "float", 0.0),
        "loss_ref_hz": ("loss_ref_hz", 1.0, "float", 500.0),
        "damping_model": ("damping_model", 1.0, "str", "maxwell"),
    },
    "gas": {
        "viscosity_pa_s": ("viscosity", 1.0, "float", 1.85e-5),
        "ambient_pressure_pa": ("ambient_pressure", 1.0, "float", 101325.0),
    },
    "load": {
        "gravity_m_per_s2": ("gravity", 1.0, "float", 9.81),
        "x_n": ("force_x", 1.0, "float", 0.0),
        "y_n": ("force_y", 1.0, "float", 0.0),
    },
    "grid": {
        "n_theta": ("n_theta", 1.0, "int", 13),
        "n_z": ("n_z", 1.0, "int", 8),
    },
    "solver": {
        "steps_per_rev": ("steps_per_rev", 1.0, "int", 100),
        "max_step_us": ("max_step", 1e-6, "float", 150.0),
        "newton_tol": ("newton_tol", 1.0, "float", 1e-6),
        "newton_max_iter": ("newton_max_iter", 1.0, "int", 1),
        "couette_shear": ("couette_shear", 1.0, "bool", True),
    },
}
_SECTION_CLASS = {
    "rotor": RotorParams, "imbalance": ImbalanceParams, "bearing": BearingParams,
    "pads": PadParams, "shell": ShellParams, "gas": GasParams, "load": LoadParams,
    "grid": GridParams, "solver": SolverParams,
}
_TOP_LEVEL = {"name", "description"}


def _where(source: str, key: str) -> str:
    return f"{source}: {key}" if source else key


def _convert(source: str, key: str, value: Any, kind: str, n_pads: int) -> Any:
    where = _where(source, key)
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false (got {value!r})")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string (got {value!r})")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer (got {value!r})")
        return value
    if kind == "pads":
        vals = value if isinstance(value, list) else [value] * n_pads
        if len(vals) != n_pads:
            raise ConfigError(f"{where} needs one value per pad ({n_pads}), got {len(vals)}")
        return tuple(_convert(source, key, v, "float", n_pads) for v in vals)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where} must be a number (got {value!r})")
    value = float(value)
    if math.isnan(value):
        raise ConfigError(f"{where} must not be NaN")
    return value


def params_from_dict(data: dict[str, Any], *, source: str = "") -> SimParams:
    """Build and validate :class:`SimParams` from a TOML-shaped dict.

    Raises
    ------
    ConfigError
        Unknown section or key, wrong type, missing required key, or a physically
        impossible value (the message names the key and the limit).
    """
    unknown = set(data) - set(SCHEMA) - _TOP_LEVEL
    if unknown:
        raise ConfigError(f"{source or 'config'}: unknown section(s) {sorted(unknown)}; "
                          f"allowed: {sorted(SCHEMA)}")
    bearing_raw = data.get("bearing", {})
    n_pads = bearing_raw.get("n_pads", 4) if isinstance(bearing_raw, dict) else 4
    if isinstance(n_pads, bool) or not isinstance(n_pads, int) or n_pads < 1:
        raise ConfigError(f"{_where(source, 'bearing.n_pads')} must be an integer >= 1 "
                          f"(got {n_pads!r})")
    sections: dict[str, Any] = {}
    for sec, keys in SCHEMA.items():
        raw = data.get(sec, {})
        if not isinstance(raw, dict):
            raise ConfigError(f"{_where(source, sec)} must be a table")
        bad = set(raw) - set(keys)
        if bad:
            raise ConfigError(f"{_where(source, sec + '.' + sorted(bad)[0])}: unknown key; "
                              f"allowed in [{sec}]: {sorted(keys)}")
        kwargs = {}
        for key, (fname, scale, kind, default) in keys.items():
            full = f"{sec}.{key}"
            if key in raw:
                v = _convert(source, full, raw[key], kind, n_pads)
            elif default is None:
                raise ConfigError(f"{_where(source, full)} is required")
            else:
                v = _convert(source, full, default, kind, n_pads)
            if kind == "pads":
                v = tuple(x * scale for x in v)
            elif kind == "float":
                v = v * scale
            kwargs[fname] = v
        sections[sec] = _SECTION_CLASS[sec](**kwargs)
    params = SimParams(**sections, name=str(data.get("name", "")))
    _validate(params, source)
    return params


def _validate(p: SimParams, source: str) -> None:
    def fail(key: str, msg: str) -> None:
        raise ConfigError(f"{_where(source, key)} {msg}")

    def shown(key: str, v: float) -> str:
        # the offending value in the key's own unit (clearance_um: µm), not in SI
        sec, name = key.split(".")
        return f"{v / SCHEMA[sec][name][1]:.6g}"

    def positive(key: str, v: float) -> None:
        if not (v > 0.0 and math.isfinite(v)):
            fail(key, f"must be finite and > 0 (got {shown(key, v)})")

    def nonneg(key: str, v: float, allow_inf: bool = False) -> None:
        if not (v >= 0.0) or (math.isinf(v) and not allow_inf):
            fail(key, f"must be >= 0 (got {shown(key, v)})")

    r, b, pads, sh = p.rotor, p.bearing, p.pads, p.shell
    positive("rotor.mass_kg", r.mass)
    positive("rotor.diameter_mm", r.radius)
    nonneg("rotor.inner_diameter_mm", r.inner_radius)
    if r.inner_radius >= r.radius:
        fail("rotor.inner_diameter_mm", f"must be < rotor.diameter_mm = {2e3 * r.radius:g}")
    positive("rotor.density_kg_per_m3", r.density)
    positive("rotor.youngs_modulus_gpa", r.youngs_modulus)
    if not -1.0 < r.poisson_ratio < 0.5:
        fail("rotor.poisson_ratio", f"must be in (-1, 0.5) (got {r.poisson_ratio})")
    nonneg("imbalance.mg_mm", p.imbalance.moment)
    if not math.isfinite(p.imbalance.phase):
        fail("imbalance.phase_deg", f"must be finite (got {p.imbalance.phase!r})")
    positive("bearing.pad_arc_deg", b.pad_arc)
    limit = 360.0 / b.n_pads
    if math.degrees(b.pad_arc) > limit + 1e-9:
        fail("bearing.pad_arc_deg", f"= {math.degrees(b.pad_arc):g} makes the pads overlap: "
             f"with {b.n_pads} pads the arc must be <= 360/n_pads = {limit:g} deg")
    if not 0.0 < b.pivot_offset < 1.0:
        fail("bearing.pivot_offset", f"must be in (0, 1) (got {b.pivot_offset})")
    positive("bearing.clearance_um", b.clearance)
    nonneg("bearing.preload_um", b.preload)
    if b.preload >= b.clearance:
        fail("bearing.preload_um", f"= {b.preload * 1e6:g} must be < bearing.clearance_um "
             f"= {b.clearance * 1e6:g} (preload >= clearance closes the pad at its pivot)")
    nonneg("bearing.shim_um", b.shim)
    positive("bearing.length_mm", b.length)
    positive("pads.mass_kg", pads.mass)
    positive("pads.tilt_inertia_kg_m2", pads.tilt_inertia)
    nonneg("pads.tilt_stiffness_n_m_per_rad", pads.tilt_stiffness)
    for k in pads.radial_stiffness:
        if not k > 0.0:
            fail("pads.radial_stiffness_n_per_m", f"must be > 0 or inf (got {k!r})")
    for k in pads.damper_stiffness:
        nonneg("pads.damper_stiffness_n_per_m", k)
    for v in pads.damper_loss_factor:
        nonneg("pads.damper_loss_factor", v)
    for v in pads.radial_damping:
        nonneg("pads.radial_damping_n_s_per_m", v)
    positive("pads.loss_ref_hz", pads.loss_ref_hz)
    nonneg("shell.stiffness_n_per_m", sh.stiffness, allow_inf=True)
    if not sh.fixed:
        positive("shell.mass_kg", sh.mass)
        positive("shell.stiffness_n_per_m", sh.stiffness)
    else:
        nonneg("shell.mass_kg", sh.mass)
    nonneg("shell.loss_factor", sh.loss_factor)
    nonneg("shell.damping_n_s_per_m", sh.damping)
    positive("shell.loss_ref_hz", sh.loss_ref_hz)
    for key, v in (("pads.damping_model", pads.damping_model),
                   ("shell.damping_model", sh.damping_model)):
        if v not in DAMPING_MODELS:
            fail(key, f"must be one of {list(DAMPING_MODELS)} (got {v!r})")
    positive("gas.viscosity_pa_s", p.gas.viscosity)
    positive("gas.ambient_pressure_pa", p.gas.ambient_pressure)
    nonneg("load.gravity_m_per_s2", p.load.gravity)
    for key, v in (("load.x_n", p.load.force_x), ("load.y_n", p.load.force_y)):
        if not math.isfinite(v):
            fail(key, f"must be finite (got {v!r})")
    if p.grid.n_theta < 4:
        fail("grid.n_theta", f"must be >= 4 (got {p.grid.n_theta})")
    if p.grid.n_z < 3:
        fail("grid.n_z", f"must be >= 3 (got {p.grid.n_z})")
    if p.solver.steps_per_rev < 8:
        fail("solver.steps_per_rev", f"must be >= 8 (got {p.solver.steps_per_rev})")
    positive("solver.max_step_us", p.solver.max_step)
    positive("solver.newton_tol", p.solver.newton_tol)
    if p.solver.newton_max_iter < 1:
        fail("solver.newton_max_iter", f"must be >= 1 (got {p.solver.newton_max_iter})")


def params_to_dict(params: SimParams) -> dict[str, Any]:
    """Inverse of :func:`params_from_dict`: TOML-shaped dict in engineering units."""
    out: dict[str, Any] = {"name": params.name} if params.name else {}
    for sec, keys in SCHEMA.items():
        obj = getattr(params, sec)
        d: dict[str, Any] = {}
        for key, (fname, scale, kind, _default) in keys.items():
            v = getattr(obj, fname)
            if kind == "pads":
                d[key] = [x / scale for x in v]
            elif kind == "float":
                d[key] = v / scale
            else:
                d[key] = v
        out[sec] = d
    return out


def _config_path(name_or_path: str | Path) -> tuple[str, bytes]:
    p = Path(name_or_path)
    if p.suffix == "" and not p.exists():
        res = resources.files("sim_bridge") / "configs" / f"{p.name}.toml"
        if not res.is_file():
            raise ConfigError(f"no config file {name_or_path!r} and no bundled config of that "
                              "name (bundled: rig, flexible_shell_study)")
        return f"{p.name}.toml", res.read_bytes()
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    return str(p), p.read_bytes()


def load_config(name_or_path: str | Path) -> SimParams:
    """Load a TOML rig description (a path, or a bundled name: ``rig``, ``flexible_shell_study``).

    Raises
    ------
    ConfigError
        The file is missing or not TOML, or a key is unknown or impossible.
    """
    source, raw = _config_path(name_or_path)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    return params_from_dict(data, source=source)


MAX_GRID_VALUES = 10_000
"""Most values one ``START:STOP:STEP`` grid may hold (a typo in STEP must not queue
millions of runs)."""


def parse_grid_values(text: str, option: str) -> list[float]:
    """``START:STOP:STEP`` (STOP included when on the grid) or a comma list → the values.

    The one parser of the grids users type (``--speeds-krpm``, ``--freq-ratios``,
    ``--vary KEY=...``); each caller checks the values' own limits. Raises
    :class:`ConfigError` naming ``option`` and what is allowed.

    >>> parse_grid_values("5:11:2", "--speeds-krpm")
    [5.0, 7.0, 9.0, 11.0]
    >>> parse_grid_values("0.5, 1,2", "--freq-ratios")
    [0.5, 1.0, 2.0]
    """
    text = text.strip()
    expected = (f"{option} {text!r}: expected START:STOP:STEP with STEP > 0 and STOP >= START, "
                "or a comma-separated list of numbers")
    try:
        parts = [float(v) for v in text.split(":")] if ":" in text else \
            [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(expected) from None
    if not all(math.isfinite(v) for v in parts):
        raise ConfigError(f"{option} {text!r}: every value must be a finite number")
    if ":" not in text:
        if not parts:
            raise ConfigError(f"{option} {text!r}: the range is empty (no value given)")
        if len(parts) > MAX_GRID_VALUES:
            raise ConfigError(f"{option} {text!r}: {len(parts)} values; at most {MAX_GRID_VALUES}")
        return parts
    if len(parts) != 3:
        raise ConfigError(expected)
    start, stop, step = parts
    if not step > 0.0:
        raise ConfigError(f"{option} {text!r}: STEP must be > 0 (got {step:g})")
    if stop < start:
        raise ConfigError(f"{option} {text!r}: the range is empty (STOP < START)")
    count = (stop - start) / step + 1e-9
    if not count < MAX_GRID_VALUES:
        raise ConfigError(f"{option} {text!r}: {count:.3g} values; at most {MAX_GRID_VALUES} "
                          "(use a larger STEP)")
    return [start + k * step for k in range(int(math.floor(count)) + 1)]


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(params: SimParams, overrides: list[str] | tuple[str, ...]) -> SimParams:
    """Return a copy with ``section.key=value`` overrides (TOML syntax for the value).

    >>> p = apply_overrides(load_config("rig"), ["shell.stiffness_n_per_m=inf"])
    >>> p.shell.fixed
    True
    """
    data = params_to_dict(params)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r} must look like section.key=value")
        key, text = (s.strip() for s in item.split("=", 1))
        if key.count(".") != 1:
            raise ConfigError(f"override key {key!r} must be section.key, e.g. bearing.clearance_um")
        sec, k = key.split(".")
        if sec not in SCHEMA:
            raise ConfigError(f"override {key}: unknown section {sec!r}; allowed: {sorted(SCHEMA)}")
        if k not in SCHEMA[sec]:
            raise ConfigError(f"override {key}: unknown key; allowed in [{sec}]: "
                              f"{sorted(SCHEMA[sec])}")
        data[sec][k] = _parse_value(text)
    return dataclasses.replace(params_from_dict(data, source="overrides"), name=params.name)
