"""Safe extraction of zip archives (.ssp and .fmu files).

Both formats are zip files from untrusted sources. Extraction refuses entries that
would land outside the target folder (``../``, absolute paths, drive letters), links,
and archive bombs (too many entries, too many bytes, or an absurd compression ratio),
checking the bytes actually inflated rather than the sizes the archive claims.
"""

from __future__ import annotations

import atexit
import hashlib
import shutil
import stat
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from .errors import ArchiveError

__all__ = ["ArchiveLimits", "safe_extract", "sha256_of", "ExtractionCache"]


@dataclass(frozen=True)
class ArchiveLimits:
    """Bounds that an archive must respect to be extracted."""

    max_entries: int = 20_000
    max_total_bytes: int = 4 * 1024**3
    max_ratio: float = 200.0
    #: Ratio checks apply only to entries larger than this (small files compress well).
    ratio_floor_bytes: int = 1024**2


def _check_name(archive: Path, name: str) -> PurePosixPath:
    p = PurePosixPath(name.replace("\\", "/"))
    if name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":"):
        raise ArchiveError(
            f"Archive '{archive}' holds an entry with an absolute path, '{name}'. "
            "Refusing to extract it: rebuild the archive with paths relative to its root."
        )
    if ".." in p.parts:
        raise ArchiveError(
            f"Archive '{archive}' holds an entry that climbs out of the archive, '{name}'. "
            "Refusing to extract it (path traversal): rebuild the archive without '..'."
        )
    return p


def safe_extract(archive: Path, target: Path, limits: ArchiveLimits | None = None) -> Path:
    """Extract ``archive`` into folder ``target`` after checking every entry.

    Raises
    ------
    ArchiveError
        If the file is not a zip archive or any entry is unsafe.
    """
    limits = limits or ArchiveLimits()
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as e:
        try:
            head = Path(archive).read_bytes()[:64]
        except OSError:
            head = b""
        if head.startswith(b"version https://git-lfs"):
            raise ArchiveError(
                f"'{archive}' is a Git LFS pointer, not the file itself: fetch it (git lfs pull) "
                "in the repository it comes from."
            ) from e
        raise ArchiveError(
            f"'{archive}' is not a readable zip archive ({e}). An .ssp or .fmu file must be "
            "a zip archive: check that the file is complete and of the right kind."
        ) from e
    with zf:
        infos = zf.infolist()
        if len(infos) > limits.max_entries:
            raise ArchiveError(
                f"Archive '{archive}' has {len(infos)} entries, more than the limit of "
                f"{limits.max_entries}; refusing to extract it (possible archive bomb)."
            )
        total = 0
        for info in infos:
            rel = _check_name(archive, info.filename)
            mode = info.external_attr >> 16
            if stat.S_ISLNK(mode):
                raise ArchiveError(
                    f"Archive '{archive}' holds a symbolic link, '{info.filename}'; "
                    "links are not allowed in .ssp and .fmu archives."
                )
            dest = target.joinpath(*rel.parts) if rel.parts else target
            if info.is_dir():
                dest.mkdir(parents=True, exist_ok=True)
                continue
            dest.parent.mkdir(parents=True, exist_ok=True)
            written = 0
            with zf.open(info) as src, open(dest, "wb") as out:
                while chunk := src.read(1 << 20):
                    written += len(chunk)
                    total += len(chunk)
                    if total > limits.max_total_bytes:
                        raise ArchiveError(
                            f"Archive '{archive}' inflates to more than "
                            f"{limits.max_total_bytes} bytes; refusing it (archive bomb?)."
                        )
                    if written > limits.ratio_floor_bytes and written > limits.max_ratio * max(
                        info.compress_size, 1
                    ):
                        raise ArchiveError(
                            f"Entry '{info.filename}' of archive '{archive}' inflates more "
                            f"than {limits.max_ratio:g} times its compressed size; refusing "
                            "it (archive bomb?)."
                        )
                    out.write(chunk)
    return target


def sha256_of(path: Path) -> str:
    """Return the hex SHA-256 of a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


class ExtractionCache:
    """Extracts each archive once per process, into a temporary folder removed at exit.

    Keyed by content hash, so two components that use the same FMU file share one
    extraction, and a changed file on disk is extracted afresh.
    """

    def __init__(self) -> None:
        self._root: Path | None = None
        self._dirs: dict[str, Path] = {}

    def _base(self) -> Path:
        if self._root is None or not self._root.exists():
            self._root = Path(tempfile.mkdtemp(prefix="cosim_"))
            atexit.register(self.cleanup)
        return self._root

    def extract(self, archive: Path) -> tuple[Path, str]:
        """Return (folder, sha256) of the extracted ``archive``."""
        digest = sha256_of(archive)
        d = self._dirs.get(digest)
        if d is None or not d.exists():
            d = self._base() / digest[:16]
            if d.exists():
                shutil.rmtree(d)
            d.mkdir()
            try:
                safe_extract(archive, d)
            except BaseException:
                shutil.rmtree(d, ignore_errors=True)
                raise
            self._dirs[digest] = d
        return d, digest

    def cleanup(self) -> None:
        """Remove every extracted folder."""
        if self._root is not None:
            shutil.rmtree(self._root, ignore_errors=True)
        self._root = None
        self._dirs.clear()


#: The process-wide cache used by cosim.fmi and cosim.ssp.
CACHE = ExtractionCache()
