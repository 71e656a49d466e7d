"""Output folders and whole-or-nothing files.

* :func:`prepare` checks an output folder before any computation (it is a folder or can be
  made one, it is writable, it has room for the expected outputs) and clears the files of
  an earlier run that gelswell wrote there, so that a folder never mixes two runs; under MPI
  rank 0 checks and every rank gets the same verdict (:func:`gelswell.mpi.agree`) before any
  other collective call.
* :func:`write_atomic` writes a file under a temporary name and renames it, so that a file
  is either the old one, the new one whole, or absent; a full disk or a permission error
  becomes one :class:`~gelswell.errors.OutputError` sentence.
"""
from __future__ import annotations

import errno
import os
import shutil
import socket
import tempfile
from pathlib import Path

from gelswell import signals
from gelswell.errors import OutputError
from gelswell.mpi import agree, is_root

#: the files of one ``gelswell run`` (cleared by :func:`prepare` before a new run)
RUN_FILES = ("history.csv", "profiles.npz", "summary.json", "fields.xdmf", "fields.h5",
             "checkpoint.npz", ".gelswell-reserve")
#: the space a run holds back in its folder, so that a full disk still lets it say so
RESERVE_BYTES = 64 * 1024
#: free space kept beyond what the outputs are estimated to need
MARGIN_BYTES = 256 * 1024


def _describe(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "the disk is full"
    return exc.strerror or type(exc).__name__


def _check_creatable(out: Path) -> str | None:
    """Why the missing folder ``out`` could not be made (one sentence), or None; a probe
    folder is made (and removed) in its nearest existing ancestor, nothing is left."""
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"cannot create the output folder {str(out)!r} ({str(parent)!r} is a file)."
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".gelswell-probe-", dir=parent))
    except OSError as exc:
        return f"cannot create the output folder {str(out)!r} ({_describe(exc)})."
    return None


