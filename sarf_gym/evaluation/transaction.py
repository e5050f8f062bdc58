"""Replacing a result set (a directory, and optionally the README section derived from it) all at once.

A run that is killed at any instant leaves either the old result set or the new one, never a mix, and
its README section matches it once the next run (or :func:`recover`) has looked at the directory.

How (why this design, not per-file replaces or a journal alone):

1. The new set is written and fsynced in a staging directory beside the output directory
   (``.{name}.staging-*``, same filesystem), with the files of the old directory that no run writes
   (``README.md``, dotfiles) copied over. A kill here leaves the old set untouched; the staging is removed
   by the next run.
2. The README text is derived from the *staged* set and written beside the README, then a journal
   (``.{name}.journal``, written by rename, so complete or absent) records the staged directory's inode
   and the staged README.
3. The staged directory and the output directory swap names in one ``renameat2(RENAME_EXCHANGE)`` (Linux
   3.15+, through ctypes): at every instant the output path holds one complete set. Where the kernel,
   filesystem or OS has no exchange, two renames do it and the journal covers the instant between them.
4. The README is replaced (``os.replace``), the journal removed, the old set deleted.

Recovery rolls forward: a journal means the new set was complete on disk, so the swap (if the output
directory does not have the staged inode yet) and the README replace are redone; staging without a
journal is deleted. Runs on the same output directory are serialised by an ``flock`` on its parent.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import os
import shutil
import stat
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["commit", "recover", "output_problem", "exchange", "RESULT_EXTENSIONS"]

#: What a result directory may hold (beside ``figures/`` and dotfiles); anything else means ``--out`` names
#: some other directory, which a commit would replace as a whole.
RESULT_EXTENSIONS = (".csv", ".md", ".png", ".gif", ".mp4", ".svg", ".json", ".txt")
_KEEP = ("README.md",)  # hand-written files of a result directory that no run writes
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _staging_prefix(out: Path) -> str:
    return f".{out.name}.staging-"


def _readme_prefix(readme: Path, out: Path) -> str:
    return f".{readme.name}.staging-{out.name}-"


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
            return (f"holds {foreign[:5]}, which are not results: a run replaces the whole directory, so name "
                    "a new or empty directory or a previous result directory")
    return None


def _belongs_to_a_result_set(path: Path) -> bool:
    if path.name.startswith(".") or path.name in _KEEP:
        return True
    if path.is_dir():
        return path.name == "figures"
    return path.suffix in RESULT_EXTENSIONS


@contextmanager
def _locked(directory: Path):
    fd = os.open(directory, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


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
    if out.is_dir():  # the hand-written files and dotfiles of the old directory stay
        for path in out.iterdir():
            keep = path.name in _KEEP or (path.name.startswith(".") and not path.name.startswith(".staging-"))
            if keep and path.is_file() and path.name not in files:
                shutil.copy2(path, staging / path.name)
    for directory in sorted({(staging / rel).parent for rel in files}, key=lambda p: -len(p.parts)):
        _fsync(directory)
    _fsync(staging)


def commit(out: Path, files: dict[str, bytes], readme: Path | None = None) -> None:
    """Replace the result set in directory ``out`` by ``files`` (relative path -> bytes) and, with
    ``readme``, that file's results section by one derived from the new set, all at once (see the module
    docstring). An exception before the swap leaves everything as it was."""
    out = Path(out).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    readme = None if readme is None else Path(readme).absolute()
    with _locked(out.parent):
        _recover_locked(out, readme)
        staging, staged_readme = None, None
        try:
            staging = _stage(out, files)
            if readme is not None:
                staged_readme = _stage_readme(Path(readme).absolute(), staging, out)
            journal = {"staging": staging.name, "inode": os.stat(staging).st_ino,
                       "readme": None if readme is None else str(Path(readme).absolute()),
                       "staged_readme": None if staged_readme is None else str(staged_readme)}
            tmp = _journal(out).with_name(_journal(out).name + ".tmp")
            _write(tmp, json.dumps(journal).encode())
            os.replace(tmp, _journal(out))
            _fsync(out.parent)
        except BaseException:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)
            if staged_readme is not None:
                staged_readme.unlink(missing_ok=True)
            raise
        _roll_forward(out, journal)


def _stage_readme(readme: Path, staging: Path, out: Path) -> Path | None:
    from sarf_gym.evaluation.readme import readme_text

    text = readme_text(readme, staging)
    if text is None:
        return None
    fd, name = tempfile.mkstemp(prefix=_readme_prefix(readme, out), dir=readme.parent)
    os.close(fd)
    _write(Path(name), text.encode())
    return Path(name)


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
    if journal["staged_readme"] and Path(journal["staged_readme"]).exists():
        os.replace(journal["staged_readme"], journal["readme"])
        _fsync(Path(journal["readme"]).parent)
    _journal(out).unlink()
    _fsync(out.parent)
    shutil.rmtree(staging, ignore_errors=True)  # now the old set


def _recover_locked(out: Path, readme: Path | None) -> None:
    journal_file = _journal(out)
    if journal_file.exists():
        _roll_forward(out, json.loads(journal_file.read_text()))
    for leftover in out.parent.glob(_staging_prefix(out) + "*"):
        shutil.rmtree(leftover, ignore_errors=True)
    readmes = [out.parent.glob(_readme_prefix(Path("*"), out) + "*")]
    if readme is not None:
        readmes.append(readme.parent.glob(_readme_prefix(readme, out) + "*"))
    for leftover in (p for found in readmes for p in found):
        leftover.unlink(missing_ok=True)
    journal_file.with_name(journal_file.name + ".tmp").unlink(missing_ok=True)
    if out.is_dir():  # the per-file staging of earlier versions, inside the output directory
        for leftover in out.glob(".staging-*"):
            shutil.rmtree(leftover, ignore_errors=True)


def recover(out: Path, readme: Path | None = None) -> None:
    """Finish or undo what a killed commit to ``out`` left: roll a journaled commit forward (the result set
    and its README), delete staging that has no journal (also a staged ``readme``). Every commit starts
    with this."""
    out = Path(out).absolute()
    if out.parent.is_dir():
        with _locked(out.parent):
            _recover_locked(out, None if readme is None else Path(readme).absolute())
