"""The stage packages re-export lazily (flowup._lazy, docs/DEVELOPING.md): a workflow job
that only reads artifacts must not pay for the solver's or the fits' imports."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from flowup._lazy import attach

STAGES = ("flowup.dem", "flowup.pore", "flowup.flow", "flowup.upscale", "flowup.fit",
          "flowup.biot", "flowup.report")


def loaded_after(statement: str) -> set[str]:
    """Modules in ``sys.modules`` after ``statement`` in a fresh interpreter."""
    code = f"import sys\n{statement}\nprint('\\n'.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True)
    return set(out.stdout.split())


@pytest.mark.parametrize("statement, heavy", [
    # the imports of workflow/scripts/upscale_K.py: reads a flow and a pore artifact
    ("from flowup.flow.io import read_stokes\nfrom flowup.pore.io import read_fluid\n"
     "from flowup.upscale import SolveFields\nfrom flowup.upscale.io import SolveInfo",
     {"flowup.flow.solver", "pyamg", "scipy.sparse.linalg", "scipy.ndimage",
      "scipy.spatial", "scipy.stats", "pandas"}),
    # a DEM level reads and writes snapshots
    ("from flowup.dem.stage import run_level", {"scipy.spatial", "scipy.ndimage", "pyamg"}),
])
def test_artifact_readers_skip_the_heavy_imports(statement, heavy):
    assert not loaded_after(statement) & heavy


def test_solver_still_imports_on_first_use():
    loaded = loaded_after("import flowup.flow\nflowup.flow.solve_stokes")
    assert {"flowup.flow.solver", "pyamg"} <= loaded


@pytest.mark.parametrize("package", STAGES)
def test_every_exported_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__
    for name in module.__all__:
        assert getattr(module, name) is not None, name
        assert name in dir(module)
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'nope'"):
        module.nope  # noqa: B018


def test_submodule_by_attribute_and_name_clash_refused():
    import flowup.flow

    assert flowup.flow.krylov.__name__ == "flowup.flow.krylov"
    with pytest.raises(ValueError, match=r"exported names \['voxelize'\] are also submodules"):
        attach("flowup.pore", {"flowup.pore.voxelize": ["voxelize"]})
