"""Unpacking an archive (an FMU, an SSP) is bounded and stays in its folder."""

from __future__ import annotations

import zipfile

import pytest

import cosim
from cosim.errors import CosimError
from cosim.files import UNPACK_RATIO, InputFileError, unzip_bounded
from cosim.fmu.build import resolve_fmu


def archive(path, members: dict):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(zipfile.ZipInfo(name) if name.startswith("/") else name, data)
    return path


@pytest.mark.parametrize("name", ["/etc/escaped", "../escaped", "a/../../escaped"])
def test_a_member_outside_the_folder_is_refused_and_nothing_is_left(tmp_path, name):
    zipped = archive(tmp_path / "x.zip", {"ok.txt": b"fine", name: b"x"})
    with pytest.raises(InputFileError, match="outside the folder"):
        unzip_bounded(zipped, tmp_path / "out")
    assert not (tmp_path / "out").exists() and not (tmp_path / "escaped").exists()


def test_a_zip_bomb_is_refused_by_its_ratio_as_it_unpacks(tmp_path):
    zipped = archive(tmp_path / "bomb.zip", {"zeros.bin": b"\0" * (32 << 20)})
    assert (32 << 20) / zipped.stat().st_size > UNPACK_RATIO
    with pytest.raises(InputFileError, match="zip bomb"):
        unzip_bounded(zipped, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_the_whole_is_bounded_and_a_normal_archive_unpacks(tmp_path):
    payload = bytes(range(256)) * 4096          # 1 MiB that compresses little
    zipped = archive(tmp_path / "x.zip", {"a.bin": payload, "sub/b.bin": payload})
    with pytest.raises(InputFileError, match="unpacks to more than"):
        unzip_bounded(zipped, tmp_path / "small", limit=len(payload) + 10)
    unzip_bounded(zipped, tmp_path / "out")
    assert (tmp_path / "out" / "sub" / "b.bin").read_bytes() == payload


def test_an_fmu_with_a_member_outside_is_the_blocks_error(msd_path, tmp_path):
    fmu = tmp_path / "evil.fmu"
    with zipfile.ZipFile(resolve_fmu(msd_path)) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        zout.writestr(zipfile.ZipInfo("/tmp/escaped-by-cosim-test"), b"x")
    diagram = tmp_path / "d.yaml"
    diagram.write_text(f"time: {{stop: 0.01, step: 0.001}}\nblocks:\n  p: {{fmu: {fmu}}}\n")
    with pytest.raises(CosimError) as err:
        cosim.load(diagram).run()
    assert "cannot unpack" in str(err.value) and "outside the folder" in str(err.value)
    assert "blocks.p.fmu" in str(err.value)
