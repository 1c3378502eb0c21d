"""Files shipped with the package, found through :mod:`importlib.resources`.

One function per resource, so that an editable install, ``pip install .`` and a wheel all
find the same files (nothing here looks for the repository):

=========================  ======================================  ==========================
function                   package directory                       repository path (symlink)
=========================  ======================================  ==========================
:func:`schema_path`        ``flowup/data/schemas/``                ``workflow/schemas/``
:func:`templates_dir`      ``flowup/data/liggghts_templates/``     ``liggghts_templates/``
:func:`biot_examples_dir`  ``flowup/data/biot/``                   ``config/biot/``
:func:`paper_dir`          ``flowup/data/paper/``                  (none)
=========================  ======================================  ==========================

The package copy is the only copy; the repository paths of the workflow layout are relative
symlinks to it, so Snakemake's ``validate(config, "../schemas/config.schema.yaml")``, the
rules' ``config/biot/{study}.yaml`` and a user browsing ``liggghts_templates/`` see the
same files. flowup must be installed as files (not zipped), as pip does.

Examples
--------
>>> from flowup import data
>>> data.schema_path().name
'config.schema.yaml'
>>> sorted(p.name for p in data.templates_dir().glob("*.j2"))
['common.j2', 'level.in.j2', 'prepare.in.j2']
>>> (data.biot_examples_dir() / "ex61_ck7.yaml").is_file()
True
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["biot_examples_dir", "paper_dir", "schema_path", "templates_dir"]


def _package_dir(name: str) -> Path:
    # flowup is installed as plain files (pip, editable or wheel), so the traversable
    # is a directory on disk; jinja2, jsonschema and Snakemake need real paths.
    return Path(str(resources.files(__name__).joinpath(name)))


def schema_path() -> Path:
    """The JSON schema of ``config/cases.yaml`` (``config.schema.yaml``: keys, defaults and
    descriptions of every stage section)."""
    return _package_dir("schemas") / "config.schema.yaml"


def templates_dir() -> Path:
    """Directory of the Jinja2 templates of the LIGGGHTS decks (``prepare.in.j2``,
    ``level.in.j2``, ``common.j2``)."""
    return _package_dir("liggghts_templates")


def biot_examples_dir() -> Path:
    """Directory of the Biot study files of the paper's Examples 6.1-6.3
    (``ex61_ck{0,5,7}.yaml``, ``ex63_*.yaml``; format in docs/biot.md)."""
    return _package_dir("biot")


def paper_dir() -> Path:
    """Directory of the paper's tables as CSV (reference data for checks and figures,
    never results; :mod:`flowup.report.paper` reads them)."""
    return _package_dir("paper")
