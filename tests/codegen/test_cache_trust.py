"""Only a library this cache built is loaded: the folder is private, one that others may write
is not loaded from, each library is checked against the digest recorded when it was built and
built again when it does not match, and the compiler's identity is part of its name."""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from blocks.codegen import build
from blocks.codegen.build import BuildError, build_library, cache_dir, compiler, host_library, load_library

ROOT = Path(__file__).resolve().parents[2]
SOURCE = {"x.c": "double twice(double v) { return 2.0 * v; }\n"}
IMPOSTOR = {"x.c": "double twice(double v) { (void)v; return 99.0; }\n"}

pytestmark = pytest.mark.skipif(shutil.which(compiler()[0]) is None, reason="no C compiler")


@pytest.fixture(autouse=True)
def fresh_notices(monkeypatch):
    monkeypatch.setattr(build, "_noticed", set())


def _twice(path) -> float:
    fn = load_library(path).twice
    fn.argtypes, fn.restype = [ctypes.c_double], ctypes.c_double
    return fn(1.5)


def _impostor_bytes(monkeypatch, tmp_path) -> bytes:
    """A library of the same name and symbols as SOURCE's, that answers 99."""
    with monkeypatch.context() as patch:
        patch.setenv("BLOCKS_CACHE", str(tmp_path / "elsewhere"))
        return build_library("twice", IMPOSTOR, ["x.c"]).read_bytes()


def _plant(path: Path, data: bytes, digest: bool) -> None:
    """Put ``data`` at ``path``, as anyone who can write the folder could, with a matching
    digest record if ``digest``."""
    path.write_bytes(data)
    if digest:
        Path(str(path) + ".sha256").write_text(hashlib.sha256(data).hexdigest() + "\n")


def test_the_cache_folder_is_created_private(monkeypatch, tmp_path):
    """The folder and the parents it makes (XDG: a missing base folder is made 0700), whatever
    the umask (before: the parents had the umask's mode)."""
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "new" / "cache"))
    old = os.umask(0o002)
    try:
        assert stat.S_IMODE(os.stat(cache_dir()).st_mode) == 0o700
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "new").st_mode) == 0o700


def test_our_folder_that_others_may_write_is_made_private_and_emptied(monkeypatch, tmp_path, capsys):
    """A folder of ours made under umask 002 (mode 0775): it is made 0700 and the libraries in
    it, which others could have replaced (digest and all), are removed, with one line; then it
    is the cache again (before: refused, so every process built in a private folder). Files
    that are not the cache's stay."""
    impostor = _impostor_bytes(monkeypatch, tmp_path)
    ours = tmp_path / "ours"
    ours.mkdir(mode=0o700)
    monkeypatch.setenv("BLOCKS_CACHE", str(ours))
    expected = build_library("twice", SOURCE, ["x.c"])
    _plant(expected, impostor, digest=True)
    (ours / "notes.txt").write_text("not the cache's\n")
    ours.chmod(0o775)
    capsys.readouterr()
    for _ in range(2):  # one notice
        assert build_library("twice", SOURCE, ["x.c"]) == expected and _twice(expected) == 3.0
    err = capsys.readouterr().err
    assert err == (f"blocks: the cache folder {ours} was writable by others (mode 0775): made it "
                   f"private (0700) and removed the 1 library in it, which others could have "
                   f"replaced\n")
    assert stat.S_IMODE(os.stat(ours).st_mode) == 0o700 and (ours / "notes.txt").exists()


@pytest.mark.parametrize("how", ["another user's", "another user's, writable by others"])
def test_a_folder_others_control_is_never_loaded_from(monkeypatch, tmp_path, capsys, how):
    """A library planted under the expected name, with a matching digest, in a folder another
    user owns is not loaded: the library is built in a private folder of the process instead,
    with one line that says why."""
    if os.geteuid() != 0:
        pytest.skip("giving a folder to another user takes root")
    impostor = _impostor_bytes(monkeypatch, tmp_path)
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o700)
    monkeypatch.setenv("BLOCKS_CACHE", str(shared))
    expected = build_library("twice", SOURCE, ["x.c"])  # the name a build would load
    _plant(expected, impostor, digest=True)
    os.chown(shared, 65534, -1)  # nobody's
    if how.endswith("writable by others"):
        shared.chmod(0o777)
    says = "belongs to another user (uid 65534)"
    capsys.readouterr()
    for _ in range(2):  # one notice per process
        path = build_library("twice", SOURCE, ["x.c"])
        assert path.parent != shared and _twice(path) == 3.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"the cache folder {shared} {says}" in err
    assert "nothing in it is loaded" in err and str(path.parent) in err
    assert stat.S_IMODE(os.stat(path.parent).st_mode) == 0o700
    assert stat.S_IMODE(os.stat(shared).st_mode) == (0o777 if how.endswith("others") else 0o700)


