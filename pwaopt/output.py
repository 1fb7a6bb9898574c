"""Every file pwaopt writes: checked before the work, written atomically, never over an input.

The one helper that every file written goes through (a design rule of the project):
the library's writers (:meth:`pwaopt.PWARX.save`, :func:`pwaopt.io.write_csv`,
figures) call :func:`write_bytes` / :func:`write_text` / :func:`save_figure`,
and a command that writes several files stages them in an :class:`OutputSet`.

Rules
-----
1. **Checked before any work** (:func:`check_output`, :class:`OutputSet`):
   the path is a ``str`` or ``os.PathLike`` (an ``int`` would be taken by
   :func:`open` as a file descriptor); it is not an existing folder, device
   or pipe (only regular files are replaced, so ``/dev/full`` or
   ``/dev/null`` are refused rather than "written"); its folder, or the
   nearest folder above it that exists, is a folder a file can be created
   in (probed by creating and removing an empty file, so read-only mounts
   and permissions are seen whoever runs it); a figure's suffix is a format
   matplotlib writes.
2. **Never over an input or another output**: an output that resolves
   (:func:`os.path.realpath`, following symbolic links, or the same inode
   through a hard link) to an input of the command or to another of its
   outputs is refused with one message naming both.
3. **Atomic**: the content goes to a temporary file in the target's own
   folder (same file system), is flushed and ``fsync``-ed, then renamed over
   the target (:func:`os.replace`).  On any failure (a full disk, a quota,
   a figure that cannot be drawn) the temporary file is removed, an existing
   file at the target is untouched, and the :class:`OSError` names the
   target.  A replaced file keeps its permission bits; a new one gets the
   usual ``0o666`` less the umask.  Missing folders of a target are created
   only when its content is complete.
4. **All or nothing** for a command (:class:`OutputSet`): every output is
   written to its temporary file first; the renames happen only after all
   of them succeeded.
"""

from __future__ import annotations

import io
import os
import secrets
import shutil
import stat
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from pwaopt.exceptions import OutputPathError

__all__ = [
    "OutputSet",
    "check_output",
    "check_output_folder",
    "check_path_type",
    "figure_formats",
    "save_figure",
    "write_bytes",
    "write_text",
]

#: Keyword arguments of every figure pwaopt saves.
FIGURE_OPTIONS: dict[str, Any] = {"dpi": 110, "bbox_inches": "tight"}


