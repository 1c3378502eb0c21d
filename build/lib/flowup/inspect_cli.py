"""``flowup inspect FILE.h5 [...]``: print artifacts."""

from __future__ import annotations

import argparse

from flowup.io import ArtifactError, describe_artifact


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="flowup inspect",
        description="Print the tree of HDF5 artifacts: datasets with shape, dtype and "
        "units, group attributes and root provenance.",
    )
    parser.add_argument("files", nargs="+", help="artifact files (.h5)")
    args = parser.parse_args(argv)
    status = 0
    for path in args.files:
        try:
            print(describe_artifact(path))
        except ArtifactError as exc:
            print(f"error: {exc}")
            status = 1
    return status