def check(out: Path, need_bytes: int = 0, make: bool = True) -> str | None:
    """Why ``out`` cannot take the outputs (one sentence), or None; makes the folder
    (with ``make=False`` only checks that it could be made, if it is missing)."""
    if out.exists() and not out.is_dir():
        return f"the output folder {str(out)!r} exists and is not a folder."
    if not make and not out.exists():
        return _check_creatable(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create the output folder {str(out)!r} ({_describe(exc)})."
    probe = out / f".gelswell-write-test-{os.getpid()}"
    try:
        with open(probe, "wb") as fh:
            fh.write(b"0" * 512)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        return f"the output folder {str(out)!r} is not writable ({_describe(exc)})."
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    free = shutil.disk_usage(out).free
    if need_bytes and free < need_bytes + MARGIN_BYTES:
        return (f"not enough free space in {str(out)!r}: the outputs need about "
                f"{(need_bytes + MARGIN_BYTES) / 1024:.0f} KiB and {free / 1024:.0f} KiB "
                "are free.")
    return None


def clear(out: Path, names=RUN_FILES) -> None:
    """Remove gelswell's own files ``names`` (and their temporary files) from ``out``."""
    for name in names:
        for p in (out / name, *out.glob(f".{name}.*.tmp")):
            try:
                p.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise OutputError(f"cannot remove {str(p)!r} of an earlier run "
                                  f"({_describe(exc)}).") from None


def prepare(out_dir, *, need_bytes: int = 0, clear_files=RUN_FILES, comm=None,
            root_only: bool = True, make: bool = True, take: bool = False) -> Path:
    """Check ``out_dir`` (see :func:`check`) and clear ``clear_files``; every rank of
    ``comm`` (default: the launched ranks) raises the same :class:`OutputError` if it
    cannot be used.  ``root_only``: only rank 0 touches the folder; ``make=False``: a
    missing folder is not made, only checked to be makeable; ``take``: the folder is
    locked for this run (:func:`lock`) before anything in it is cleared."""
    out = Path(out_dir)
    message = None
    root = is_root(comm) if comm is not None else _launched_root()
    if root or not root_only:
        try:
            message = check(out, need_bytes, make)
            if message is None and take:
                message = lock(out)
            if message is None and clear_files and out.is_dir():
                clear(out, clear_files)
        except OutputError as exc:
            message = str(exc)
    message = agree(message, comm)
    if message:
        raise OutputError(message)
    return out


def _launched_root() -> bool:
    from gelswell.mpi import launched_rank
    return launched_rank() == 0


def write_atomic(path, write, mode: str = "w") -> Path:
    """``write(fh)`` into a temporary file beside ``path``, then rename it to ``path``; a
    SIGINT or SIGTERM meanwhile takes effect once the file is whole."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with signals.deferred():
        try:
            with open(tmp, mode, **({"newline": ""} if "b" not in mode else {})) as fh:
                write(fh)
            tmp.replace(path)
        except OSError as exc:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise OutputError(f"cannot write {str(path)!r} ({_describe(exc)}).") from None
    return path


#: the lock of a folder a run writes into: "host pid"
LOCK = ".gelswell-lock"


def lock(out: Path) -> str | None:
    """Take ``out`` for this process (:data:`LOCK`, made exclusively); the sentence why not
    if a live gelswell run on this host holds it (a lock of a dead process, or of this one,
    is taken over)."""
    path = out / LOCK
    me = f"{socket.gethostname()} {os.getpid()}"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is None:          # stale, or ours: take it over
                path.unlink(missing_ok=True)
                continue
            return (f"the output folder {str(out)!r} is in use by another gelswell run "
                    f"(process {holder} on this host): choose another --out, or wait for it "
                    f"to end (a lock left by a killed run is taken over; {LOCK}).")
        with os.fdopen(fd, "w") as fh:
            fh.write(me + "\n")
        return None
    return None


def _holder(path: Path) -> int | None:
    """The live process other than this one that holds the lock ``path``, or None."""
    try:
        host, pid = path.read_text().split()
        pid = int(pid)
    except (OSError, ValueError):
        return None
    if pid == os.getpid() and host == socket.gethostname():
        return None                                   # this process's own
    if host != socket.gethostname():
        return pid                                    # another host's: assume alive
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return pid


def unlock(out_dir) -> None:
    """Release this process's lock of ``out_dir`` (rank 0; nothing if it holds none)."""
    path = Path(out_dir) / LOCK
    try:
        host, pid = path.read_text().split()
        if host == socket.gethostname() and int(pid) == os.getpid():
            path.unlink()
    except (OSError, ValueError):
        pass


def reserve(out_dir) -> None:
    """Hold :data:`RESERVE_BYTES` of the disk in ``out_dir/.gelswell-reserve``."""
    try:
        with open(Path(out_dir) / ".gelswell-reserve", "wb") as fh:
            fh.write(b"\0" * RESERVE_BYTES)
    except OSError as exc:
        raise OutputError(f"cannot write into {str(out_dir)!r} ({_describe(exc)}).") from None


def release(out_dir) -> None:
    """Give the reserved space back (before the last words of a run on a full disk)."""
    try:
        (Path(out_dir) / ".gelswell-reserve").unlink()
    except OSError:
        pass


def run_bytes(n_steps: int, n_profiles: int, n_points: int, n_fields: int = 17,
              xdmf_values: int = 0) -> int:
    """About how many bytes the files of a run take (history, profiles, summary, XDMF)."""
    history = (n_steps + 2) * 10 * 26
    profiles = (n_profiles + 2) * n_fields * n_points * 8 + 4096
    summary = 16 * 1024
    xdmf = (n_profiles + 2) * (xdmf_values * 8 + 2048) if xdmf_values else 0
    return history + 2 * profiles + summary + xdmf + RESERVE_BYTES


__all__ = ["RUN_FILES", "check", "clear", "prepare", "write_atomic", "run_bytes", "reserve",
           "release", "lock", "unlock", "LOCK"]
