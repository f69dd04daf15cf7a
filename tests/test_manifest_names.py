"""A folder written before the package was laid out in layers is still its writer's."""
import json

import pytest

from flexexo import _manifest
from flexexo.reproduction import reproduce


def _folder(tmp_path, writer):
    out = tmp_path / "repro"
    out.mkdir(parents=True)
    (out / "matrix.json").write_text("{}\n")
    _manifest.write(out, writer)
    return out


def test_the_former_name_of_the_reproductions_writer_is_accepted(tmp_path):
    current = reproduce._MANIFEST_WRITER
    assert current == "flexexo.reproduction.reproduce.run_all"
    for writer in (current, "flexexo.reproduce.run_all"):
        out = _folder(tmp_path / writer, writer)
        assert set(_manifest.check(out, current, "out_dir", "run_all")) == {"matrix.json"}


def test_another_writers_folder_is_still_refused(tmp_path):
    out = _folder(tmp_path, "flexexo.export.export_c")
    assert json.loads((out / _manifest.MANIFEST).read_text())["writer"] == "flexexo.export.export_c"
    with pytest.raises(ValueError, match="no manifest.json of run_all"):
        _manifest.check(out, reproduce._MANIFEST_WRITER, "out_dir", "run_all")
