"""The one set-up line of the workflow's scripts (``workflow/scripts/*.py``).

Each script starts with ``log = script_log(snakemake)``: it logs to the job's log file and,
if the script then fails, the log file ends with the exception, its traceback and the job's
inputs; the exception still ends the script, so the job fails and Snakemake removes its
outputs. The scripts need no ``try``/``except`` of their own.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from types import TracebackType
from typing import Any

FORMAT = "%(asctime)s %(levelname)s %(message)s"


def script_log(smk: Any) -> logging.Logger:
    """Send a Snakemake script's log to ``smk.log[0]``; log an uncaught exception there.

    Configures the root logger (so ``logging.info`` and the loggers of flowup's modules go
    to the file as well; the file is started afresh) and installs a :data:`sys.excepthook`
    that logs an exception nobody caught, with the rule, its wildcards and its inputs, and
    then hands it on to the previous hook (the traceback on stderr, exit status 1).

    Parameters
    ----------
    smk : snakemake.script.Snakemake
        The ``snakemake`` object Snakemake injects into a script (``log``, ``rule``,
        ``input``, ``wildcards``).

    Returns
    -------
    logging.Logger
        The logger named after the rule.
    """
    path = Path(smk.log[0])
    path.parent.mkdir(parents=True, exist_ok=True)
    logging.basicConfig(filename=path, filemode="w", level=logging.INFO, format=FORMAT,
                        force=True)
    log = logging.getLogger(smk.rule)
    previous = sys.excepthook

    def log_failure(kind: type[BaseException], exc: BaseException,
                    tb: TracebackType | None) -> None:
        log.error("rule %s failed (wildcards %s); input: %s", smk.rule,
                  dict(smk.wildcards.items()), list(smk.input), exc_info=(kind, exc, tb))
        previous(kind, exc, tb)

    sys.excepthook = log_failure
    return log
