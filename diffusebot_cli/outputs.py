"""Output paths checked before any work: a command that would fail to write, or would overwrite its
own input or a file that is not its kind of artifact, stops with one line before it starts.

A make pipeline reruns a stage over its previous output, so replacing an artifact of the same kind
stays allowed (writes are atomic, ``artifacts.atomic_path``). Refused: the input itself as the
output, a folder or a path under a file, a folder that cannot be written, a wrong suffix, and an
existing file that is not an artifact of the kind about to be written (a user's file).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from diffusebot_cli.errors import DiffusebotError

# Each checked output file and the state it had when checked (None: absent); ``atomic_path``
# refuses to replace one that another process wrote meanwhile (``guard_replace``).
_EXPECTED: dict[Path, tuple[int, int, int] | None] = {}


def _stamp(path: Path) -> tuple[int, int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


def guard_replace(path: Path) -> None:
    """Before replacing ``path``: fail if it is a checked output that changed since this process
    checked or last wrote it (two commands writing one ``-o``: the second to finish fails, saying
    so, instead of silently replacing the first one's result)."""
    key = Path(path).resolve()
    if key in _EXPECTED and _stamp(key) != _EXPECTED[key]:
        raise DiffusebotError(f"{path}: another process wrote it while this command ran; not replacing its "
                              f"result (run one command per output)")


def replaced(path: Path) -> None:
    """Record ``path``'s state after this process replaced it."""
    key = Path(path).resolve()
    if key in _EXPECTED:
        _EXPECTED[key] = _stamp(key)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _artifact_kind(path: Path) -> str | None:
    """The ``kind`` root attribute of an HDF5 artifact, None for any other file."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            kind = f.attrs.get("kind")
    except (OSError, ValueError):
        return None
    return kind.decode() if isinstance(kind, bytes) else (str(kind) if kind is not None else None)


def _writable_folder(path: Path, flag: str) -> None:
    """The first existing ancestor of ``path`` must be a folder this process can create files in."""
    ancestor = path.parent
    while not ancestor.exists():
        if ancestor == ancestor.parent:
            break
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise DiffusebotError(f"{flag} {path}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise DiffusebotError(f"{flag} {path}: cannot write in {ancestor} (permission denied)")


def check_output(
    path: Path | None,
    flag: str,
    *,
    kind: str | tuple[str, ...] | None = None,
    suffixes: Iterable[str] | None = None,
    inputs: Iterable[Path | None] = (),
    folder: bool = False,
) -> Path | None:
    """Check one output before the work that produces it.

    Parameters
    ----------
    path : the output (None: not requested, nothing to check).
    flag : the option naming it in messages, e.g. ``-o``.
    kind : the artifact kind(s) an existing file at ``path`` may be (it is replaced); None: any file
        with an allowed suffix may be replaced.
    suffixes : allowed suffixes (lower case, with the dot); None: any.
    inputs : the command's input files; none of them may be the output.
    folder : the output is a folder (created if missing; an existing file there is refused).

    Returns
    -------
    ``path`` unchanged.
    """
    if path is None:
        return None
    path = Path(path)
    for source in inputs:
        if source is not None and (_same_file(path, Path(source)) or path.resolve() == Path(source).resolve()):
            raise DiffusebotError(f"{flag} {path}: is this command's input; writing it would destroy it "
                                  f"(choose another output path)")
    if folder:
        if path.exists() and not path.is_dir():
            raise DiffusebotError(f"{flag} {path}: is a file, not a folder")
        if path.is_dir():
            if not os.access(path, os.W_OK | os.X_OK):
                raise DiffusebotError(f"{flag} {path}: cannot write in {path} (permission denied)")
            return path
        _writable_folder(path, flag)
        return path
    if path.is_dir():
        raise DiffusebotError(f"{flag} {path}: is a folder; give a file name")
    if suffixes is not None:
        allowed = tuple(suffixes)
        if path.suffix.lower() not in allowed:
            raise DiffusebotError(f"{flag} {path}: expected a {' or '.join(allowed)} file name")
    _writable_folder(path, flag)
    if path.exists():
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise DiffusebotError(f"{flag} {path}: cannot replace it (permission denied in {path.parent})")
        if kind is not None:
            kinds = (kind,) if isinstance(kind, str) else tuple(kind)
            found = _artifact_kind(path)
            if found not in kinds:
                what = f"a {found} artifact" if found else "not a diffusebot artifact"
                raise DiffusebotError(f"{flag} {path}: exists and is {what}; refusing to overwrite it with a "
                                      f"{kinds[0]} artifact (move it or choose another path)")
    _EXPECTED[path.resolve()] = _stamp(path)
    return path
