"""Outputs that appear whole or not at all: write beside the target, then put it in place with one rename.

    new file or directory ──atomic_output: a temporary one beside the target──rename / exchange──▶ target

Every output of the project (a GIF, a frame of a PNG sequence, a golden set,
a report, a glTF file, an unpacked member) is written through
:func:`atomic_output`: it names a new hidden file (``.<name>.<random><suffix>.part``)
or directory (``.<name>.<random>.part``) next to the target, on the same file
system; on success the data is flushed to the disk (``fsync``) and the new
file is renamed over the target, so a reader sees either the earlier output
or the whole new one, never a mix; on any failure, interrupt
(``KeyboardInterrupt``, ``SystemExit``) or a second error while cleaning up,
the temporary file or directory is removed and the target is left exactly as
it was.

A directory cannot be renamed over one that holds files. Linux's
``renameat2(RENAME_EXCHANGE)`` swaps the two names atomically, so at every
moment the target is either the whole old set or the whole new one; the old
contents are removed after the swap. Where the file system or kernel lacks the
exchange, the old directory is moved aside and the new one renamed in: two
renames, with the target missing only between them (an interrupt between them
puts the old one back). A target that does not exist yet is one plain rename
either way.

A batch puts several outputs in place as one commit. Its jobs run inside
:func:`staging`: there a commit finishes the output beside its target (closed,
flushed) and hands it to a :class:`Staged` instead of renaming it; once every
job is done, :meth:`Staged.commit` renames them all inside one
:func:`preview.interrupt.committing` block, and a batch stopped before then
drops them all (:meth:`Staged.abort`), so no output of it is replaced.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import tempfile

from preview import interrupt
from preview.errors import OutputError
from preview.files.oserror import TEMP_SUFFIX, output_error, remove_quietly

#: From <linux/fs.h>: swap the two names.
RENAME_EXCHANGE = 2
AT_FDCWD = -100


def exchange(a: str, b: str) -> bool:
    """Swap the names ``a`` and ``b`` atomically (both must exist); False where this system cannot."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False   # the file system or kernel does not offer the exchange
    raise OSError(code, os.strerror(code), b)


class _Temporaries:
    """How this process names its temporary files and directories (see :func:`tag_temporaries`)."""

    #: Put into the name of every one (empty: no tag).
    tag = ""
    #: Where :meth:`AtomicOutput.commit` hands its output inside :func:`staging` (None: into place).
    stage: Staged | None = None


_TEMPORARIES = _Temporaries()


def tag_temporaries(tag: str) -> None:
    """Name every temporary output this process makes from now on with ``tag`` as well
    (``.<name>.<tag>-<random>….part``): the encoding process, and each job of a batch
    (:func:`tagged`), makes its temporaries under a tag its parent chose, so that the parent can
    remove what they left should they die (:func:`remove_tagged`). An empty ``tag``: none."""
    _TEMPORARIES.tag = f"{tag}-" if tag else ""


@contextlib.contextmanager
def tagged(tag: str):
    """``with tagged(tag):`` :func:`tag_temporaries` inside the block, the tag before it back after."""
    before = _TEMPORARIES.tag
    tag_temporaries(tag)
    try:
        yield
    finally:
        _TEMPORARIES.tag = before


def remove_tagged(directory: str, tag: str, keep: set[str] = frozenset()) -> None:
    """Remove the temporary files and directories in ``directory`` that a process tagged ``tag``
    made (:func:`tag_temporaries`) and did not commit or remove itself, but those in ``keep``
    (paths: outputs staged for another process to commit). Never raises."""
    try:
        with os.scandir(directory) as entries:
            found = [e for e in entries if e.name.startswith(".") and f".{tag}-" in e.name
                     and e.name.endswith(TEMP_SUFFIX) and e.path not in keep]
    except OSError:
        return
    for entry in found:
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path, ignore_errors=True)
        else:
            remove_quietly(entry.path)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


#: errnos of a file system that does not flush on request (some FUSE and network ones): nothing to do.
_NO_FSYNC = {errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EBADF}


def _fsync(path: str, directory: bool = False) -> None:
    """Flush ``path``'s data (a file's, or a directory's entries) to the disk, where the file system can."""
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in _NO_FSYNC:
            raise
    finally:
        os.close(fd)


def fsync_directory(path: str) -> None:
    """Flush directory ``path``'s entries (the names renamed into it) to the disk, where the file system can."""
    _fsync(path, directory=True)


