"""The ``flowup`` command line.

Each sub-command lives with its stage (``flowup.<stage>.cli.main(argv) -> int``) and is
imported only when called, so ``flowup --help`` stays fast and a stage's dependencies are
loaded only when used.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from flowup import __version__

# name -> (module holding ``main(argv)``, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "inspect": ("flowup.inspect_cli", "print an artifact's tree, shapes, units and provenance"),
    "validate": ("flowup.config", "validate a cases.yaml and print the resolved cases"),
    "permeability": ("flowup.flow.cli", "permeability tensor of a voxel image (npy/raw/tif/h5)"),
    "fit": ("flowup.fit.cli", "Carman-Kozeny fits of a porosity/K table"),
    "biot": ("flowup.biot.cli", "run a 1D nonlinear Biot study from a YAML file"),
    "status": ("flowup.status", "per case: which artifacts are done, failed or pending"),
    "viz": ("flowup.viz", "write ParaView (XDMF) sidecars for artifacts"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flowup",
        description="DEM packings -> pore-scale Stokes -> upscaled permeability -> Biot.",
        epilog="Run 'flowup COMMAND --help' for the options of a command.",
    )
    parser.add_argument("--version", action="version", version=f"flowup {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] not in SUBCOMMANDS:
        parser.parse_args(argv or ["--help"])
        return 2
    module_name, _ = SUBCOMMANDS[argv[0]]
    module = importlib.import_module(module_name)
    try:
        return int(module.main(argv[1:]) or 0)
    except BrokenPipeError:
        # `flowup ... | head`: the reader left; exit quietly like other Unix tools.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
