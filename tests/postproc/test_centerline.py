"""Shaft centerline normalisation (docs/postproc-process.md, "Methods")."""

import numpy as np
import pytest

from postproc.centerline import centerline, reference_index


def test_centerline___first_snapshot_fastest___reference_is_fastest_after_first():
    speed = np.array([2100.0, 2000.0, 1500.0, 900.0])
    pos = {"FH": np.array([7.0, 1.0, 2.0, 4.0]), "FV": np.array([0.0, -1.0, -3.0, -6.0])}
    c = centerline(speed, pos)
    assert c.reference == 1
    assert c.normalised_m["FH"].tolist() == [6.0, 0.0, 1.0, 3.0]
    assert c.normalised_m["FV"].tolist() == [1.0, 0.0, -2.0, -5.0]
    assert c.speed_rpm[1] == pytest.approx(120_000.0)


def test_centerline___runup___reference_is_the_last_snapshot():
    assert reference_index(np.array([100.0, 500.0, 1000.0])) == 2


def test_centerline___nan_speed_or_position___never_chosen_as_reference():
    speed = np.array([100.0, np.nan, 900.0, 800.0])
    pos = {"RH": np.array([1.0, 2.0, np.nan, 4.0])}
    c = centerline(speed, pos)
    assert c.reference == 3
    assert c.normalised_m["RH"][3] == 0.0 and np.isnan(c.normalised_m["RH"][2])


def test_centerline___single_snapshot___is_its_own_reference_and_none_valid_gives_nan():
    assert centerline(np.array([5.0]), {"FH": np.array([3.0])}).normalised_m["FH"].tolist() == [0.0]
    c = centerline(np.array([np.nan, np.nan]), {"FH": np.array([1.0, 2.0])})
    assert c.reference == -1 and np.all(np.isnan(c.normalised_m["FH"]))
    with pytest.raises(ValueError, match="position of FH has shape"):
        centerline(np.array([1.0, 2.0]), {"FH": np.array([1.0])})
