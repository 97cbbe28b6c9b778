"""Files that come from other people: where a reference may point, how much a reader takes, how a writer writes.

Three rules, each one function every file kind goes through:

* :func:`confine` -- a file named *inside* a file (a tree's ``include:`` and ``replay: {file: ...}``, a ``.py``
  in ``imports:``, a recorded camera's ``frames.yaml`` entries) resolves, every symlink followed, inside the
  folders the referring file may use, or is refused before it is opened. Relative names are relative to the
  referring file's folder; ``..``, absolute paths and symlinks leading out are refused alike.
* :func:`read_bytes` -- a reader opens regular files only (a FIFO or a device is refused without blocking:
  the file is opened non-blocking and checked with ``fstat`` on the open descriptor) and takes at most its
  limit, refusing a larger file before parsing it.
* :func:`write_new` -- a writer creates its files with ``O_EXCL | O_NOFOLLOW`` beside a temporary name and
  renames it into place, so a planted symlink is never followed and a reader never sees half a file; an
  existing file is replaced only when the caller says so.

Every refusal is a :class:`FileRefused` with a one-line message naming the file.
"""

from __future__ import annotations

import os
import re
import stat
import struct
from collections.abc import Iterable, Sequence

from .errors import ArmbtError

#: the largest file of each kind a reader takes (far above any armbt writes, far below what hurts)
MAX_XML_BYTES = 8 * 1024 * 1024  #: a BT.CPP file: a Groot2 tree of a few hundred nodes is ~100 kB
MAX_PNG_BYTES = 64 * 1024 * 1024  #: one camera frame (a 4K 16-bit PNG is ~50 MB uncompressed)
MAX_PNG_PIXELS = 4096 * 2304  #: decoded size checked from the PNG header, before anything is decoded (a 4K frame)
MAX_PNG_SIDE = 8192
MAX_RRD_BYTES = 1024 * 1024 * 1024  #: a rerun recording read back in full (`armbt trace info`)


class FileRefused(ArmbtError):
    """A file armbt will not open, read or write: outside the allowed folders, not a regular file, too big."""


# ------------------------------------------------------------------------------------------ confinement


def inside(path: str, folder: str) -> bool:
    """Whether the real path ``path`` is ``folder`` or lies under it (both compared as real paths)."""
    folder = os.path.realpath(folder)
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def confine(name: str, base: str, roots: Sequence[str], *, search: Iterable[str] = ()) -> str | None:
    """The path ``name`` refers to when written in a file whose folder is ``base``, if it is allowed: its real
    path (every symlink followed) lies inside one of ``roots``. A relative name not present under ``base`` is
    looked up in the ``search`` folders (an include path). None when the reference leads outside every root:
    the caller refuses it, naming the rule, and opens nothing.

    A missing file inside a root is returned (its reader says "not found"); a missing file outside is None.
    """
    if not isinstance(name, str) or not name or "\x00" in name:
        return None
    near = os.path.normpath(os.path.join(base, name))
    if _allowed(near, roots) and os.path.lexists(near):
        return near
    if not os.path.isabs(name):
        for folder in search:
            candidate = os.path.normpath(os.path.join(folder, name))
            if _allowed(candidate, roots) and os.path.lexists(candidate):
                return candidate
    return near if _allowed(near, roots) else None


def _allowed(path: str, roots: Iterable[str]) -> bool:
    real = os.path.realpath(path)
    return any(inside(real, root) for root in roots)


def outside_message(what: str, name: str, where: str) -> str:
    """The one line a refused reference gets: what it was, what it named, which folders it may use."""
    return f"{what} '{name}' is outside {where}: only files under it may be used"


# ------------------------------------------------------------------------------------------ reading


