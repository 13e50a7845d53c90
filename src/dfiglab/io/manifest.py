"""What dfiglab wrote into an output directory, and writes that never lose a user's file.

Every command that writes a directory records its files in ``.dfiglab-manifest.json``
(tool version, command, UTC time, and per file: size and sha256). Ownership is decided by
that record only, never by a file's name:

- a non-empty directory is refused unless ``force``;
- with ``force`` a file that would be replaced must be listed in the manifest *and* still
  have the recorded size and sha256; any other file in the way (a user's ``index.html``,
  a listed file the user has since edited) is named and the whole write is refused before
  any file of the directory changes;
- files are first written into a private staging directory inside the output directory
  (so nothing is ever written outside it) and moved into place with :func:`os.replace`
  (atomic on one file system) only after every conflict check has passed.

Single files (``--table``, a map image) use :func:`check_new_file` and
:func:`atomic_write_bytes` / :func:`atomic_write_text`: an existing file is refused unless
``force``, and the write is a temporary file in the same directory plus ``os.replace``.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from dfiglab.params import ParameterError
from dfiglab.version import __version__

__all__ = ["MANIFEST_NAME", "OutputConflictError", "StagedOutput", "read_manifest",
           "stage_output_dir", "check_new_file", "atomic_write_bytes", "atomic_write_text",
           "sha256_of"]

MANIFEST_NAME = ".dfiglab-manifest.json"
"""File name of the manifest in every output directory dfiglab writes."""
STAGING_PREFIX = ".dfiglab-staging-"
MANIFEST_FORMAT = 1
NAME_MAX_BYTES = 255


class OutputConflictError(ParameterError):
    """Writing would replace or lose a file dfiglab does not own; nothing was written."""


def sha256_of(path: Path, chunk: int = 1 << 20) -> str:
    """Hex sha256 of a file's content."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def _os_message(what: str, exc: OSError) -> str:
    return f"{what}: {exc.strerror or exc}"


def _check_name(path: Path, what: str) -> None:
    if not str(path).strip():
        raise ParameterError(f"{what}: empty path")
    if "\x00" in str(path):
        raise ParameterError(f"{what} {str(path)[:60]!r}: a path cannot hold a NUL character")
    for part in path.parts:
        if len(os.fsencode(part)) > NAME_MAX_BYTES:
            raise ParameterError(f"{what} {str(path)[:60]!r}...: a path component is longer "
                                 f"than {NAME_MAX_BYTES} bytes")


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory and
    :func:`os.replace`: readers see the old file or the new one, never a partial one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:40]}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def check_new_file(path: str | Path, force: bool, what: str = "output file") -> Path:
    """Refuse an unusable single-file output before any work: an empty path, a name over
    255 bytes, a parent that is missing or not a directory or not writable, a directory in
    the way, or an existing file without ``force``. Returns the path."""
    if not str(path).strip():
        raise ParameterError(f"{what}: empty path")
    p = Path(path)
    _check_name(p, what)
    parent = p.parent
    if not parent.is_dir():
        raise ParameterError(f"{what} {str(p)!r}: parent directory {str(parent)!r} does not "
                             f"exist or is not a directory")
    if p.is_dir():
        raise ParameterError(f"{what} {str(p)!r} is a directory")
    if p.exists() and not force:
        raise ParameterError(f"{what} {str(p)!r} exists; choose another name or pass --force "
                             f"to replace it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {str(p)!r}: directory {str(parent)!r} is not writable")
    return p


def read_manifest(directory: str | Path) -> dict:
    """The manifest of ``directory`` (``{}`` when there is none; a damaged one is empty,
    so nothing in the directory counts as dfiglab's)."""
    path = Path(directory) / MANIFEST_NAME
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or not isinstance(data.get("files"), dict):
        return {}
    return data


def _entries(directory: Path) -> list[Path]:
    try:
        return [p for p in directory.iterdir()]
    except OSError as exc:
        raise ParameterError(_os_message(f"output directory {str(directory)!r}", exc)) from None


