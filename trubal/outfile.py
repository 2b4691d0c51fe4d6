"""Files a run writes as it goes (the history, TRUBAL.OUT, a VTK series' lock): locked against
a second run writing the same file, and written through to the operating system at once, so
that what was written survives a later failure (a full disk, a crash) of the run.

A failure to open or write one is an ``OutputError`` that names the file and the reason; the
session turns it into a message (exit status 2), never a traceback.
"""
from __future__ import annotations

import errno
import os
import stat
import time

from .language.syntax import shown_path

try:
    import fcntl
except ImportError:   # pragma: no cover - not on POSIX: no locks
    fcntl = None

SYNC_SECONDS = 2.0    # a file is fsync'ed at most this often (and when it is closed)
ROOM = ("check that the folder exists, can be written and has room (trubal run --output-dir "
        "puts the output elsewhere)")
BUSY = "another trubal run is writing it"


class OutputError(Exception):
    """An output file that could not be opened or written."""

    def __init__(self, path, reason, suggestion=ROOM):
        self.path = os.path.normpath(os.fspath(path))
        self.reason = reason
        self.message = f"cannot write {shown_path(self.path)}: {reason}"
        self.suggestion = suggestion
        super().__init__(self.message)

    @classmethod
    def from_os(cls, e: OSError, path):
        """From an OSError raised while writing ``path`` (or the file the error names)."""
        name = e.filename if isinstance(e.filename, str) else path
        return cls(name, e.strerror or str(e))


def busy_error(path):
    return OutputError(path, BUSY, "wait for that run to end, or run this one in another "
                                   "folder (trubal run --output-dir)")


def lock(fd, path):
    """Take the exclusive lock of an open file, or raise OutputError if another holds it
    (not of a device such as /dev/null, which any number of runs may write)."""
    if fcntl is None or not stat.S_ISREG(os.fstat(fd).st_mode):
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise busy_error(path) from None
    except OSError as e:
        if e.errno not in (errno.ENOLCK, errno.EINVAL, errno.ENOTSUP):  # (a file system
            raise OutputError.from_os(e, path) from None                 # without locks)


class OutputFile:
    """A text file written by one run only: ``append`` keeps what is there, else it starts
    empty (truncated only once the lock is held, so a refused run destroys nothing)."""

    def __init__(self, path, append=False):
        self.path = os.fspath(path)
        flags = os.O_WRONLY | os.O_CREAT | (os.O_APPEND if append else 0)
        try:
            fd = os.open(self.path, flags, 0o666)
        except OSError as e:
            raise OutputError.from_os(e, self.path) from None
        try:
            lock(fd, self.path)
            if not append:
                try:
                    os.ftruncate(fd, 0)
                except OSError as e:
                    if e.errno != errno.EINVAL:   # (a device such as /dev/null)
                        raise OutputError.from_os(e, self.path) from None
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        self._synced = time.monotonic()

    @property
    def closed(self):
        return self._fd is None

    def write(self, text: str):
        if self._fd is None:
            return
        data = text.encode("utf-8")
        try:
            while data:
                data = data[os.write(self._fd, data):]
        except OSError as e:
            raise OutputError.from_os(e, self.path) from None
        if time.monotonic() - self._synced > SYNC_SECONDS:
            self.sync()

    def sync(self):
        """Ask the OS to put what was written on the disk."""
        if self._fd is None:
            return
        self._synced = time.monotonic()
        try:
            os.fsync(self._fd)
        except OSError as e:
            if e.errno not in (errno.EINVAL, errno.EROFS, errno.ENOTSUP):  # (not syncable)
                raise OutputError.from_os(e, self.path) from None

    def flush(self):
        self.sync()

    def close(self):
        """Close; never raises (what could be written is written already)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.fsync(fd)
        except OSError:
            pass
        os.close(fd)   # (closing releases the lock)


class LockFile:
    """``path`` held locked while a run writes the files it stands for (a VTK series, whose
    collection files are replaced as a whole and so cannot carry the lock themselves);
    removed when released."""

    def __init__(self, path, stands_for):
        self.path = os.fspath(path)
        while True:
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o666)
            except OSError as e:   # (named by the file it stands for: that is the user's)
                raise OutputError(stands_for, e.strerror) from None
            try:
                lock(fd, stands_for)
                # another run may have removed the file between our open and our lock
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            except BaseException:
                os.close(fd)
                raise
            if same:
                self._fd = fd
                return
            os.close(fd)

    def release(self):
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(fd)
