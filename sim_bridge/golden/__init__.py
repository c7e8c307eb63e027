"""Golden-master reference results of the simulator (``reference.json``).

Recompute into a new file for review (``--out``), or, as a maintainer in a
checkout, rewrite the package's own file and inspect
``git diff sim_bridge/golden/reference.json``::

    python -m sim_bridge.golden --out golden-new.json
    python -m sim_bridge.golden --regenerate

The cases are small and deterministic: plain-journal loads, the static
equilibrium of the ``rig`` bearing at 60 krpm and a 90 krpm orbit's 1X phasors.
tests/sim_bridge/test_golden.py recomputes them and compares.
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["REFERENCE", "compute", "load"]

REFERENCE = Path(__file__).with_name("reference.json")

JOURNAL_CASES = [(0.5, 0.3), (1.0, 0.6), (3.0, 0.6), (10.0, 0.8)]  # (Λ, ε) at L/D = 1


def compute() -> dict[str, Any]:
    """Recompute every golden quantity (SI units unless the key says otherwise)."""
    import numpy as np

    from sim_bridge.journal import plain_journal
    from sim_bridge.orbit import simulate_speed, static_state
    from sim_bridge.params import load_config

    out: dict[str, Any] = {"journal_ld1": []}
    for lam, eps in JOURNAL_CASES:
        r = plain_journal(lam, eps, 1.0)
        out["journal_ld1"].append({"bearing_number": lam, "eccentricity": eps, "load": r.load,
                                   "attitude_deg": r.attitude_deg})
    rig = load_config("rig")
    st = static_state(rig, 60_000.0)
    out["rig_static_60krpm"] = {"q": [float(v) for v in st.q],
                                "pad_load_n": [float(v) for v in st.pad_load_n]}
    run = simulate_speed(rig, 90_000.0, revs=40, keep_revs=10)
    X, Y = _model_frame_1x(run)
    out["rig_orbit_90krpm_40revs"] = {
        "status": run.status, "x_1x_re": X.real, "x_1x_im": X.imag, "y_1x_re": Y.real,
        "y_1x_im": Y.imag, "min_film_m": run.min_film_m,
        "mean_x_m": float(np.mean(run.rotor_x_m)), "mean_y_m": float(np.mean(run.rotor_y_m))}
    return out


def _model_frame_1x(run: Any) -> tuple[complex, complex]:
    """1X of rotor x̃, ỹ (m) against the imbalance angle ω t, over the kept revolutions.

    A diagnostic of the simulator in its own frame (the golden master pins its
    dynamics); measured-style 1X goes through postproc (``rigsim run``).
    """
    import numpy as np

    e = np.exp(-2j * np.pi * run.speed_rpm / 60.0 * run.t_s)
    return complex(2.0 * np.mean(run.rotor_x_m * e)), complex(2.0 * np.mean(run.rotor_y_m * e))


def load() -> dict[str, Any]:
    return json.loads((resources.files("sim_bridge") / "golden" / "reference.json").read_text())


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m sim_bridge.golden",
                                 description="Recompute the simulator's golden master.")
    ap.add_argument("--regenerate", action="store_true",
                    help=f"overwrite the package's own {REFERENCE.name} ({REFERENCE}); review "
                         "the diff before committing")
    ap.add_argument("--out", type=Path, metavar="FILE",
                    help="write the recomputed golden master to FILE (never an existing file)")
    args = ap.parse_args(argv)
    if args.out is not None and args.out.exists():
        print(f"python -m sim_bridge.golden: error: --out {args.out}: file exists", file=sys.stderr)
        return 2
    data = compute()
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    if args.out is not None:
        args.out.write_text(text)
        print(f"wrote {args.out}")
    elif args.regenerate:
        REFERENCE.write_text(text)
        print(f"wrote {REFERENCE}")
    else:
        print(text)
    return 0