def check_path_type(path: Any, name: str = "path") -> Path:
    """``path`` as a :class:`~pathlib.Path`, or a :class:`TypeError` unless it is a ``str`` or ``os.PathLike``.

    An integer is refused on purpose: :func:`open` would take it as an open
    file descriptor.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{name} must be a str or os.PathLike file path, got {type(path).__name__}")
    text = os.fspath(path)
    if not isinstance(text, str):
        raise TypeError(f"{name} must be a str or os.PathLike of str, got {type(text).__name__}")
    if not text:
        raise OutputPathError(f"{name} is an empty path")
    if "\0" in text:
        raise OutputPathError(f"{name} {text!r} contains a NUL character, which no file name can hold")
    return Path(text)


def figure_formats() -> dict[str, str]:
    """File suffixes (without the dot) matplotlib can write here, with their descriptions.

    ``pgf`` only where its TeX engine (``rcParams["pgf.texsystem"]``, xelatex by
    default) is installed: without it matplotlib fails only when it draws, after the work.
    """
    import matplotlib
    from matplotlib.backend_bases import FigureCanvasBase

    formats = dict(FigureCanvasBase.get_supported_filetypes())
    if shutil.which(matplotlib.rcParams["pgf.texsystem"]) is None:
        formats.pop("pgf", None)
    return formats


def _nearest_folder(path: Path) -> Path:
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def _probe_folder(folder: Path, label: str, target: Path) -> None:
    """Create and remove an empty file in ``folder``; an :class:`OutputPathError` if that fails."""
    if not folder.is_dir():
        raise OutputPathError(f"{label} {target}: {folder} is not a folder")
    mode = folder.stat().st_mode
    if not mode & 0o222:
        raise OutputPathError(f"{label} {target}: the folder {folder} is read-only ({stat.filemode(mode)}): "
                              "write the output elsewhere")
    probe = folder / f".pwaopt-probe-{secrets.token_hex(6)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise OutputPathError(f"{label} {target}: cannot create a file in {folder} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)


def check_output(path: Any, label: str = "output", *, figure: bool = False) -> Path:
    """Check that ``path`` can be written (rule 1 of the module docstring); return it as a Path.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    label : str
        How the path is named in messages (e.g. ``"-o/--output"``).
    figure : bool, default False
        The file is a figure: its suffix must be a format matplotlib writes.

    Raises
    ------
    TypeError
        If ``path`` is not a ``str`` or ``os.PathLike``.
    OutputPathError
        If it is an existing folder, device or pipe, its folder cannot hold a
        new file, or (``figure``) its suffix is not a figure format.
    """
    p = check_path_type(path, label)
    if figure:
        formats = figure_formats()
        suffix = p.suffix.lower().lstrip(".")
        if suffix not in formats:
            shown = ", ".join(sorted(formats))
            got = f"'.{suffix}' is not a figure format" if suffix else "has no suffix naming a figure format"
            raise OutputPathError(f"{label} {p}: {got}; use one of {shown}")
    try:
        present = p.exists() or p.is_symlink()
    except OSError as exc:  # e.g. a name longer than the file system allows
        raise OutputPathError(f"{label} {p}: {exc.strerror}") from None
    if present:
        try:
            mode = os.stat(p).st_mode
        except OSError as exc:
            raise OutputPathError(f"{label} {p}: {exc.strerror}") from None
        if stat.S_ISDIR(mode):
            raise OutputPathError(f"{label} {p} is a folder: give a file name")
        if not stat.S_ISREG(mode):
            raise OutputPathError(
                f"{label} {p} is not a regular file (a device or a pipe): only files are written"
            )
        if not mode & 0o222:
            raise OutputPathError(f"{label} {p} is read-only ({stat.filemode(mode)}): it is not replaced")
    _probe_folder(_nearest_folder(Path(os.path.realpath(p))), label, p)
    return p


def check_output_folder(path: Any, label: str = "output folder") -> Path:
    """Check that ``path`` is, or can become, a folder that files can be written in; return it as a Path.

    The check of rule 1 for a command that writes a folder of files
    (``pwaopt study --out``, ``pwaopt demo --out``), made before its work.

    Raises
    ------
    TypeError
        If ``path`` is not a ``str`` or ``os.PathLike``.
    OutputPathError
        If it exists and is not a folder, or it (or the nearest folder above
        it that exists) cannot hold a new file.
    """
    p = check_path_type(path, label)
    if p.exists() and not p.is_dir():
        raise OutputPathError(f"{label} {p} exists and is not a folder: name a folder to write the files in")
    _probe_folder(p if p.is_dir() else _nearest_folder(p), label, p)
    return p


def _same_file(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


# --------------------------------------------------------------------------- atomic writes
def _new_mode(target: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        return -1  # a new file: the umask applies at creation


class _WriteError(OSError):
    """An OSError whose text is its message alone (no ``[Errno N]`` prefix); ``errno`` and the reason are kept."""

    def __init__(self, errno: int | None, message: str, reason: str) -> None:
        super().__init__(errno, message)
        self.reason = reason

    def __str__(self) -> str:
        return str(self.strerror)


def _write_error(target: Path, exc: OSError) -> OSError:
    reason = getattr(exc, "reason", None) or exc.strerror or str(exc)
    return _WriteError(exc.errno, f"could not write {target}: {reason}; nothing was written"
                       + (f" and the existing {target.name} is unchanged" if target.exists() else ""), reason)


def _real(target: Path) -> Path:
    """Where ``target``'s content goes: through a symbolic link to the file it names."""
    return Path(os.path.realpath(target)) if target.is_symlink() else target


