"""absgen.build.pipeline under faults: SIGKILL at every step, concurrent builds, full and read-only disks.

- A build killed (SIGKILL, in a child process) at any step leaves ``OUT/<name>`` a complete build
  (every file matches the SHA-256 its build.json records): the previous one, or, once swapped,
  the new one. Never no folder at all, also with the two-rename fallback (the next build puts the
  previous build back). The next build removes every leftover and reuses what is up to date.
- Two builds of one target at the same time both succeed and leave one complete build.
- A full disk, a read-only or unwritable ``--out`` and a compiler that ran out of space give a
  BuildError naming the cause and path, and leave nothing behind.

The disk tests mount small tmpfs and read-only bind mounts when allowed (root); they are skipped
elsewhere, and the same paths are also checked with injected OSErrors.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

import absgen.build.pipeline
from absgen.codegen import generate as codegen
from absgen.build import staging
from absgen.build.pipeline import BuildError, build
from absgen.model import load_model
from absgen.nlp.transcription import transcribe
from conftest import EXAMPLES

pytestmark = pytest.mark.compile

EXAMPLE = EXAMPLES / "pendulum2.yaml"
REPO = Path(__file__).resolve().parent.parent

KILL_AT = r"""
import os, signal, sys
import absgen.build.staging as st

point, mode = sys.argv[3], sys.argv[4]

def checkpoint(p):
    if p == point:
        os.kill(os.getpid(), signal.SIGKILL)

st.checkpoint = checkpoint
if mode == "fallback":
    st.exchange = lambda a, b: False
from absgen.build.pipeline import build
build(sys.argv[1], out=sys.argv[2], force=True, nodes=int(sys.argv[5]))
"""


def child(*args: str, script: str = KILL_AT) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-c", script, *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def is_complete(folder: Path) -> bool:
    """True when ``folder`` has a build.json and every file it lists has the recorded SHA-256."""
    record = json.loads((folder / "build.json").read_text())
    return bool(record["files"]) and all(
        hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest
        for name, digest in record["files"].items())


def nodes_of(folder: Path) -> int:
    return json.loads((folder / "layout.json").read_text())["N"]


def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def previous(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished build of the example (its default nodes) to start each test from."""
    return build(EXAMPLE, out=tmp_path_factory.mktemp("previous")).path


@pytest.fixture
def out(previous: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "out"
    shutil.copytree(previous, folder / "pendulum2")
    return folder


# ------------------------------------------------------------------------------------- SIGKILL

KILLS = [("staged", "exchange"), ("compiled", "exchange"), ("recorded", "exchange"),
         ("swapped", "exchange"), ("moved_old", "fallback"), ("swapped", "fallback")]


@pytest.mark.slow
@pytest.mark.parametrize(("point", "mode"), KILLS, ids=[f"{p}-{m}" for p, m in KILLS])
def test_killed_build_leaves_a_complete_folder_and_the_next_build_cleans_up(out, previous, point, mode):
    before = tree(out / "pendulum2")
    old_nodes = nodes_of(out / "pendulum2")
    proc = child(str(EXAMPLE), str(out), point, mode, "12")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGKILL, err
    litter = sorted(set(os.listdir(out)) - {"pendulum2"})
    assert litter  # the kill left its staging, .old or lock file behind

    target = out / "pendulum2"
    if point == "moved_old":  # between the fallback's two renames: only that case has no folder
        assert not target.exists()
        expected_nodes = old_nodes
    else:
        assert is_complete(target)
        swapped = point == "swapped"
        expected_nodes = 12 if swapped else old_nodes
        assert nodes_of(target) == expected_nodes
        if not swapped:
            assert tree(target) == before  # the previous build, byte for byte

    again = build(EXAMPLE, out=out, nodes=expected_nodes)
    assert again.reused  # the complete folder (restored, for moved_old) is recognised as such
    assert sorted(os.listdir(out)) == ["pendulum2"]  # no staging, .old or lock file is left
    assert is_complete(target) and nodes_of(target) == expected_nodes
    if expected_nodes == old_nodes:
        assert tree(target) == before


@pytest.mark.slow
def test_concurrent_builds_of_one_target_both_succeed_and_leave_one_complete_build(out):
    script = "import sys\nfrom absgen.build.pipeline import build\nbuild(sys.argv[1], out=sys.argv[2], nodes=int(sys.argv[3]))\n"
    procs = [child(str(EXAMPLE), str(out), n, script=script) for n in ("10", "12", "10")]
    for proc in procs:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    target = out / "pendulum2"
    assert is_complete(target) and nodes_of(target) in (10, 12)
    assert sorted(os.listdir(out)) == ["pendulum2"]


def test_build_lock_is_exclusive_and_leaves_no_file(tmp_path):
    target = tmp_path / "model"
    path = staging.lock_path(target)
    with staging.target_lock(target):
        fd = os.open(path, os.O_RDWR)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("way", ["libc", "syscall"])
def test_exchange_swaps_two_folders_atomically(tmp_path, way):
    func = staging.libc_renameat2() if way == "libc" else staging.syscall_renameat2()
    if func is None:
        pytest.skip(f"no renameat2 through {way} here (the two-rename fallback is tested above)")
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "from_a").write_text("a")
    (b / "from_b").write_text("b")
    assert staging.exchange(a, b, func)
    assert os.listdir(a) == ["from_b"] and os.listdir(b) == ["from_a"]
    with pytest.raises(FileNotFoundError):
        staging.exchange(a, tmp_path / "missing", func)


