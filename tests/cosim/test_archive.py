import os
import stat
import zipfile

import pytest

from cosim.archive import ArchiveLimits, safe_extract
from cosim.errors import ArchiveError


def _zip(path, entries):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries:
            zf.writestr(name, data)
    return path


def test_extracts_normal_archive(tmp_path):
    z = _zip(tmp_path / "a.zip", [("SystemStructure.ssd", "x"), ("resources/a.fmu", "y")])
    out = safe_extract(z, tmp_path / "out")
    assert (out / "resources" / "a.fmu").read_text() == "y"


@pytest.mark.parametrize("name", ["../evil.txt", "resources/../../evil.txt", "/etc/evil", "C:/evil"])
def test_rejects_path_traversal_and_absolute_paths(tmp_path, name):
    z = _zip(tmp_path / "a.zip", [(name, "x")])
    with pytest.raises(ArchiveError):
        safe_extract(z, tmp_path / "out")
    assert not (tmp_path / "evil.txt").exists()


def test_rejects_symlink_entries(tmp_path):
    z = tmp_path / "a.zip"
    with zipfile.ZipFile(z, "w") as zf:
        info = zipfile.ZipInfo("link")
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, "/etc/passwd")
    with pytest.raises(ArchiveError, match="link"):
        safe_extract(z, tmp_path / "out")


def test_rejects_compression_bomb(tmp_path):
    z = _zip(tmp_path / "a.zip", [("big", b"\0" * (8 * 1024 * 1024))])
    with pytest.raises(ArchiveError, match="bomb"):
        safe_extract(z, tmp_path / "out", ArchiveLimits(max_ratio=50))


def test_rejects_too_many_bytes(tmp_path):
    z = _zip(tmp_path / "a.zip", [("a", os.urandom(4096)), ("b", os.urandom(4096))])
    with pytest.raises(ArchiveError, match="inflates"):
        safe_extract(z, tmp_path / "out", ArchiveLimits(max_total_bytes=5000))


def test_not_a_zip(tmp_path):
    p = tmp_path / "x.ssp"
    p.write_text("hello")
    with pytest.raises(ArchiveError, match="not a readable zip"):
        safe_extract(p, tmp_path / "out")
