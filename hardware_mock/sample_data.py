"""Sample data for the documentation: a small, reproducible set from the simulated rig.

One command writes everything the quick start, the user guide and the how-tos
use, so nobody needs an NI card, a rig or years of old files to try the tools::

    python -m hardware_mock.sample_data sample-data

Contents of the folder (about 10 MB, a few seconds to write; the same bytes of
signal every time — only the HDF5 files' creation time differs):

``coastdown.h5``
    A coast-down with a calibrated imbalance: the rotor starts at 36 krpm
    with the drive air on, the air is shut off after 0.3 s and the speed
    decays as exp(−t/3 s) through the rigid-body critical speed (20 krpm) to
    touchdown at 6 krpm.  Five channels (FH, FV, RH, RV, TACH) at 25.6 kS/s,
    raw volts as the PCI-4472 delivers them.
``baseline.h5``
    The same coast-down without the added mass (a smaller residual imbalance
    at another angle): the baseline to vector-subtract.
``legacy/``
    What the old LabVIEW VI left on disk for a similar coast-down:
    ``TSIG_data_0001.txt`` … and ``FFT_data_0001.txt`` …, one pair per
    snapshot, with the file modification times the VI would have given them.
``calibration/<probe>_<method>.csv``
    Calibration points of the four probes (FH, FV, RH, RV) on the simulated
    micrometer stage, read with a multimeter (every 0.1 mm) and through the
    DAQ (every 0.05 mm, stopped at the ±10 V input limit), and
    ``failed_multimeter.csv`` of a failed probe (its gain falls with the gap).
``README.txt``
    This list, and the command that made it.

The recordings are shorter and sampled more slowly than a real test (the rig
records at 100 kS/s) so the set stays small; every tool treats them like any
other recording.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from hardware_mock.probe_stage import ProbeCurve, ProbeStage
from hardware_mock.rig import SimulatedRig
from hardware_mock.scenario import SCENARIOS, Scenario
from postproc.model import RigMetadata
from postproc.recording import RecordingWriter
from postproc.tach import TachSettings

__all__ = ["SAMPLE_RATE_HZ", "baseline_scenario", "main", "sample_scenario", "write_sample_data"]

SAMPLE_RATE_HZ = 25_600.0
"""Sample rate of the sample recordings (a rate the PCI-4472 makes exactly)."""

LEGACY_SNAPSHOT_S = 0.1
"""Length of one old-VI snapshot in the sample set (the VI itself saved 0.2 s)."""

LEGACY_TIMES_S = (0.8, 1.4, 2.0, 2.6, 3.2, 3.8, 4.6, 5.4)
"""Start times of the old-VI snapshots in the coast-down (s from the start)."""

PROBES = ("FH", "FV", "RH", "RV")
PROBE_CURVES = {
    "FH": ProbeCurve(gain_v_per_mm=11.0),
    "FV": ProbeCurve(gain_v_per_mm=10.9, droop_v=0.9, droop_mm=0.05),
    "RH": ProbeCurve(gain_v_per_mm=11.1, offset_v=0.5),
    "RV": ProbeCurve(gain_v_per_mm=11.05, saturation_v=19.5),
}
"""The simulated probes of the calibration points (good probes, 10.9–11.1 V/mm)."""

FAILED_PROBE = ProbeCurve(gain_v_per_mm=10.8, bend_per_mm=0.12)
"""A probe whose gain falls with the gap (``failed_multimeter.csv``): it must be rejected."""

#: µm and pulse columns to 1 pm / 1e-6, time columns to 10 ns (exact at 25.6 kS/s)
_TSIG_FMT = ["%.6f", "%.6f", "%.8f", "%.6f"] + ["%.8f", "%.6f"] * 4

_FILES = ("coastdown.h5", "baseline.h5", "legacy", "calibration", "README.txt")


def sample_scenario() -> Scenario:
    """The coast-down of ``coastdown.h5``: 36 krpm → 6 krpm, τ = 3 s, critical at 20 krpm."""
    return replace(
        SCENARIOS["coastdown"],
        name="sample_coastdown",
        description="sample data: 36 krpm, air off after 0.3 s, tau = 3 s to 6 krpm",
        pre_roll_s=0.0,
        spinup_s=0.0,
        max_speed_rpm=36_000.0,
        dwell_s=0.3,
        coastdown_tau_s=3.0,
        stop_s=0.5,
        post_roll_s=0.0,
        whirl_start_rpm=24_000.0,
        whirl_end_rpm=32_000.0,
        whirl_taper_rpm=2_000.0,
        imbalance_response_um=4.0,
        imbalance_angle_deg=0.0,
    )


def baseline_scenario() -> Scenario:
    """The baseline of ``baseline.h5``: the same run with only the residual imbalance."""
    return replace(
        sample_scenario(),
        name="sample_baseline",
        description="sample data: baseline coast-down (residual imbalance only)",
        imbalance_response_um=1.5,
        imbalance_angle_deg=120.0,
    )


def _metadata(test_id: str, imbalance_mg_mm: float, notes: str) -> RigMetadata:
    return RigMetadata(
        test_id=test_id,
        operator="sample data",
        front_bearing_id="FPTPB-F (simulated)",
        rear_bearing_id="FPTPB-R (simulated)",
        clearance_m=33e-6,
        shim_m=0.0,
        imbalance_kg_m=imbalance_mg_mm * 1e-9,
        notes=notes,
    )


def write_recording(path: Path, scenario: Scenario, metadata: RigMetadata, *, seed: int) -> Path:
    """Write one continuous recording of ``scenario`` as the NI card would deliver it."""
    rig = SimulatedRig(scenario, sample_rate_hz=SAMPLE_RATE_HZ, seed=seed)
    block = round(0.5 * SAMPLE_RATE_HZ)
    settings = {"producer": "hardware_mock.sample_data", "scenario": scenario.name,
                "sample_rate_hz": SAMPLE_RATE_HZ, "seed": seed}
    with RecordingWriter(path, rig.channels, SAMPLE_RATE_HZ, metadata=metadata, source="mock",
                         device="Simulated rig", requested_rate_hz=SAMPLE_RATE_HZ,
                         settings=settings) as w:
        for start in range(0, rig.n_samples, block):
            w.append(rig.read(start, min(block, rig.n_samples - start)))
    return path


def _amplitude_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Hann-windowed, amplitude-corrected one-sided spectrum (0-pk)."""
    w = np.hanning(x.size)
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), spec