def read_bytes(path: str | os.PathLike, limit: int, *, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them: a FIFO, a device, a directory or a
    larger file is refused (one line) without blocking and before anything is parsed."""
    name = os.fspath(path)
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise FileRefused(f"{name}: cannot read {what}: file not found") from None
    except OSError as error:
        raise FileRefused(f"{name}: cannot read {what}: {error.strerror or error}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise FileRefused(f"{name}: cannot read {what}: not a regular file")
        if info.st_size > limit:
            raise FileRefused(f"{name}: {too_big(info.st_size, limit, what)}")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as error:
        raise FileRefused(f"{name}: cannot read {what}: {error.strerror or error}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:  # the file grew after fstat
        raise FileRefused(f"{name}: {too_big(len(data), limit, what)}")
    return data


def read_stream(stream, limit: int, *, what: str = "input", name: str = "<stdin>") -> bytes:
    """At most ``limit`` bytes of an open binary stream (stdin); more is refused, not read to the end."""
    data = stream.read(limit + 1)
    if len(data) > limit:
        raise FileRefused(f"{name}: {too_big(None, limit, what)}")
    return data


def check_regular(path: str | os.PathLike, limit: int, *, what: str = "file") -> None:
    """Refuse (one line) a ``path`` that is not a regular file of at most ``limit`` bytes, without opening it:
    for readers in other libraries (rerun), which open the file themselves."""
    name = os.fspath(path)
    try:
        info = os.stat(name)
    except FileNotFoundError:
        raise FileRefused(f"{name}: cannot read {what}: file not found") from None
    except OSError as error:
        raise FileRefused(f"{name}: cannot read {what}: {error.strerror or error}") from None
    if not stat.S_ISREG(info.st_mode):
        raise FileRefused(f"{name}: cannot read {what}: not a regular file")
    if info.st_size > limit:
        raise FileRefused(f"{name}: {too_big(info.st_size, limit, what)}")


def too_big(size: int | None, limit: int, what: str) -> str:
    amount = f"is {size} bytes" if size is not None else "is larger than that"
    return f"{what} {amount}, more than the {limit} bytes armbt reads ({what} size limit)"


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes, name: str) -> tuple[int, int]:
    """(width, height) from a PNG's header, refused when it is not a PNG or would decode to more than
    :data:`MAX_PNG_PIXELS` -- read before a decoder allocates anything."""
    if len(data) < 24 or data[:8] != _PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise FileRefused(f"{name}: not a PNG image")
    width, height = struct.unpack(">II", data[16:24])
    if not (0 < width <= MAX_PNG_SIDE and 0 < height <= MAX_PNG_SIDE) or width * height > MAX_PNG_PIXELS:
        raise FileRefused(f"{name}: a PNG of {width}x{height} pixels, more than armbt decodes "
                          f"(at most {MAX_PNG_SIDE} a side and {MAX_PNG_PIXELS} pixels)")
    return width, height


# ------------------------------------------------------------------------------------------ writing


def safe_file_name(name: str, suffix: str = "") -> str:
    """A file name made from arbitrary text (a SubTree ID): letters, digits, ``_`` and ``-`` only, never
    empty, never a path -- ``../../tmp/x`` becomes ``tmp_x``."""
    stem = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_-")[:100] or "subtree"
    return stem + suffix


def write_new(folder: str, name: str, text: str, *, replace: bool = False) -> str:
    """Write ``text`` to the file ``name`` directly inside ``folder`` and return its path. ``name`` must be a
    plain file name; the file is written under a temporary name opened ``O_CREAT | O_EXCL | O_NOFOLLOW`` and
    renamed into place (a symlink planted at either name is never followed). An existing file (or symlink)
    there is refused unless ``replace``."""
    if not name or os.sep in name or (os.altsep and os.altsep in name) or name in (".", ".."):
        raise FileRefused(f"{name!r}: not a plain file name")
    target = os.path.join(folder, name)
    check_replaceable(target, replace)
    write_atomic(target, text.encode("utf-8"))
    return target


def check_replaceable(target: str, replace: bool) -> None:
    """Refuse to write ``target`` over what is there: anything at all unless ``replace``, and with it
    anything but a regular file (a symlink, a folder or a device is never replaced)."""
    if os.path.lexists(target):
        if not replace:
            raise FileRefused(f"{target}: exists (armbt overwrites a file only with --force)")
        if os.path.islink(target) or not os.path.isfile(target):
            raise FileRefused(f"{target}: exists and is not a regular file (armbt replaces only regular files)")


def write_atomic(path: str, data: bytes, mode: int = 0o644) -> None:
    """``data`` into ``path`` through a fresh temporary file beside it (``O_EXCL | O_NOFOLLOW``, then an atomic
    rename): a planted symlink is never followed, and a reader sees the old file or the new one, never half."""
    folder, base = os.path.split(path)
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        partial = os.path.join(folder, f".{base}.{os.getpid()}.{os.urandom(6).hex()}.tmp")
        try:
            fd = os.open(partial, flags, mode)
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover - 100 collisions of 48 random bits
        raise FileRefused(f"{path}: cannot create a temporary file beside it")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(partial, path)
    except BaseException:
        try:
            os.unlink(partial)
        except OSError:
            pass
        raise
