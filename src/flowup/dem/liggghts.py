"""Run LIGGGHTS and read its output: one deck in one work directory, failures made loud.

A run fails (:class:`LiggghtsError`, carrying LIGGGHTS's own ``ERROR`` line) when the exit
code is non-zero, when the output has an ``ERROR`` line or ``MPI_ABORT``, or when the
completion marker (``print "FLOWUP_DONE"`` at the end of every deck) is missing. LIGGGHTS
is started without a shell (argument list); standard output is line buffered (``stdbuf
-oL``) into the log file, because ``-screen none`` crashes with STL meshes.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DONE_MARKER = "FLOWUP_DONE"
LIGGGHTS = os.environ.get("FLOWUP_LIGGGHTS", "liggghts")


class LiggghtsError(RuntimeError):
    """LIGGGHTS failed; the message holds its ERROR line and names the log file."""


@dataclass(frozen=True)
class RunResult:
    """Outcome of one LIGGGHTS run.

    Attributes
    ----------
    log_path : Path
        File holding LIGGGHTS's standard output.
    wall_time : float
        Wall-clock time of the LIGGGHTS process(es), s.
    ranks : int
        MPI ranks used.
    """

    log_path: Path
    wall_time: float
    ranks: int


MPI_LAUNCHERS = {"mpirun": "-np", "mpiexec": "-np", "srun": "-n"}


def command(deck: str, ranks: int = 1, nice: int | None = None,
            launcher: str | None = None) -> list[str]:
    """Argument list that runs ``deck`` (a file name in the work directory).

    Parameters
    ----------
    deck : str
        Deck file name.
    ranks : int
        MPI ranks; 1 runs LIGGGHTS directly, without a launcher.
    nice : int, optional
        Niceness increment; none by default: the DEM chain is the critical path of a run, and
        a niced LIGGGHTS gives its core to the Stokes jobs beside it.
    launcher : str, optional
        MPI launcher for ``ranks > 1``: ``"mpirun"`` (the default; ``mpirun -np N``, with
        ``--allow-run-as-root`` as root), ``"mpiexec"`` or ``"srun"`` (``srun -n N``: inside
        a SLURM job, where it starts the ranks as a job step on the job's CPUs), optionally
        with options of its own (``"srun --mpi=pmix"``).
    """
    if int(ranks) < 1:
        raise ValueError(f"ranks must be >= 1, got {ranks}")
    cmd: list[str] = []
    if nice and shutil.which("nice"):
        cmd += ["nice", "-n", str(int(nice))]
    if shutil.which("stdbuf"):
        cmd += ["stdbuf", "-oL"]
    if int(ranks) > 1:
        words = shlex.split(launcher or "mpirun")
        name = Path(words[0]).name if words else ""
        if name not in MPI_LAUNCHERS:
            raise ValueError(f"MPI launcher {launcher!r} is not one of "
                             f"{', '.join(MPI_LAUNCHERS)} (optionally with options)")
        cmd += words
        if name != "srun" and hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd += ["--allow-run-as-root"]
        cmd += [MPI_LAUNCHERS[name], str(int(ranks))]
    cmd += [LIGGGHTS, "-in", deck, "-echo", "none", "-nocite"]
    return cmd


def run_deck(
    deck_text: str,
    workdir: str | os.PathLike,
    files: Mapping[str, str | bytes | os.PathLike] | None = None,
    ranks: int = 1,
    log_name: str = "liggghts.log",
    timeout: float | None = None,
    nice: int | None = None,
    progress: Callable[[str], None] | None = None,
    launcher: str | None = None,
) -> RunResult:
    """Write ``deck.in`` (+ ``files``) into ``workdir`` and run LIGGGHTS on it.

    Parameters
    ----------
    deck_text : str
        Rendered deck.
    workdir : path-like
        Directory LIGGGHTS runs in (created).
    files : mapping, optional
        ``{name: text | bytes | Path}``: text/bytes are written, a Path is copied (the
        restart file of the previous level, for instance).
    ranks : int
        MPI ranks.
    log_name : str
        Name of the log file in ``workdir``.
    timeout : float, optional
        Seconds before the run is killed (then it fails).
    nice : int, optional
        Niceness increment (a shared machine); none by default (:func:`command`).
    progress : callable, optional
        Called with every output line as LIGGGHTS prints it (e.g. to log progress).
    launcher : str, optional
        MPI launcher for ``ranks > 1`` (see :func:`command`).

    Raises
    ------
    LiggghtsError
        Non-zero exit, an ``ERROR``/``MPI_ABORT`` line, a missing completion marker, or a
        timeout.
    """
    wd = Path(workdir)
    wd.mkdir(parents=True, exist_ok=True)
    (wd / "deck.in").write_text(deck_text)
    for name, content in (files or {}).items():
        if os.sep in name or name.startswith("."):
            raise ValueError(f"file name {name!r} must be a plain name")
        target = wd / name
        if isinstance(content, os.PathLike):
            shutil.copyfile(content, target)
        elif isinstance(content, bytes):
            target.write_bytes(content)
        else:
            target.write_text(content)
    log_path = wd / log_name
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            command("deck.in", ranks, nice, launcher), cwd=wd, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, text=True,
            errors="replace", bufsize=1,
        )
        timed_out = threading.Event()

        def kill() -> None:
            timed_out.set()
            proc.kill()

        watchdog = threading.Timer(timeout, kill) if timeout else None
        if watchdog is not None:
            watchdog.daemon = True
            watchdog.start()
        try:
            # stream line by line: the log file fills while LIGGGHTS runs, and a progress
            # callback can report levels and stresses to the job log (tail -f shows life)
            assert proc.stdout is not None
            for line in proc.stdout:
                log.write(line)
                log.flush()
                if progress is not None:
                    progress(line)
            proc.wait()
        finally:
            if watchdog is not None:
                watchdog.cancel()
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        rc = None if timed_out.is_set() else proc.returncode
    wall = time.perf_counter() - t0
    text = log_path.read_text(errors="replace")
    check_log(text, rc, log_path)
    return RunResult(log_path=log_path, wall_time=wall, ranks=int(ranks))


def find_error(text: str) -> str | None:
    """First ``ERROR`` line of a LIGGGHTS output (or an ``MPI_ABORT`` line), else None."""
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("ERROR") or "MPI_ABORT" in s:
            return s
    return None


def check_log(text: str, returncode: int | None, log_path: str | os.PathLike = "") -> None:
    """Raise :class:`LiggghtsError` unless the run finished cleanly (see module doc)."""
    err = find_error(text)
    where = f" (log: {log_path})" if log_path else ""
    if returncode is None:
        raise LiggghtsError(f"LIGGGHTS timed out{where}" + (f": {err}" if err else ""))
    if err is not None:
        raise LiggghtsError(f"LIGGGHTS failed (exit {returncode}): {err}{where}")
    if returncode != 0:
        tail = " | ".join(text.strip().splitlines()[-3:])
        raise LiggghtsError(f"LIGGGHTS exited with code {returncode}{where}; last output: {tail}")
    if "FLOWUP_NOT_CONVERGED" in text:
        raise LiggghtsError(
            f"LIGGGHTS: the equilibrium loop did not converge within its attempts{where}"
        )
    if not any(line.strip() == DONE_MARKER for line in text.splitlines()):
        raise LiggghtsError(f"LIGGGHTS output lacks the completion marker {DONE_MARKER}{where}")


def liggghts_version(text: str) -> str:
    """Version string from the first banner line (``"LIGGGHTS-PUBLIC 3.8.0"``), or ``"unknown"``."""
    m = re.search(r"LIGGGHTS \(Version ([^,)]+)", text)
    return m.group(1).strip() if m else "unknown"


@dataclass(frozen=True)
class ThermoBlock:
    """One thermo table of a run: column names and rows (float array)."""

    columns: tuple[str, ...]
    rows: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]


def parse_thermo(text: str) -> list[ThermoBlock]:
    """All thermo tables (header line starting with ``Step``, then numeric rows)."""
    blocks: list[ThermoBlock] = []
    cols: tuple[str, ...] | None = None
    rows: list[list[float]] = []

    def flush() -> None:
        nonlocal rows
        if cols is not None and rows:
            blocks.append(ThermoBlock(cols, np.asarray(rows, dtype=float)))
        rows = []

    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] == "Step":
            flush()
            cols = tuple(parts)
            continue
        if cols is not None:
            if len(parts) == len(cols):
                try:
                    rows.append([float(p) for p in parts])
                    continue
                except ValueError:
                    pass
            if parts and parts[0] == "Loop":
                flush()
                cols = None
    flush()
    return blocks


@dataclass(frozen=True)
class FinalState:
    """The ``FLOWUP_STATE`` line a deck prints at its end.

    Attributes
    ----------
    step : int
        Time step counter at the end (cumulative over the chain).
    kinetic_energy : float
        Translational kinetic energy, J.
    ufr : float
        Unbalanced-force ratio, 1.
    wall_stress : numpy.ndarray
        (6,) compressive stress on xlo, xhi, ylo, yhi, zlo, zhi, Pa.
    wall_position : numpy.ndarray
        (6,) plane coordinates of xlo, xhi, ylo, yhi, zlo, zhi, m.
    """

    step: int
    kinetic_energy: float
    ufr: float
    wall_stress: np.ndarray
    wall_position: np.ndarray

    @property
    def box_lo(self) -> np.ndarray:
        return self.wall_position[0::2].copy()

    @property
    def box_hi(self) -> np.ndarray:
        return self.wall_position[1::2].copy()


def parse_state(text: str) -> FinalState:
    """Read the last ``FLOWUP_STATE`` line; raise :class:`LiggghtsError` if absent."""
    lines = [ln for ln in text.splitlines() if ln.startswith("FLOWUP_STATE")]
    if not lines:
        raise LiggghtsError("LIGGGHTS output has no FLOWUP_STATE line")
    p = lines[-1].split()
    i_s, i_w = p.index("stress"), p.index("walls")
    return FinalState(
        step=int(float(p[p.index("step") + 1])),
        kinetic_energy=float(p[p.index("ke") + 1]),
        ufr=float(p[p.index("ufr") + 1]),
        wall_stress=np.array([float(x) for x in p[i_s + 1 : i_s + 7]]),
        wall_position=np.array([float(x) for x in p[i_w + 1 : i_w + 7]]),
    )


def count_markers(text: str, marker: str) -> int:
    """How many lines start with ``marker`` (e.g. ``FLOWUP_RESERVO``)."""
    return sum(1 for ln in text.splitlines() if ln.startswith(marker))


@dataclass(frozen=True)
class Dump:
    """Per-sphere state from a ``write_dump ... custom`` file, sorted by id."""

    ids: np.ndarray
    radii: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    forces: np.ndarray


def read_dump(path: str | os.PathLike) -> Dump:
    """Read ``id type radius x y z vx vy vz fx fy fz`` from a LAMMPS text dump."""
    lines = Path(path).read_text().splitlines()
    try:
        i = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    except StopIteration:
        raise LiggghtsError(f"{path}: not a LIGGGHTS dump (no 'ITEM: ATOMS')") from None
    cols = lines[i].split()[2:]
    arr = np.loadtxt(lines[i + 1 :], ndmin=2)
    c = {name: k for k, name in enumerate(cols)}
    order = np.argsort(arr[:, c["id"]])
    arr = arr[order]
    return Dump(
        ids=arr[:, c["id"]].astype(np.int64),
        radii=arr[:, c["radius"]],
        positions=arr[:, [c["x"], c["y"], c["z"]]],
        velocities=arr[:, [c["vx"], c["vy"], c["vz"]]],
        forces=arr[:, [c["fx"], c["fy"], c["fz"]]],
    )