def write_legacy_folder(folder: Path, *, seed: int = 3) -> list[Path]:
    """Write the old VI's TSIG/FFT text files for snapshots of the sample coast-down.

    As the VI did: probes in µm (gain, inversion and offset applied), the tach
    as the re-created pulse train ``Scale·[(raw + Offset) > Threshold]``, the
    measured tach frequency in row 1 of column 2, times in seconds; each file's
    modification time is the moment its snapshot ended.
    """
    folder.mkdir(parents=True, exist_ok=True)
    rig = SimulatedRig(sample_scenario(), sample_rate_hz=SAMPLE_RATE_HZ, seed=seed)
    fs = SAMPLE_RATE_HZ
    n = round(LEGACY_SNAPSHOT_S * fs)
    tach = TachSettings()
    t_wall0 = 1_200_000_000.0  # 2008-01-10, when such files were written
    written = []
    for k, t0 in enumerate(LEGACY_TIMES_S, start=1):
        start = round(t0 * fs)
        raw = rig.read(start, n)
        t = (start + np.arange(n)) / fs
        sync_hz = float(np.mean(rig.truth(t).speed_rpm)) / 60.0
        table = np.zeros((n, 12))
        table[0, 1] = sync_hz
        table[:, 3] = np.where(raw[4] + tach.offset_v > tach.threshold_v, tach.scale, 0.0)
        probes_um = {}
        for j, role in enumerate(PROBES):
            probes_um[role] = rig.channels[j].to_displacement_m(raw[j]) * 1e6
            table[:, 5 + 2 * j] = probes_um[role]
        for col in (2, 4, 6, 8, 10):
            table[:, col] = t
        tsig = folder / f"TSIG_data_{k:04d}.txt"
        np.savetxt(tsig, table, fmt=_TSIG_FMT, delimiter="\t")
        keep = None
        fft = None
        for j, role in enumerate(PROBES):
            f, a = _amplitude_spectrum(probes_um[role], fs)
            if keep is None:
                keep = f <= 5_000.0
                fft = np.zeros((int(keep.sum()), 10))
                fft[0, 1] = sync_hz
            fft[:, 2 + 2 * j] = f[keep]
            fft[:, 3 + 2 * j] = a[keep]
        fft_path = folder / f"FFT_data_{k:04d}.txt"
        np.savetxt(fft_path, fft, fmt="%.6f", delimiter="\t")
        mtime = t_wall0 + t0 + LEGACY_SNAPSHOT_S
        for p in (tsig, fft_path):
            os.utime(p, (mtime, mtime))
        written += [tsig, fft_path]
    return written


