"""mhrtrajopt.io: up-front input/output path checks, the output-folder manifest, whole-folder replacement.

The tests run as root, where a chmod-read-only folder is still writable: an unwritable location is a
path in /sys (EACCES) or /proc (ENOENT), writable by nobody.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mhrtrajopt.errors import InvalidInput, OutputPathError
from mhrtrajopt.io import (
    OutputFolder,
    check_input_file,
    check_output_dir,
    check_output_file,
    read_toml,
    replace_folder,
)


def test_input_file_checks(tmp_path) -> None:
    good = tmp_path / "r.toml"
    good.write_text("a = 1\n")
    assert check_input_file(good, "robot") == good and read_toml(good, "robot") == {"a": 1}
    with pytest.raises(InvalidInput, match=r"robot file .*missing.toml' does not exist$"):
        check_input_file(tmp_path / "missing.toml", "robot")
    with pytest.raises(InvalidInput, match=r"is a folder; give a file"):
        check_input_file(tmp_path, "problem")
    with pytest.raises(InvalidInput, match=r"does not exist: .*r.toml' is a file, not a folder"):
        check_input_file(good / "x.toml", "spec")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # reading it would block forever
    with pytest.raises(InvalidInput, match=r"is not a regular file"):
        read_toml(fifo, "problem")
    (tmp_path / "bad.toml").write_text("a = \n")
    with pytest.raises(InvalidInput, match=r"is not valid TOML"):
        read_toml(tmp_path / "bad.toml", "robot")


@pytest.mark.parametrize("where, message", [
    ("file", "is a file, not a folder"),
    ("under_file", "lies under .*, which is a file"),
    ("deep_under_file", "lies under .*, which is a file"),
    ("sys", "cannot write in '/sys'"),
    ("proc", "cannot write in '/proc'"),
])
def test_output_dir_checks_refuse_and_create_nothing(tmp_path, where, message) -> None:
    f = tmp_path / "f"
    f.write_text("")
    path = {"file": f, "under_file": f / "out", "deep_under_file": f / "a" / "b",
            "sys": Path("/sys/mhrtrajopt-test"), "proc": Path("/proc/mhrtrajopt-test/out")}[where]
    with pytest.raises(OutputPathError, match=f"--out '{path}'.*{message}" if where not in ("sys", "proc")
                       else message):
        check_output_dir(path, "--out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_output_dir_and_file_accept_new_paths_without_creating_them(tmp_path) -> None:
    assert check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert check_output_file(tmp_path / "a" / "x.json", "--json") == tmp_path / "a" / "x.json"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OutputPathError, match="is a folder; give a file name"):
        check_output_file(tmp_path, "--json")


def test_output_folder_removes_the_previous_runs_files_and_fixed_outputs(tmp_path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "REPORT.md").write_text("old success, written before manifests\n")
    (out / "notes.txt").write_text("the user's\n")
    first = OutputFolder(out, outputs=("REPORT.md",)).claim()
    assert not (out / "REPORT.md").exists() and (out / "notes.txt").is_file()
    (out / "a.csv").write_text("1\n")
    first.record(out / "a.csv")
    second = OutputFolder(out, outputs=("REPORT.md",))
    assert second.previous() == [out / "a.csv"]
    second.claim()
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    with pytest.raises(ValueError, match="plain file names"):
        OutputFolder(out, outputs=("sub/REPORT.md",))


def test_replace_folder_swaps_a_folder_whole(tmp_path) -> None:
    target = tmp_path / "section"
    target.mkdir()
    (target / "old.txt").write_text("old\n")
    new = tmp_path / ".stage"
    new.mkdir()
    (new / "new.txt").write_text("new\n")
    assert replace_folder(new, target) == target
    assert sorted(p.name for p in target.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["section"]  # no old copy left
    fresh = tmp_path / ".stage2"
    fresh.mkdir()
    replace_folder(fresh, tmp_path / "a" / "b")  # parents are created
    assert (tmp_path / "a" / "b").is_dir()