@dataclass
class StagedOutput:
    """An output directory being written: write into :attr:`path` (a private staging
    directory inside :attr:`final`), then :meth:`commit` or :meth:`discard`."""

    final: Path
    path: Path
    force: bool
    command: Sequence[str]
    created_dir: bool
    committed: list[Path] = field(default_factory=list)
    done: bool = False

    def _planned(self) -> list[str]:
        out = []
        for root, _dirs, files in os.walk(self.path):
            for name in files:
                out.append(Path(root, name).relative_to(self.path).as_posix())
        return sorted(out)

    def conflicts(self, names: Iterable[str]) -> list[str]:
        """Names (relative paths) that exist in :attr:`final` and are not dfiglab's to
        replace: not listed in the manifest, or changed since dfiglab wrote them."""
        listed = read_manifest(self.final).get("files", {})
        bad = []
        root = self.final.resolve()
        for name in names:
            dest = self.final / name
            for parent in list(Path(name).parents)[:-1][::-1]:       # a file where a dir goes
                d = self.final / parent
                if d.exists() and (not d.is_dir() or d.is_symlink()):
                    bad.append(parent.as_posix())
            if not dest.resolve().is_relative_to(root):
                bad.append(name)
                continue
            if not (dest.exists() or dest.is_symlink()):
                continue
            rec = listed.get(name)
            if (not self.force or not isinstance(rec, dict) or dest.is_symlink()
                    or not dest.is_file() or dest.stat().st_size != rec.get("size")
                    or sha256_of(dest) != rec.get("sha256")):
                bad.append(name)
        return sorted(set(bad))

    def check(self, names: Iterable[str]) -> None:
        """Raise :class:`OutputConflictError` if any of ``names`` may not be replaced."""
        bad = self.conflicts(names)
        if bad:
            shown = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
            why = ("not written by dfiglab (not in its manifest) or changed since"
                   if self.force else "already there")
            raise OutputConflictError(
                f"output directory {str(self.final)!r}: refusing to overwrite {shown} ({why}); "
                f"nothing was written. Move it away or choose another directory")

    def commit(self) -> Path:
        """Check every conflict, then move each staged file into place (atomic per file)
        and write the manifest atomically. Returns :attr:`final`."""
        if self.done:
            return self.final
        names = self._planned()
        try:
            self.check(names)
            old = read_manifest(self.final).get("files", {})
            now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            records = {}
            for name in names:
                src = self.path / name
                records[name] = {"size": src.stat().st_size, "sha256": sha256_of(src),
                                 "written_utc": now}
            for name in names:
                dest = self.final / name
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.path / name, dest)
                self.committed.append(dest)
            # files of earlier runs that are still there unchanged stay dfiglab's
            kept = {k: v for k, v in old.items() if k not in records and isinstance(v, dict)
                    and (self.final / k).is_file()
                    and (self.final / k).stat().st_size == v.get("size")}
            manifest = {"format": MANIFEST_FORMAT, "tool": "dfiglab", "version": __version__,
                        "command": list(self.command), "written_utc": now,
                        "files": dict(sorted({**kept, **records}.items()))}
            atomic_write_text(self.final / MANIFEST_NAME, json.dumps(manifest, indent=2) + "\n")
        except OSError as exc:
            raise ParameterError(_os_message(f"output directory {str(self.final)!r}", exc)) from None
        finally:
            self.discard()
        return self.final

    def discard(self) -> None:
        """Remove the staging directory (and the output directory if this run created it
        and it stayed empty)."""
        self.done = True
        shutil.rmtree(self.path, ignore_errors=True)
        if self.created_dir:
            try:
                self.final.rmdir()          # only succeeds when empty
            except OSError:
                pass


def stage_output_dir(path: str | Path, force: bool = False, command: Sequence[str] = (),
                     expected: Iterable[str] = ()) -> StagedOutput:
    """Prepare writing the output directory ``path`` (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The output directory; created (with parents) if missing.
    force : bool
        Allow a non-empty directory; only files that dfiglab's manifest lists, unchanged,
        may be replaced.
    command : sequence of str
        Recorded in the manifest.
    expected : iterable of str
        File names the command will write, when known: checked now, before any work
        (:meth:`StagedOutput.commit` checks again what was really written).

    Raises
    ------
    ParameterError
        Empty path, over-long names, a file in the way, an unwritable location, a
        non-empty directory without ``force``, or a conflict among ``expected``.
    """
    what = "output directory"
    if not str(path).strip():
        raise ParameterError(f"{what}: empty path")
    out = Path(path)
    _check_name(out, what)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{what} {str(out)!r} exists and is not a directory")
    created = False
    try:
        if not out.exists():
            for parent in out.parents:
                if parent.exists() and not parent.is_dir():
                    raise ParameterError(f"{what} {str(out)!r}: {str(parent)!r} is a file, "
                                         f"not a directory")
            out.mkdir(parents=True)
            created = True
        elif _entries(out) and not force:
            raise ParameterError(f"{what} {str(out)!r} is not empty; choose another "
                                 f"directory or pass --force to replace the files dfiglab "
                                 f"wrote there (its manifest lists them)")
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
    except OSError as exc:
        raise ParameterError(_os_message(f"{what} {str(out)!r}", exc)) from None
    staged = StagedOutput(out, staging, force, tuple(command), created)
    try:
        staged.check(expected)
    except ParameterError:
        staged.discard()
        raise
    return staged