@pytest.mark.parametrize("damage", ["truncated", "replaced", "no digest", "others may write"])
def test_a_library_that_is_not_the_one_built_is_built_again(monkeypatch, tmp_path, capsys, damage):
    impostor = _impostor_bytes(monkeypatch, tmp_path)
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    path = build_library("twice", SOURCE, ["x.c"])
    if damage == "truncated":  # a full disk, a killed copy
        path.write_bytes(path.read_bytes()[:1000])
        says = "does not match its recorded digest"
    elif damage == "replaced":
        path.write_bytes(impostor)
        says = "does not match its recorded digest"
    elif damage == "no digest":  # as an older blocks left it
        Path(str(path) + ".sha256").unlink()
        says = "has no recorded digest"
    else:
        path.chmod(0o777)
        says = "is writable by others"
    capsys.readouterr()
    assert build_library("twice", SOURCE, ["x.c"]) == path
    assert _twice(path) == 3.0
    err = capsys.readouterr().err
    assert err == f"blocks: the cached library {path.name} {says}" + err.split(says, 1)[1]
    assert err.count("\n") == 1 and "building it again" in err
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o755


_LOAD_RUNNER = """
from blocks.codegen.runner import runner_library
runner_library().runner_ticks
print("ok")
"""


def test_a_wrong_library_under_the_runners_name_is_rebuilt_not_a_crash(monkeypatch, tmp_path):
    """The issue's case: another library with the expected name. Before, the next process
    loaded it and stopped on AttributeError: undefined symbol runner_ticks."""
    env = {**os.environ, "BLOCKS_CACHE": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    first = subprocess.run([sys.executable, "-c", _LOAD_RUNNER], env=env, capture_output=True,
                           text=True, timeout=120)
    assert first.returncode == 0 and first.stdout.strip() == "ok", first.stderr
    (runner,) = (tmp_path / "cache").glob("blocks_runner-*.so")
    runner.write_bytes(_impostor_bytes(monkeypatch, tmp_path))
    second = subprocess.run([sys.executable, "-c", _LOAD_RUNNER], env=env, capture_output=True,
                            text=True, timeout=120)
    assert second.returncode == 0 and second.stdout.strip() == "ok", second.stderr
    assert second.stderr == (f"blocks: the cached library {runner.name} does not match its recorded "
                             "digest (truncated, corrupted or replaced); building it again\n")


def _declare_twice(lib) -> None:
    lib.twice.argtypes, lib.twice.restype = [ctypes.c_double], ctypes.c_double


def test_a_library_without_its_entry_point_is_a_build_error_not_a_crash(monkeypatch, tmp_path):
    """A library that is what was built but lacks a symbol its caller declares (a source
    that does not define it) cannot be had: a BuildError, which the engines turn into their
    one-line fallback notice."""
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path))
    with pytest.raises(BuildError, match="lacks an entry point: .*twice"):
        host_library("no_twice", {"x.c": "double thrice(double v) { return 3.0 * v; }\n"}, ["x.c"],
                     declare=_declare_twice)
    lib = host_library("twice", SOURCE, ["x.c"], declare=_declare_twice)
    assert lib.twice(1.5) == 3.0


def _versioned_compiler(tmp_path) -> Path:
    """A compiler that says $VERSION when asked --version (logging that it was asked) and is
    the real one otherwise."""
    script, log = tmp_path / "cc", tmp_path / "asked"
    script.write_text("#!/bin/sh\n"
                      f'case "$*" in --version) echo asked >> "{log}"; echo "$VERSION"; exit 0;; esac\n'
                      'exec "$REAL" "$@"\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


def test_the_compilers_version_is_in_the_key(monkeypatch, tmp_path):
    """The same $CC upgraded gets its own libraries; it is asked once per process."""
    monkeypatch.setenv("REAL", shutil.which(compiler()[0]))
    monkeypatch.setenv("CC", str(_versioned_compiler(tmp_path)))
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    paths = {}
    for version in ("cc 12.2.0", "cc 13.1.0", "cc 12.2.0"):
        build.compiler_identity.cache_clear()  # as a new process would
        monkeypatch.setenv("VERSION", version)
        paths.setdefault(version, set()).add(build_library("twice", SOURCE, ["x.c"]))
        build_library("twice", {"y.c": SOURCE["x.c"]}, ["y.c"])  # no second question
    assert len(paths["cc 12.2.0"]) == 1 and paths["cc 12.2.0"] != paths["cc 13.1.0"]
    assert (tmp_path / "asked").read_text().splitlines() == ["asked"] * 3
    assert all(_twice(p) == 3.0 for ps in paths.values() for p in ps)


def test_a_library_that_does_not_load_is_not_cached(monkeypatch, tmp_path):
    """A -shared link leaves undefined symbols to the loader: the check in a child process
    finds out when it is built, names the symbol, and leaves nothing under the name."""
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    unresolved = {"x.c": "double nowhere(double);\ndouble twice(double v) { return nowhere(v); }\n"}
    with pytest.raises(BuildError, match="twice does not load in a child process: .*nowhere"):
        build_library("twice", unresolved, ["x.c"])
    assert not list((tmp_path / "cache").iterdir())


def test_what_a_cached_library_went_through_is_in_its_name(monkeypatch, tmp_path):
    """Libraries cached by a blocks that did not check them in a child process have other
    names, so none is loaded unchecked, and two versions sharing a cache keep to their own
    files rather than rebuild each other's."""
    monkeypatch.setenv("BLOCKS_CACHE", str(tmp_path / "cache"))
    checked = build_library("twice", SOURCE, ["x.c"])
    monkeypatch.setattr(build, "_CACHE_FORMAT", "built, digest recorded")
    older = build_library("twice", SOURCE, ["x.c"])
    assert older != checked and older.parent == checked.parent and checked.exists()
