"""Replacing a result set (a directory) all at once.

A run that is killed at any instant leaves either the old result set or the new one, never a mix, once the
next run (or :func:`recover`) has looked at the directory.

How (why this design, not per-file replaces or a journal alone):

1. The new set is written and fsynced in a staging directory beside the output directory
   (``.{name}.staging-*``, same filesystem), with the files of the old directory that no run writes
   (``README.md``, dotfiles) and the result sets other commands nest in it (:data:`NESTED_SETS`, copied
   under the directory's own lock) copied over. A kill here leaves the old set untouched; the staging is removed
   by the next run.
2. A journal (``.{name}.journal``, written by rename, so complete or absent) records the staged
   directory's inode.
3. The staged directory and the output directory swap names in one ``renameat2(RENAME_EXCHANGE)`` (Linux
   3.15+, through ctypes): at every instant the output path holds one complete set. Where the kernel,
   filesystem or OS has no exchange, two renames do it and the journal covers the instant between them.
4. The journal is removed, the old set deleted.

Recovery rolls forward: a journal means the new set was complete on disk, so the swap is redone if the
output directory does not have the staged inode yet; staging without a journal is deleted. Runs on the same
output directory are serialised by an ``flock`` on its parent where :mod:`fcntl` exists (POSIX), else by a
lock file made with ``O_EXCL`` beside it (Windows), so that the module imports on every platform.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import stat
import sys
import tempfile
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

__all__ = ["commit", "recover", "output_problem", "exchange", "RESULT_EXTENSIONS", "NESTED_SETS"]

#: What a result directory may hold (beside ``figures/`` and dotfiles); anything else means ``--out`` names
#: some other directory, which a commit would replace as a whole.
RESULT_EXTENSIONS = (".csv", ".md", ".png", ".gif", ".mp4", ".svg", ".json", ".txt")
_KEEP = ("README.md",)  # hand-written files of a result directory that no run writes
#: Result sets that other commands write inside a result directory: a run that replaces the directory keeps
#: them as they are (the robustness battery writes ``results/robustness/`` with a commit of its own).
NESTED_SETS = ("robustness",)
_LOCK_FILE = ".sarf-results.lock"
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _staging_prefix(out: Path) -> str:
    return f".{out.name}.staging-"


def _journal(out: Path) -> Path:
    return out.parent / f".{out.name}.journal"


def exchange(a: Path, b: Path) -> bool:
    """Swap the names of ``a`` and ``b`` atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if this
    system cannot (another OS, an old kernel, a filesystem without it)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):  # a libc without renameat2 (glibc < 2.28, some musl)
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def output_problem(out: Path) -> str | None:
    """Why a result set cannot go to ``out`` (None if it can): checked by the CLI before any work."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        return "exists and is not a directory (the result set is a directory)"
    ancestor = out.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"{ancestor} is a file, not a directory"
    try:  # the new set is staged beside out: probe that a directory can be made there
        os.rmdir(tempfile.mkdtemp(prefix=_staging_prefix(out), dir=ancestor))
    except OSError as exc:
        return f"cannot write in {ancestor} ({exc.strerror}; the new set is staged beside {out.name})"
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if not _belongs_to_a_result_set(p))
        if foreign:
            return (
                f"holds {foreign[:5]}, which are not results: a run replaces the whole directory, so name "
                "a new or empty directory or a previous result directory"
            )
    return None


def _belongs_to_a_result_set(path: Path) -> bool:
    if path.name.startswith(".") or path.name in _KEEP:
        return True
    if path.is_dir():
        return path.name == "figures" or path.name in NESTED_SETS
    return path.suffix in RESULT_EXTENSIONS


@contextmanager
def _locked(directory: Path):
    try:
        import fcntl
    except ImportError:  # not POSIX (Windows): a lock file instead of flock
        with _lock_file(directory / _LOCK_FILE):
            yield
        return
    fd = os.open(directory, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


#: How long a run waits for another run's lock file before it says so (a killed run leaves the file).
LOCK_TIMEOUT_S = 600.0


@contextmanager
def _lock_file(path: Path, timeout_s: float | None = None):
    """Exclusive while ``path`` exists: made with ``O_CREAT | O_EXCL``, which is atomic on every OS."""
    timeout_s = LOCK_TIMEOUT_S if timeout_s is None else timeout_s
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            break
        except FileExistsError:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"{path} has been held for over {timeout_s:.0f} s: another run writes these "
                    "results, or a killed run left the lock file (delete it if no run is going)"
                ) from None
            time.sleep(0.05)
    try:
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        yield
    finally:
        path.unlink(missing_ok=True)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _stage(out: Path, files: dict[str, bytes]) -> Path:
    staging = Path(tempfile.mkdtemp(prefix=_staging_prefix(out), dir=out.parent))
    try:
        _fill(staging, out, files)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return staging


def _fill(staging: Path, out: Path, files: dict[str, bytes]) -> None:
    # mkdtemp makes it 0700: give it the old directory's mode, or what mkdir would
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(staging, stat.S_IMODE(os.stat(out).st_mode) if out.is_dir() else 0o777 & ~umask)
    for rel, data in files.items():
        _write(staging / rel, data)
    if out.is_dir():  # the hand-written files, dotfiles and nested sets of the old directory stay
        for path in out.iterdir():
            keep = path.name in _KEEP or (path.name.startswith(".") and not path.name.startswith((".staging-", _LOCK_FILE)))
            if keep and path.is_file() and path.name not in files:
                shutil.copy2(path, staging / path.name)
            elif path.name in NESTED_SETS and path.is_dir() and not any(rel.startswith(path.name + "/") for rel in files):
                _copy_synced(path, staging / path.name)
    for directory in sorted({(staging / rel).parent for rel in files}, key=lambda p: -len(p.parts)):
        _fsync(directory)
    _fsync(staging)


def _copy_synced(source: Path, target: Path) -> None:
    """A copy of the directory ``source`` at ``target``, every file and directory of it fsynced."""
    shutil.copytree(source, target)
    for directory, _, names in sorted(os.walk(target), key=lambda entry: -len(Path(entry[0]).parts)):
        for name in names:
            _fsync(Path(directory) / name)
        _fsync(Path(directory))


def _nested_sets_locked(out: Path):
    """The lock of ``out`` itself while it holds a nested set (:data:`NESTED_SETS`), whose own commits lock
    it: a run that copies the set and swaps ``out`` cannot lose a commit of the set made in between."""
    if out.is_dir() and any((out / name).is_dir() for name in NESTED_SETS):
        return _locked(out)
    return nullcontext()


def commit(out: Path, files: dict[str, bytes]) -> None:
    """Replace the result set in directory ``out`` by ``files`` (relative path -> bytes) all at once (see
    the module docstring). An exception before the swap leaves everything as it was."""
    out = Path(out).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    with _locked(out.parent), _nested_sets_locked(out):
        _recover_locked(out)
        staging = None
        try:
            staging = _stage(out, files)
            journal = {"staging": staging.name, "inode": os.stat(staging).st_ino}
            tmp = _journal(out).with_name(_journal(out).name + ".tmp")
            _write(tmp, json.dumps(journal).encode())
            os.replace(tmp, _journal(out))
            _fsync(out.parent)
        except BaseException:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)
            raise
        _roll_forward(out, journal)


def _roll_forward(out: Path, journal: dict) -> None:
    staging = out.parent / journal["staging"]
    if not (out.exists() and os.stat(out).st_ino == journal["inode"]):  # the swap is still to do
        if not out.exists():
            os.rename(staging, out)
        elif not exchange(staging, out):
            trash = Path(tempfile.mkdtemp(prefix=_staging_prefix(out), dir=out.parent))
            os.rename(out, trash / "old")
            os.rename(staging, out)
            staging = trash
        _fsync(out.parent)
    _journal(out).unlink()
    _fsync(out.parent)
    shutil.rmtree(staging, ignore_errors=True)  # now the old set


def _recover_locked(out: Path) -> None:
    journal_file = _journal(out)
    if journal_file.exists():
        _roll_forward(out, json.loads(journal_file.read_text()))
    for leftover in out.parent.glob(_staging_prefix(out) + "*"):
        shutil.rmtree(leftover, ignore_errors=True)
    journal_file.with_name(journal_file.name + ".tmp").unlink(missing_ok=True)
    if out.is_dir():  # the per-file staging of earlier versions, inside the output directory
        for leftover in out.glob(".staging-*"):
            shutil.rmtree(leftover, ignore_errors=True)


def recover(out: Path) -> None:
    """Finish or undo what a killed commit to ``out`` left: roll a journaled commit forward, delete staging
    that has no journal. Every commit starts with this."""
    out = Path(out).absolute()
    if out.parent.is_dir():
        with _locked(out.parent):
            _recover_locked(out)
