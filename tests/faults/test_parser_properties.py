"""Property-based tests (Hypothesis) of every parser of user input.

Whatever the user types or a file holds, a parser either returns a valid value
-- finite, in range, in the right unit -- or raises its ValueError subclass with
one line that names the field.  Never another exception, never inf/NaN, never a
value silently in another unit.
"""

from __future__ import annotations

import math
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from calibration.points import MAX_GAP_MM, MULTIMETER_MAX_V, CalibrationInputError, read_points_csv
from postproc.legacy import FLOAT32_MAX, LegacyFileError, read_fft, read_tsig
from postproc.phase import zeta_from_text
from sim_bridge.params import SCHEMA, ConfigError, apply_overrides, load_config, params_from_dict
from sim_bridge.sweep import parse_speeds_krpm

from ..postproc.legacy_files import fft_table, tsig_table

FAST = settings(max_examples=100, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# Numbers as users and corrupt files write them: ordinary, huge, tiny, signed, special.
number_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1e6, max_value=1e6).map(lambda v: f"{v:g}"),
    st.sampled_from(["1e308", "-1e308", "1e39", "3.5e38", "1e-320", "nan", "inf", "-inf",
                     "+0", "-0", "0x10", "1_000", "", " ", "1e", "١٢", "1,5"]),
    st.text(alphabet=string.digits + "+-.eE", min_size=1, max_size=8),
)
any_text = st.text(max_size=40)


def one_line(err: BaseException) -> str:
    text = str(err)
    assert "\n" not in text and text.strip(), repr(text)
    return text


# ---------------------------------------------------------------- rigsim --speeds-krpm


@FAST
@given(st.one_of(any_text, st.builds(lambda a, b, c: f"{a}:{b}:{c}", number_text, number_text,
                                     number_text),
                 st.lists(number_text, min_size=1, max_size=4).map(",".join)))
def test_parse_speeds_krpm___any_text___positive_finite_rpm_or_one_line_error(text) -> None:
    try:
        rpm = parse_speeds_krpm(text)
    except ValueError as err:
        assert one_line(err).startswith("--speeds-krpm ")
        return
    assert rpm and all(math.isfinite(s) and s > 0 for s in rpm)
    assert len(rpm) <= 10_000


@FAST
@given(st.floats(min_value=0.001, max_value=1e4), st.integers(min_value=0, max_value=50),
       st.floats(min_value=0.01, max_value=100.0))
def test_parse_speeds_krpm___range___krpm_times_1000_start_to_stop(start, n, step) -> None:
    stop = start + n * step
    rpm = parse_speeds_krpm(f"{start!r}:{stop!r}:{step!r}")
    assert rpm[0] == pytest.approx(start * 1000.0)
    assert rpm[-1] <= stop * 1000.0 * (1 + 1e-9)
    assert len(rpm) in (n, n + 1)


# ---------------------------------------------------------------- postproc --zeta


@FAST
@given(st.one_of(any_text, st.lists(st.builds(lambda r, v: f"{r}={v}",
                                              st.sampled_from(["FH", "FV", "RH", "RV", "XX", ""]),
                                              number_text), max_size=5).map(",".join)))
def test_zeta_from_text___any_text___finite_degrees_or_one_line_error(text) -> None:
    try:
        zeta = zeta_from_text(text)
    except ValueError as err:
        assert one_line(err).startswith("--zeta entry ")
        return
    assert set(zeta) <= {"FH", "FV", "RH", "RV"}
    assert all(math.isfinite(v) for v in zeta.values())


# ---------------------------------------------------------------- rigsim --set KEY=VALUE

_RIG = load_config("rig")
_KEYS = sorted(f"{sec}.{key}" for sec, keys in SCHEMA.items() for key in keys)


@FAST
@given(st.one_of(st.sampled_from(_KEYS), any_text),
       st.one_of(number_text, any_text, st.sampled_from(["true", "[1, 2]", "'x'", "{a=1}"])))