def _make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and the missing folders above it; return those created, deepest first."""
    missing: list[Path] = []
    probe = folder
    while not probe.exists() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    created: list[Path] = []
    try:
        for d in reversed(missing):
            d.mkdir()
            created.insert(0, d)
    except OSError:
        _remove_folders(created)
        raise
    return created


def _remove_folders(created: list[Path]) -> None:
    """Remove the (still empty) folders of :func:`_make_folders`, deepest first."""
    for d in created:
        try:
            d.rmdir()
        except OSError:  # not empty (another file went there): keep it
            continue


def _remove(path: Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


#: Longest file name, in bytes, of the common file systems (ext4, XFS, APFS, NTFS's 255 UTF-16 units).
_NAME_MAX: int = 255


def _temporary(folder: Path, name: str) -> tuple[int, Path]:
    """A new, empty, exclusively created file ``.NAME.XXXXXXXX.tmp`` in ``folder``: (descriptor, path).

    ``NAME`` is shortened (whole characters, UTF-8 bytes counted) so that the
    temporary name fits in ``_NAME_MAX`` bytes whenever the target's does.
    """
    room = _NAME_MAX - len(".") - len(".12345678.tmp")
    stem = name.encode("utf-8", "surrogateescape")[:room].decode("utf-8", "ignore")
    for _ in range(100):
        candidate = folder / f".{stem}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), candidate
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary file name in {folder}")  # pragma: no cover


def _stage(target: Path, fill: Callable[[Any], None]) -> Path:
    """Write a temporary file beside ``target`` with ``fill(binary_file)``, fsync it; return its path.

    Missing folders above ``target`` are created (the temporary file needs
    them) and removed again if writing fails.  The temporary file gets the
    permission bits of an existing ``target``.
    """
    real = _real(target)
    created: list[Path] = []
    tmp: Path | None = None
    try:
        created = _make_folders(real.parent)
        fd, tmp = _temporary(real.parent, real.name)
        with os.fdopen(fd, "wb") as fh:
            fill(fh)
            fh.flush()
            os.fsync(fh.fileno())
        mode = _new_mode(real)
        if mode >= 0:
            os.chmod(tmp, mode)
        return tmp
    except BaseException as exc:
        if tmp is not None:
            _remove(tmp)
        _remove_folders(created)
        if isinstance(exc, OSError):
            raise _write_error(target, exc) from None
        raise


def _commit(tmp: Path, target: Path) -> None:
    real = _real(target)
    try:
        os.replace(tmp, real)
    except OSError as exc:
        _remove(tmp)
        raise _write_error(target, exc) from None
    try:  # make the rename itself durable (not possible on every file system)
        fd = os.open(real.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_bytes(path: Any, data: bytes, *, label: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically (rules 1 and 3 of the module docstring); return the Path.

    Raises
    ------
    TypeError
        If ``path`` is not a ``str`` or ``os.PathLike``.
    OutputPathError
        If ``path`` is a folder, a device or a pipe, or cannot be created.
    OSError
        If writing fails (e.g. a full disk); the message names the file, and
        an existing file at ``path`` is unchanged.
    """
    target = check_output(path, label)
    _commit(_stage(target, lambda fh: fh.write(data)), target)
    return target


def write_text(path: Any, text: str, *, label: str = "output") -> Path:
    """:func:`write_bytes` of ``text`` encoded as UTF-8."""
    return write_bytes(path, text.encode("utf-8"), label=label)


def _figure_bytes(fig: Any, target: Path) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format=target.suffix.lower().lstrip("."), **FIGURE_OPTIONS)
    return buf.getvalue()


def save_figure(fig: Any, path: Any, *, label: str = "figure") -> Path:
    """Draw a matplotlib figure in memory in the format of ``path``'s suffix, then :func:`write_bytes` it.

    Raises
    ------
    OutputPathError
        If the suffix is not a format matplotlib writes, or the path cannot
        be written (see :func:`check_output`).
    OSError
        If writing fails; an existing file is unchanged.
    """
    target = check_output(path, label, figure=True)
    return write_bytes(target, _figure_bytes(fig, target), label=label)