class AtomicOutput:
    """One output being written: :attr:`path`, the temporary file or directory beside ``target``,
    then :meth:`commit` (into place) or :meth:`abort` (gone). See :func:`atomic_output`.

    ``directory``: a directory rather than a file. ``suffix``: added to a file's
    temporary name before ``.part`` (``.gif``: tools that look at the extension
    see the right one). ``fsync``: flush the data to the disk before the rename
    (off for the frames of a PNG sequence, where one ``fsync`` a frame would
    cost more than encoding it; the directory is flushed once instead).

    A writer that keeps a file object open on :attr:`path` hands it to
    :meth:`own`: :meth:`commit` closes it (a failure there is the output's
    failure), :meth:`abort` closes it quietly (on a full disk the flush fails
    again, and the file must still go).
    """

    def __init__(self, target: str, *, directory: bool = False, suffix: str = "", fsync: bool = True):
        interrupt.resume()           # new work: a signal that came after the last commit stops it now
        self.target = target
        self.directory = directory
        self.fsync = fsync
        self._file = None
        # A directory reached through a symlink is replaced where it lives; the link stays a link.
        self._place = os.path.realpath(target) if directory else os.path.abspath(target)
        parent, name = os.path.split(self._place)
        prefix = f".{name}.{_TEMPORARIES.tag}"
        if directory:
            os.makedirs(parent, exist_ok=True)
            self.path = tempfile.mkdtemp(prefix=prefix, suffix=TEMP_SUFFIX, dir=parent)
            os.chmod(self.path, 0o777 & ~_umask())   # mkdtemp makes it 0700; a plain mkdir would not
        else:
            fd, self.path = tempfile.mkstemp(prefix=prefix, suffix=suffix + TEMP_SUFFIX, dir=parent)
            try:
                os.fchmod(fd, 0o666 & ~_umask())     # mkstemp makes it 0600; a plain open() would not
            finally:
                os.close(fd)
        self.done = False

    def own(self, file):
        """Take ``file`` (open on :attr:`path`) to close on :meth:`commit` or :meth:`abort`; returns it."""
        self._file = file
        return file

    def commit(self) -> None:
        """Put the new output in place of the target; on any failure on the way, :meth:`abort` and re-raise.

        Inside :func:`staging`, the output is finished (closed, flushed to the disk) and
        handed to the :class:`Staged` outputs instead: it goes in place with them."""
        if self.done:
            return
        with interrupt.committing(self.target):     # a signal now waits until the output is whole
            try:
                file, self._file = self._file, None
                if file is not None:
                    file.close()
                if self.fsync:
                    self._flush()
                if _TEMPORARIES.stage is not None:
                    _TEMPORARIES.stage.outputs.append(self)
                    return
                self.put_in_place()
            except BaseException:
                self.abort()
                raise

    def _flush(self) -> None:
        """The new output's data to the disk (a directory's files and entries too)."""
        if not self.directory:
            _fsync(self.path)
            return
        for root, _, names in os.walk(self.path):
            for name in names:
                if not os.path.islink(os.path.join(root, name)):
                    _fsync(os.path.join(root, name))
            _fsync(root, directory=True)

    def put_in_place(self) -> None:
        """The rename (or exchange) of a finished output over its target, and what it replaced removed;
        nothing once committed or aborted. Raises what the rename raised, the output left as it was."""
        if self.done:
            return
        if self.directory:
            self._commit_directory()
        else:
            os.replace(self.path, self._place)
        self.done = True
        if self.fsync:
            _fsync(os.path.dirname(self._place), directory=True)

    def _commit_directory(self) -> None:
        target = self._place
        parent, name = os.path.split(target)
        if not os.path.isdir(target):
            os.rename(self.path, target)
            return
        if not exchange(self.path, target):
            aside = tempfile.mkdtemp(prefix=f".{name}.", suffix=".old", dir=parent)
            os.rename(target, os.path.join(aside, name))
            try:
                os.rename(self.path, target)
            except BaseException:
                os.rename(os.path.join(aside, name), target)
                os.rmdir(aside)
                raise
            self.path = aside
        self.done = True
        shutil.rmtree(self.path, ignore_errors=True)    # now the old set

    def abort(self) -> None:
        """Remove the temporary file or directory (never raises: the error being handled is the one to
        report); the target stays as it was. Nothing happens once committed."""
        file, self._file = self._file, None
        try:
            if file is not None:
                file.close()
        except Exception:  # noqa: BLE001  (a full disk fails the flush again; the file must still go)
            pass
        finally:
            if not self.done:
                self.done = True
                if self.directory:
                    shutil.rmtree(self.path, ignore_errors=True)
                else:
                    remove_quietly(self.path)

    def __enter__(self) -> str:
        return self.path

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()


