"""Points from micrometer readings or gaps, and the bad input they refuse."""

from __future__ import annotations

import io

import pytest

from calibration.points import (
    CalibrationInputError,
    points_from_gaps,
    points_from_micrometer,
    read_points_csv,
)


def test_points_from_micrometer___falling_readings___gaps_add_absolute_steps() -> None:
    pts = points_from_micrometer([5.0, 4.9, 4.75, 4.5], [0.4, 1.9, 3.5, 6.2])
    # gap_n = gap_(n-1) + |Δ reading|, starting at the 0.0127 mm shim
    assert [round(p.gap_mm, 6) for p in pts] == [0.0127, 0.1127, 0.2627, 0.5127]
    assert [p.index for p in pts] == [1, 2, 3, 4]
    assert pts[2].micrometer_mm == 4.75


def test_points_from_micrometer___rising_readings_and_initial_gap___same_gaps() -> None:
    pts = points_from_micrometer([1.0, 1.1, 1.25], [0.4, 1.9, 3.5], initial_gap_mm=0.05)
    assert [round(p.gap_mm, 6) for p in pts] == [0.05, 0.15, 0.3]


def test_points_from_micrometer___repeated_reading___names_the_point() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 3: micrometer reading 4\.9 mm repeats"):
        points_from_micrometer([5.0, 4.9, 4.9], [0.4, 1.9, 2.0])


def test_points_from_micrometer___reversed_reading___names_point_and_direction() -> None:
    with pytest.raises(CalibrationInputError,
                       match=r"point 4: micrometer reading 4\.85 mm reverses direction "
                             r"\(readings were falling"):
        points_from_micrometer([5.0, 4.9, 4.8, 4.85], [0.4, 1.9, 3.0, 3.5])


def test_points_from_micrometer___negative_initial_gap___refused() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 1: initial gap -0\.01 mm is negative"):
        points_from_micrometer([5.0, 4.9, 4.8], [0.4, 1.9, 3.0], initial_gap_mm=-0.01)


def test_points_from_gaps___negative_gap___names_the_point() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 1: gap -0\.05 mm is negative"):
        points_from_gaps([-0.05, 0.1, 0.2], [0.1, 1.0, 2.0])


def test_points_from_gaps___decreasing_gap___refused() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 3: gap 0\.15 mm is smaller than"):
        points_from_gaps([0.1, 0.2, 0.15], [1.0, 2.0, 3.0])


def test_daq_voltage___at_10v_limit___refused_naming_point() -> None:
    with pytest.raises(CalibrationInputError,
                       match=r"point 3: DAQ voltage -9\.980 V is at the ±10 V input limit"):
        points_from_gaps([0.1, 0.5, 0.9], [-1.0, -5.4, -9.98], method="daq")


def test_multimeter_voltage___beyond_10v___accepted_up_to_supply() -> None:
    pts = points_from_gaps([0.1, 1.0, 1.9], [-1.0, -10.9, -20.3], method="multimeter")
    assert pts[-1].volts == -20.3
    with pytest.raises(CalibrationInputError, match=r"point 3: multimeter voltage -31\.000 V is "
                                                    r"beyond the proximitor's −24 V supply"):
        points_from_gaps([0.1, 1.0, 1.9], [-1.0, -10.9, -31.0])


def test_nan_voltage___refused_naming_point() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 2: voltage is nan"):
        points_from_gaps([0.1, 0.2, 0.3], [1.0, float("nan"), 3.0])


def _csv(text: str) -> io.StringIO:
    s = io.StringIO(text)
    s.name = "pts.csv"
    return s


def test_read_points_csv___micrometer_with_daq_stats___kept() -> None:
    table = read_points_csv(_csv(
        "# stage on rig, probe FH-0421\n"
        "micrometer_mm,volts,std_v,n_samples\n"
        "5.000,-0.41,0.004,1000\n"
        "4.900,-1.96,0.004,1000\n"
        "\n"
        "4.800,-3.09,,\n"
    ), method="daq")
    assert table.gap_column == "micrometer_mm"
    assert [p.line for p in table.points] == [3, 4, 6]
    assert table.points[0].std_v == 0.004 and table.points[0].n_samples == 1000
    assert table.points[2].std_v is None
    assert round(table.points[2].gap_mm, 6) == 0.2127


def test_read_points_csv___text_in_volts___names_file_line_and_field() -> None:
    with pytest.raises(CalibrationInputError,
                       match=r"pts\.csv line 3 \(point 2\): volts 'abc' is not a number"):
        read_points_csv(_csv("gap_mm,volts\n0.1,1.0\n0.2,abc\n0.3,3.0\n"))


def test_read_points_csv___nan_cell___names_line() -> None:
    with pytest.raises(CalibrationInputError,
                       match=r"pts\.csv line 4 \(point 3\): gap_mm is 'nan'"):
        read_points_csv(_csv("gap_mm,volts\n0.1,1.0\n0.2,2.0\nnan,3.0\n"))


def test_read_points_csv___repeated_reading___names_line() -> None:
    with pytest.raises(CalibrationInputError,
                       match=r"pts\.csv: point 3 \(line 4\): micrometer reading 4\.9 mm repeats"):
        read_points_csv(_csv("micrometer_mm,volts\n5.0,0.4\n4.9,1.9\n4.9,2.0\n"))


def test_read_points_csv___daq_point_at_limit___names_line() -> None:
    with pytest.raises(CalibrationInputError, match=r"point 3 \(line 4\): DAQ voltage"):
        read_points_csv(_csv("gap_mm,volts\n0.1,-1.0\n0.5,-5.4\n0.92,-10.0\n"), method="daq")


def test_read_points_csv___wrong_header___says_what_is_expected() -> None:
    with pytest.raises(CalibrationInputError, match=r"must name the columns 'gap_mm,volts' or "
                                                    r"'micrometer_mm,volts'"):
        read_points_csv(_csv("gap,voltage\n0.1,1.0\n"))


def test_read_points_csv___missing_file___names_it(tmp_path) -> None:
    with pytest.raises(CalibrationInputError, match=r"nope\.csv: cannot read"):
        read_points_csv(tmp_path / "nope.csv")