def test_apply_overrides___any_key_and_value___valid_params_or_one_line_error(key, value) -> None:
    try:
        params = apply_overrides(_RIG, [f"{key}={value}"])
    except ConfigError as err:
        text = one_line(err)
        assert key.strip() in text or "section.key" in text or "override" in text
        return
    sec, name = key.strip().split(".")
    fname, scale, kind, _ = SCHEMA[sec][name]
    got = getattr(getattr(params, sec), fname)
    values = got if isinstance(got, tuple) else (got,)
    assert not any(isinstance(v, float) and math.isnan(v) for v in values)


@FAST
@given(st.sampled_from([k for k in _KEYS if SCHEMA[k.split(".")[0]][k.split(".")[1]][2] == "float"]),
       st.floats(min_value=-1e3, max_value=1e3, allow_nan=False).filter(lambda v: v != 0))
def test_apply_overrides___float_key___si_value_is_typed_value_times_unit_or_error_in_key_unit(
    key, value
) -> None:
    """No unit mix-up either way: a µm key holds value·1e-6 m, and a refusal
    quotes the value in the key's own unit, as typed."""
    sec, name = key.split(".")
    fname, scale, _, _ = SCHEMA[sec][name]
    try:
        params = apply_overrides(_RIG, [f"{key}={value!r}"])
    except ConfigError as err:
        text = one_line(err)
        if f"{key} must" in text and "(got " in text:
            got = text.rsplit("(got ", 1)[1].rstrip(")")
            assert float(got) == pytest.approx(value, rel=1e-5), text
        return
    assert getattr(getattr(params, sec), fname) == pytest.approx(value * scale, rel=1e-12)


# ---------------------------------------------------------------- TOML configs

toml_value = st.one_of(st.floats(), st.integers(min_value=-10**6, max_value=10**6), st.booleans(),
                       st.text(max_size=5), st.lists(st.floats(), max_size=5))


@FAST
@given(st.dictionaries(
    st.one_of(st.sampled_from(sorted(SCHEMA)), st.text(max_size=5)),
    st.one_of(st.dictionaries(st.one_of(st.sampled_from(sorted({k for v in SCHEMA.values()
                                                                  for k in v})),
                                        st.text(max_size=5)), toml_value, max_size=6),
              toml_value),
    max_size=5))
def test_params_from_dict___any_toml_shape___valid_params_or_one_line_error(data) -> None:
    base = {sec: dict(vals) for sec, vals in _rig_dict().items() if isinstance(vals, dict)}
    for sec, vals in data.items():
        if isinstance(vals, dict) and isinstance(base.get(sec), dict):
            base[sec].update(vals)
        else:
            base[sec] = vals
    try:
        params = params_from_dict(base, source="cfg.toml")
    except ConfigError as err:
        assert one_line(err).startswith("cfg.toml")
        return
    for sec in SCHEMA:
        for v in vars(getattr(params, sec)).values():
            for x in v if isinstance(v, tuple) else (v,):
                assert not (isinstance(x, float) and math.isnan(x))


def _rig_dict() -> dict:
    from sim_bridge.params import params_to_dict

    return params_to_dict(_RIG)


@FAST
@given(st.text(max_size=200))
def test_load_config___any_file_text___params_or_one_line_error(tmp_path_factory, text) -> None:
    path = tmp_path_factory.mktemp("toml") / "cfg.toml"
    path.write_text(text, encoding="utf-8")
    try:
        load_config(path)
    except ConfigError as err:
        assert one_line(err).startswith(str(path))


# ---------------------------------------------------------------- legacy TSIG / FFT lines


def _cells(table: np.ndarray) -> list[list[str]]:
    return [[f"{v:.6f}" for v in row] for row in table]


_TSIG = _cells(tsig_table(n=40))
_FFT = _cells(fft_table(n=30))


def _check_tsig(path: Path) -> None:
    try:
        data = read_tsig(path)
    except LegacyFileError as err:
        assert one_line(err).startswith(path.name)
        return
    assert math.isfinite(data.sync_hz) and 0 <= data.sync_hz <= data.sample_rate_hz / 2
    for arr in (data.tach, *data.probes_um.values()):
        assert np.all(np.isfinite(arr.astype(np.float32)))  # what the recording stores
    for arr in data.probes_um.values():
        assert np.all(np.isfinite((arr * 1e-6).astype(np.float32)))
        assert np.all(np.abs(arr) <= 10_000.0)