class Staged:
    """Outputs finished beside their targets (written and flushed, as :meth:`AtomicOutput.commit`
    leaves them inside :func:`staging`) but not yet in place, and files to remove as they go in: a
    batch's, which go in place all at once when its last job is done (:meth:`commit`) or are dropped
    (:meth:`abort`). It pickles: a worker process hands its job's to the parent."""

    def __init__(self):
        self.outputs: list[AtomicOutput] = []
        self.removals: list[str] = []     # files the outputs replace (a longer run's frames)

    def __bool__(self) -> bool:
        return bool(self.outputs or self.removals)

    def take(self, other: Staged | None) -> None:
        """Take ``other``'s outputs as well (a job's, handed back); ``other`` is left empty."""
        if other is not None:
            self.outputs += other.outputs
            self.removals += other.removals
            other.outputs, other.removals = [], []

    def commit(self, target: str) -> None:
        """Put every output in place, then remove the files they replace, inside one
        :func:`preview.interrupt.committing` block for ``target`` (what the batch writes, for the
        line saying a signal came after it). On a failure the outputs not yet in place go, and it
        is raised."""
        with interrupt.committing(target):
            try:
                for output in self.outputs:
                    output.put_in_place()
                for path in self.removals:
                    try:
                        os.unlink(path)
                    except FileNotFoundError:
                        pass
                for directory in {os.path.dirname(o._place) for o in self.outputs}:
                    fsync_directory(directory)
            except BaseException:
                self.abort()
                raise
            self.outputs, self.removals = [], []

    def abort(self) -> None:
        """Remove every output not yet in place; their targets stay as they were. Never raises."""
        for output in self.outputs:
            output.abort()
        self.outputs, self.removals = [], []

    def paths(self) -> set[str]:
        """The temporary files and directories of the outputs not yet in place."""
        return {o.path for o in self.outputs if not o.done}


@contextlib.contextmanager
def staging(into: Staged | None):
    """``with staging(staged):`` every output committed inside the block is finished beside its
    target and added to ``staged`` instead of being put in place (:meth:`Staged.commit` does that
    later, for all of them at once), and files a commit would remove (:func:`remove_on_commit`)
    are added to its removals. ``None``: outputs are committed as usual."""
    before, _TEMPORARIES.stage = _TEMPORARIES.stage, into
    try:
        yield into
    finally:
        _TEMPORARIES.stage = before


def current_staging() -> Staged | None:
    """The :class:`Staged` outputs of the :func:`staging` block this process is in (None: outside one)."""
    return _TEMPORARIES.stage


def remove_on_commit(path: str) -> None:
    """Remove ``path``, a file the output being committed replaces (a longer run's frame); inside
    :func:`staging`, once the staged outputs are in place."""
    if _TEMPORARIES.stage is not None:
        _TEMPORARIES.stage.removals.append(path)
    else:
        os.unlink(path)


def carry_over(directory: str, staging: str, leave_out) -> None:
    """Hard-link (or copy) into ``staging`` every entry of ``directory`` but those ``leave_out(entry)``
    (an :class:`os.DirEntry`) picks and temporary ones (``*.part``): what a directory about to be
    replaced holds besides the output's own files (a README beside a golden set's frames).
    Subdirectories are copied whole; nothing happens when ``directory`` does not exist."""
    if not os.path.isdir(directory):
        return
    with os.scandir(directory) as entries:
        for entry in entries:
            copy = os.path.join(staging, entry.name)
            if entry.name.endswith(TEMP_SUFFIX) or leave_out(entry):
                continue
            if entry.is_dir(follow_symlinks=False):
                shutil.copytree(entry.path, copy, symlinks=True)
                continue
            try:
                os.link(entry.path, copy, follow_symlinks=False)
            except OSError:
                shutil.copy2(entry.path, copy, follow_symlinks=False)


def atomic_output(target: str, *, directory: bool = False, suffix: str = "", fsync: bool = True) -> AtomicOutput:
    """Write ``target`` all at once: ``with atomic_output(target) as path:`` write to ``path``.

    Leaving the block normally puts ``path`` in place of ``target`` (a file by
    ``os.replace``, a directory by exchanging the two); leaving it by any
    exception, ``KeyboardInterrupt`` and ``SystemExit`` included, removes
    ``path`` and leaves ``target`` as it was. Writers whose output spans many
    calls keep the returned :class:`AtomicOutput` and call ``commit()`` or
    ``abort()`` themselves.
    """
    return AtomicOutput(target, directory=directory, suffix=suffix, fsync=fsync)


def make_output_directory(directory: str) -> None:
    """Create output directory ``directory`` (an existing one is fine) inside a parent that exists;
    an OutputError naming it when the parent is missing or the directory cannot be made."""
    parent = os.path.dirname(os.path.abspath(directory.rstrip(os.sep)))
    if not os.path.isdir(parent):
        raise OutputError(f"the directory {parent} does not exist", file=directory)
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the directory: {exc.strerror or exc}", file=directory) from None



def write_bytes_atomically(target: str, data: bytes) -> None:
    """Write ``data`` to ``target`` all at once (:func:`preview.files.atomic.atomic_output`): a temporary file
    beside it, flushed and renamed into place. On any failure the temporary file is removed, ``target``
    is left as it was and an OSError becomes an OutputError naming ``target``.
    """
    try:
        with atomic_output(target, suffix=os.path.splitext(target)[1]) as tmp:
            with open(tmp, "wb") as fh:
                fh.write(data)
    except OSError as exc:
        raise output_error(exc, target) from None