# --------------------------------------------------------------------------- a command's outputs
class OutputSet:
    """The outputs of one command: checked together up front, written all or nothing.

    Parameters
    ----------
    outputs : mapping of label -> path or None
        The files the command will write, e.g. ``{"-o/--output": "m.json",
        "--figure": "m.png"}``; ``None`` entries (an output not asked for)
        are skipped.
    inputs : mapping of label -> path or None
        The files it reads; no output may resolve to one of them.
    figures : iterable of str
        Labels of ``outputs`` that are figures (their suffix is checked).

    Raises
    ------
    OutputPathError
        If an output resolves to an input or to another output (the message
        names both), or fails :func:`check_output`.
    TypeError
        If a path is not a ``str`` or ``os.PathLike``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with OutputSet({"-o": d / "a.txt", "--log": d / "b.txt"}) as out:
    ...     out.stage_bytes("-o", b"one")
    ...     out.stage_bytes("--log", b"two")
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    """

    def __init__(
        self,
        outputs: Mapping[str, Any],
        inputs: Mapping[str, Any] | None = None,
        *,
        figures: Iterable[str] = (),
    ) -> None:
        figs = set(figures)
        ins = {k: check_path_type(v, k) for k, v in (inputs or {}).items() if v is not None}
        self._paths: dict[str, Path] = {}
        for label, value in outputs.items():
            if value is None:
                continue
            p = check_path_type(value, label)
            for in_label, q in ins.items():
                if _same_file(p, q):
                    raise OutputPathError(
                        f"{label} {p} is an input of this command ({in_label} {q}): write the output to "
                        "another file"
                    )
            for out_label, q in self._paths.items():
                if _same_file(p, q):
                    raise OutputPathError(
                        f"{label} {p} and {out_label} {q} are the same file: give two different files"
                    )
            self._paths[label] = check_output(p, label, figure=label in figs)
        self._staged: dict[str, Path] = {}
        self._created: list[Path] = []  # folders made for the temporary files, removed by discard

    def __contains__(self, label: str) -> bool:
        return label in self._paths

    def path(self, label: str) -> Path:
        """The target path of ``label``."""
        return self._paths[label]

    def _stage(self, label: str, fill: Callable[[Any], None]) -> None:
        if label in self._staged:
            raise ValueError(f"{label} is already staged")
        target = self._paths[label]
        try:
            self._created += _make_folders(_real(target).parent)
        except OSError as exc:
            raise _write_error(target, exc) from None
        self._staged[label] = _stage(target, fill)

    def stage_bytes(self, label: str, data: bytes) -> None:
        """Write ``data`` to the temporary file of output ``label`` (renamed by :meth:`commit`)."""
        self._stage(label, lambda fh: fh.write(data))

    def stage_text(self, label: str, text: str) -> None:
        """:meth:`stage_bytes` of UTF-8 ``text``."""
        self.stage_bytes(label, text.encode("utf-8"))

    def stage_figure(self, label: str, fig: Any) -> None:
        """Draw ``fig`` in the format of the target's suffix and stage it."""
        target = self._paths[label]
        try:
            data = _figure_bytes(fig, target)
        except OSError as exc:
            raise _write_error(target, exc) from None
        self.stage_bytes(label, data)

    def stage_with(self, label: str, writer: Callable[[Path], Any]) -> None:
        """Stage output ``label`` through a library writer that takes a path (e.g. ``model.save``).

        ``writer`` writes a temporary path beside the target (itself
        atomically, through this module); :meth:`commit` renames it.
        """
        if label in self._staged:
            raise ValueError(f"{label} is already staged")
        target = self._paths[label]
        real = _real(target)
        try:
            self._created += _make_folders(real.parent)
            fd, tmp = _temporary(real.parent, real.name)
            os.close(fd)
        except OSError as exc:
            raise _write_error(target, exc) from None
        try:
            writer(tmp)
            mode = _new_mode(real)
            if mode >= 0:
                os.chmod(tmp, mode)
        except OSError as exc:
            _remove(tmp)
            raise _write_error(target, exc) from None
        except BaseException:
            _remove(tmp)
            raise
        self._staged[label] = tmp

    def commit(self) -> list[Path]:
        """Rename every staged temporary file over its target; return the targets in staging order."""
        done = []
        try:
            for label, tmp in list(self._staged.items()):
                _commit(tmp, self._paths[label])
                del self._staged[label]
                done.append(self._paths[label])
        finally:
            if self._staged:
                self.discard()
            self._created.clear()
        return done

    def discard(self) -> None:
        """Remove every staged temporary file and the folders made for them (targets stay as they were)."""
        for tmp in self._staged.values():
            _remove(tmp)
        self._staged.clear()
        _remove_folders(sorted(set(self._created), key=lambda d: len(d.parts), reverse=True))
        self._created.clear()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            if self._staged:
                self.commit()
        else:
            self.discard()