def write_calibration_points(folder: Path, *, seed: int = 11) -> list[Path]:
    """Write one points CSV per probe and method from the simulated micrometer stage.

    ``<probe>_multimeter.csv``: ``micrometer_mm,volts``, 22 readings every
    0.1 mm from the 0.0127 mm shim.  ``<probe>_daq.csv``:
    ``micrometer_mm,volts,std_v,n_samples``, every 0.05 mm, 1000-sample
    blocks, stopped before the first reading at the ±10 V input limit.
    ``failed_multimeter.csv``: a probe whose gain falls by 12 % per mm of gap
    (a failed probe: the calibration must reject it).
    """
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    plans = [(role, PROBE_CURVES[role], method, step, n) for role in PROBES
             for method, step, n in (("multimeter", 0.10, 22), ("daq", 0.05, 40))]
    plans.append(("failed", FAILED_PROBE, "multimeter", 0.10, 22))
    for i, (role, curve, method, step, n) in enumerate(plans):
        stage = ProbeStage(curve, seed=seed + i)
        stage.set_shim(0.0127)
        lines = [f"# probe {role}, simulated stage, {method} readings every {step} mm",
                 "micrometer_mm,volts" + (",std_v,n_samples" if method == "daq" else "")]
        for k in range(n):
            if k:
                stage.step(step)
            if method == "daq":
                mean, std, count = stage.measure(1000)
                if abs(mean) >= 9.95:
                    break
                lines.append(f"{stage.reading_mm:.4f},{mean:.5f},{std:.5f},{count}")
            else:
                lines.append(f"{stage.reading_mm:.4f},{stage.multimeter_v():.3f}")
        path = folder / f"{role}_{method}.csv"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        written.append(path)
    return written


def _readme_text() -> str:
    doc = sys.modules[__name__].__doc__ or ""
    # the list after the "Contents of the folder (...):" paragraph, however it is wrapped
    body = doc.split("Contents of the folder", 1)[1].split("\n\n", 1)[1]
    return ("Sample data of rotor-rig-tools, written by\n\n"
            "    python -m hardware_mock.sample_data OUT_DIR\n\n" + body.strip() + "\n")


def write_sample_data(out_dir: str | os.PathLike[str], *, force: bool = False) -> list[Path]:
    """Write the whole sample set into ``out_dir``; returns the files written.

    Raises
    ------
    FileExistsError
        if ``out_dir`` already holds sample data and ``force`` is not set.
    """
    out = Path(out_dir)
    existing = [name for name in _FILES if (out / name).exists()]
    if existing and not force:
        raise FileExistsError(f"{out}: already holds {', '.join(existing)}; use --force to rewrite")
    out.mkdir(parents=True, exist_ok=True)
    for name in ("coastdown.h5", "baseline.h5"):
        (out / name).unlink(missing_ok=True)
    files = [
        write_recording(out / "coastdown.h5", sample_scenario(),
                        _metadata("sample-coastdown", 480.0,
                                  "simulated coast-down, 480 mg·mm added at the tach mark"),
                        seed=1),
        write_recording(out / "baseline.h5", baseline_scenario(),
                        _metadata("sample-baseline", 0.0, "simulated baseline coast-down"),
                        seed=2),
    ]
    files += write_legacy_folder(out / "legacy")
    files += write_calibration_points(out / "calibration")
    readme = out / "README.txt"
    readme.write_text(_readme_text(), encoding="utf-8")
    files.append(readme)
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hardware_mock.sample_data OUT_DIR [--force]``."""
    p = argparse.ArgumentParser(
        prog="python -m hardware_mock.sample_data",
        description="Write the documentation's sample data (recordings, old-VI text files, "
                    "calibration points) from the simulated rig.")
    p.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="folder to write into")
    p.add_argument("--force", action="store_true", help="rewrite an existing sample set")
    args = p.parse_args(argv)
    try:
        files = write_sample_data(args.out_dir, force=args.force)
    except (FileExistsError, OSError, ValueError) as exc:
        print(f"sample_data: error: {exc}", file=sys.stderr)
        return 2
    size = sum(f.stat().st_size for f in files)
    print(f"wrote {len(files)} files ({size / 1e6:.1f} MB) to {args.out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