def test_legacy_leftovers_are_removed_once_old(out):
    stale = out / ".pendulum2.abcd1234.building"
    fresh = out / ".pendulum2.efgh5678.old"
    for folder in (stale, fresh):
        folder.mkdir()
        (folder / "half.o").write_bytes(b"\0")
    hours_ago = time.time() - 2 * staging.LEGACY_AGE_S
    os.utime(stale, (hours_ago, hours_ago))
    assert build(EXAMPLE, out=out).reused
    assert sorted(os.listdir(out)) == [fresh.name, "pendulum2"]  # a fresh one may be a live build


def test_staging_names_are_short_whatever_the_name(tmp_path):
    target = tmp_path / ("x" * 200)
    stage = staging.new_staging_folder(target)
    assert len(stage.name) < 50 and len(staging.lock_path(target).name) < 40


# ------------------------------------------------------------------------------------- disks


@contextlib.contextmanager
def mounted(*args: str, at: Path) -> Iterator[Path]:
    at.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(["mount", *args, str(at)], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount here: {proc.stderr.strip()}")
    try:
        yield at
    finally:
        subprocess.run(["umount", str(at)], check=True)


def _sources_size() -> int:
    return sum(len(b) for b in codegen.generated_files(transcribe(load_model(EXAMPLE))).values())


@pytest.mark.skipif(shutil.which("mount") is None, reason="needs mount")
def test_full_disk_names_the_cause_and_leaves_nothing(tmp_path):
    with mounted("-t", "tmpfs", "-o", "size=64k", "tmpfs", at=tmp_path / "small") as small:
        with pytest.raises(BuildError, match=r"no space left on .*small.*free space or choose another folder with --out"):
            build(EXAMPLE, out=small)
        assert os.listdir(small) == []


@pytest.mark.skipif(shutil.which("mount") is None, reason="needs mount")
def test_compiler_out_of_space_is_not_blamed_on_gcc(tmp_path, capsys):
    """Room for the sources but not for the object files: the compiler fails with "No space left
    on device", and the error says so instead of suggesting gcc is missing."""
    size = _sources_size() + 256 * 1024
    with mounted("-t", "tmpfs", "-o", f"size={size}", "tmpfs", at=tmp_path / "small") as small:
        with pytest.raises(BuildError) as info:
            build(EXAMPLE, out=small)
        assert "no space left on" in str(info.value) and "gcc" not in str(info.value)
        assert os.listdir(small) == []


@pytest.mark.skipif(shutil.which("mount") is None, reason="needs mount")
def test_read_only_out_names_the_cause_and_keeps_the_build(out, tmp_path):
    before = tree(out / "pendulum2")
    with mounted("--bind", "-o", "ro", str(out), at=tmp_path / "ro") as ro:
        if not _is_read_only(ro):
            pytest.skip("the bind mount is not read-only here")
        with pytest.raises(BuildError, match=r"cannot write .*read-only file system") as info:
            build(EXAMPLE, out=ro, force=True)
        assert f"cannot write {ro}: " in str(info.value)  # the folder, not a hidden lock file
        with pytest.raises(BuildError, match=r"cannot write .*read-only file system"):
            build(EXAMPLE, out=ro / "new_sub")
        assert build(EXAMPLE, out=ro).reused  # an up-to-date build there needs no write
        with pytest.raises(BuildError, match=r"cannot write .*read-only file system"):
            build(EXAMPLE, out=ro, nodes=9)  # a changed one does
    assert tree(out / "pendulum2") == before and sorted(os.listdir(out)) == ["pendulum2"]


def _is_read_only(path: Path) -> bool:
    return bool(os.statvfs(path).f_flag & os.ST_RDONLY)


def test_a_file_where_the_out_folder_should_be(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    with pytest.raises(BuildError, match="a file is in the way"):
        build(EXAMPLE, out=blocker)
    with pytest.raises(BuildError, match="a file is in the way"):
        build(EXAMPLE, out=blocker / "sub")
    assert blocker.read_text() == "x" and os.listdir(tmp_path) == ["not_a_folder"]


@pytest.mark.parametrize(("code", "text"), [(errno.ENOSPC, "no space left on"),
                                            (errno.EDQUOT, "no space left on"),
                                            (errno.EACCES, "permission denied"),
                                            (errno.EROFS, "read-only file system")])
def test_write_errors_become_build_errors_and_leave_nothing(out, monkeypatch, code, text):
    """The same translation without mounts: writing a staged file fails with ``code``."""
    before = tree(out / "pendulum2")
    original = Path.write_bytes

    def failing(self: Path, data: bytes) -> int:
        if self.parent.name.endswith(".building"):
            raise OSError(code, os.strerror(code), str(self))
        return original(self, data)

    monkeypatch.setattr(Path, "write_bytes", failing)
    with pytest.raises(BuildError, match=text):
        build(EXAMPLE, out=out, force=True)
    assert tree(out / "pendulum2") == before and sorted(os.listdir(out)) == ["pendulum2"]


def test_compile_output_with_no_space_left_is_reported_as_a_full_disk(out, monkeypatch):
    def no_space(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        return subprocess.CompletedProcess(args, 1, "", "gcc -c pendulum2_kernels.c\n/usr/bin/ld: final link "
                                           "failed: No space left on device\nerror: command 'gcc' failed\n")

    monkeypatch.setattr(absgen.build.pipeline.subprocess, "run", no_space)
    with pytest.raises(BuildError) as info:
        build(EXAMPLE, out=out, force=True)
    assert f"no space left on {out} " in str(info.value) and "Check that gcc" not in str(info.value)
    assert "choose another folder with --out" in str(info.value)
    assert sorted(os.listdir(out)) == ["pendulum2"]


def test_compiler_temporary_files_out_of_space_points_at_tmpdir(out, monkeypatch):
    def no_space(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        return subprocess.CompletedProcess(args, 1, "", "pendulum2_kernels.c: fatal error: error writing to "
                                           "/tmp/ccQ1x2.s: No space left on device\ncompilation terminated.\n")

    monkeypatch.setattr(absgen.build.pipeline.subprocess, "run", no_space)
    with pytest.raises(BuildError, match=r"no space left on /tmp/ccQ1x2.s .*set TMPDIR to a folder with room"):
        build(EXAMPLE, out=out, force=True)


def test_build_name_is_checked_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(absgen.build.pipeline, "transcribe", lambda *a, **k: pytest.fail("derived anyway"))
    for bad in ("x" * 300, "bad name", "a__b", "int", "../escape"):
        with pytest.raises(ValueError, match="^name: expected"):
            build(EXAMPLE, out=tmp_path / "out", name=bad)
    assert not (tmp_path / "out").exists()


def test_build_refuses_a_model_too_large_for_this_machine_before_deriving(tmp_path, monkeypatch):
    from absgen.model import ModelError, chain_model

    monkeypatch.setattr(absgen.build.pipeline, "transcribe", lambda *a, **k: pytest.fail("derived anyway"))
    with pytest.raises(ModelError, match="too large to build here"):
        build(chain_model(40), out=tmp_path / "out")
    with pytest.raises(ModelError, match=r"--nodes: expected an integer from 2 to \d+ nodes, got 1000000"):
        build(EXAMPLE, out=tmp_path / "out", nodes=1_000_000)
    assert not (tmp_path / "out").exists()