@FAST
@given(st.integers(0, 39), st.integers(0, 11), number_text)
def test_read_tsig___one_cell_replaced___valid_table_or_error_with_line(tmp_path_factory, row, col,
                                                                        token) -> None:
    cells = [list(r) for r in _TSIG]
    cells[row][col] = token
    path = tmp_path_factory.mktemp("tsig") / "TSIG_data_0001.txt"
    path.write_text("\n".join("\t".join(r) for r in cells) + "\n", encoding="utf-8")
    _check_tsig(path)


@FAST
@given(st.lists(st.text(alphabet=string.printable, max_size=80), max_size=6))
def test_read_tsig___arbitrary_lines___valid_table_or_one_line_error(tmp_path_factory, lines) -> None:
    path = tmp_path_factory.mktemp("tsig") / "TSIG_data_0002.txt"
    path.write_text("\n".join(lines), encoding="utf-8")
    _check_tsig(path)


@FAST
@given(st.integers(0, 29), st.integers(0, 9), number_text)
def test_read_fft___one_cell_replaced___valid_table_or_error_with_line(tmp_path_factory, row, col,
                                                                       token) -> None:
    cells = [list(r) for r in _FFT]
    cells[row][col] = token
    path = tmp_path_factory.mktemp("fft") / "FFT_data_0001.txt"
    path.write_text("\n".join("\t".join(r) for r in cells) + "\n", encoding="utf-8")
    try:
        data = read_fft(path)
    except LegacyFileError as err:
        assert one_line(err).startswith(path.name)
        return
    assert np.all(np.abs(data.freq_hz) <= FLOAT32_MAX)
    for amp in data.amp_um.values():
        assert np.all(np.isfinite(amp)) and np.all(np.abs(amp) <= 10_000.0)


# ---------------------------------------------------------------- calibration CSVs


@FAST
@given(st.sampled_from(["gap_mm,volts", "micrometer_mm,volts", "gap_mm,volts,std_v,n_samples",
                        "volts", "x,y"]),
       st.lists(st.lists(number_text, min_size=1, max_size=4).map(",".join), max_size=6),
       st.sampled_from(["multimeter", "daq"]))
def test_read_points_csv___any_rows___valid_points_or_one_line_error(tmp_path_factory, header, rows,
                                                                     method) -> None:
    path = tmp_path_factory.mktemp("cal") / "points.csv"
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    try:
        table = read_points_csv(path, method=method)
    except CalibrationInputError as err:
        text = one_line(err)
        assert text.startswith(str(path)), text
        assert len(text) < 400  # no 310-digit numbers
        return
    gaps = [p.gap_mm for p in table.points]
    assert all(math.isfinite(g) and 0 <= g <= 2 * MAX_GAP_MM for g in gaps)
    assert gaps == sorted(gaps) and len(set(gaps)) == len(gaps)
    limit = MULTIMETER_MAX_V if method == "multimeter" else 10.0
    assert all(math.isfinite(p.volts) and abs(p.volts) <= limit for p in table.points)


@FAST
@given(st.lists(st.tuples(st.floats(min_value=0, max_value=MAX_GAP_MM),
                          st.floats(min_value=-MULTIMETER_MAX_V, max_value=MULTIMETER_MAX_V)),
                min_size=3, max_size=12))
def test_calibrate___any_accepted_points___finite_fit_or_one_line_error(points) -> None:
    """What the parser accepts, the fit turns into finite numbers or a clear refusal."""
    from calibration.fit import calibrate
    from calibration.points import points_from_gaps

    gaps = sorted({round(g, 3) for g, _ in points})
    assume(len(gaps) >= 3)
    try:
        pts = points_from_gaps(gaps, [v for _, v in points[: len(gaps)]] +
                               [1.0] * (len(gaps) - len(points[: len(gaps)])))
        result = calibrate(pts)
    except ValueError as err:
        one_line(err)
        return
    f = result.fit
    assert all(math.isfinite(x) for x in (f.slope_v_per_mm, f.intercept_v))
