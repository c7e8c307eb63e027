"""The ``postproc`` command: batch processing, legacy import, comparisons.

Each subcommand lives in the module that implements it and registers itself
here through its ``add_subparser(sub)`` function.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from postproc import compare, legacy, pipeline


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="postproc",
        description="Post-processing of rotor rig recordings (HDF5) and the old VI's text files.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    legacy.add_subparser(sub)
    pipeline.add_subparser(sub)
    compare.add_subparser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``postproc`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        # bad input: one clear line, no traceback (FormatError is a ValueError)
        print(f"postproc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"postproc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
