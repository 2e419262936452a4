"""The compiled closed loop (``fleet.c``), built at first use and loaded with ctypes.

MuJoCo calls its passive-force callback once per RK4 stage; a Python callback costs the
GIL and a Python call every time, and a Python controller costs far more than MuJoCo's
own step. ``fleet.c`` ports the paper forces, the disturbances, the current and the whole
network's controller to C, and runs the control loop calling ``mj_step`` directly.

It is compiled against the installed MuJoCo's own headers (they ship in the wheel), so
its view of ``mjData`` is exactly the library's, with the C compiler named by ``$CC``
(else ``cc``), into ``$FORMATION_MJ_CACHE`` (default ``~/.cache/formation-mj``, kept private)
under a name that hashes the source, the flags, the MuJoCo version and the compiler, and
is loaded only if its SHA-256 matches the one recorded when it was built. Where no
compiler works, ``load()`` raises ``NativeUnavailable`` and the plants run the Python
implementation.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

from formation_mj.errors import NativeUnavailable

__all__ = ["NativeUnavailable", "load", "mujoco_library", "timers_off", "SOURCE"]

SOURCE = Path(__file__).with_name("fleet.c")
HEADER = Path(__file__).with_name("fleet.h")  # the structs and codes shared with Python (native.header)
# no FMA contraction and no fast-math: the same rounding as numpy's double arithmetic
FLAGS = ("-O3", "-std=gnu11", "-fPIC", "-shared", "-pthread", "-ffp-contract=off", "-fno-fast-math", "-fno-trapping-math")


def _cache_dir() -> Path:
    base = os.environ.get("FORMATION_MJ_CACHE")
    if base:
        return Path(base)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "formation-mj"


def _include_dir() -> Path:
    import mujoco

    return Path(mujoco.__file__).parent / "include"


@functools.cache
def mujoco_library() -> ctypes.CDLL:
    """The libmujoco the Python bindings loaded (same file, so the same callback globals)."""
    import mujoco

    candidates = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")) + sorted(
        Path(mujoco.__file__).parent.glob("libmujoco*.dylib")
    )
    if not candidates:
        raise NativeUnavailable(f"no libmujoco shared library next to {mujoco.__file__}")
    return ctypes.CDLL(str(candidates[0]))


def _compiler() -> tuple[str, str]:
    """``(path, version line)`` of the C compiler: ``$CC``, else ``cc``, else ``gcc``."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not compiler:
        raise NativeUnavailable("no C compiler found (set CC, or install gcc)")
    try:
        done = subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NativeUnavailable(f"{compiler} failed to run: {exc}") from None
    return compiler, (done.stdout.strip().splitlines() or [""])[0]


def _private_folder(folder: Path) -> None:
    """Create ``folder`` (mode 0700) or check that it is the user's own and not writable by
    others (a library anyone could replace must not be loaded); raises NativeUnavailable."""
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = folder.stat()
        if info.st_uid != os.getuid():
            raise NativeUnavailable(f"the build cache {folder} belongs to another user (uid {info.st_uid})")
        if info.st_mode & 0o022:
            os.chmod(folder, 0o700)  # ours, but group- or world-writable (a umask of 000): close it
    except OSError as exc:
        raise NativeUnavailable(f"cannot write the build cache {folder}: {exc.strerror}") from None


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _build(target: Path, compiler: str) -> None:
    """Compile fleet.c into ``target`` and record its SHA-256 beside it (``target.sha256``)."""
    try:
        scratch = tempfile.TemporaryDirectory(dir=target.parent)
    except OSError as exc:
        raise NativeUnavailable(f"cannot write the build cache {target.parent}: {exc.strerror}") from None
    with scratch as tmp:
        out = Path(tmp) / target.name
        cmd = [compiler, *FLAGS, f"-I{_include_dir()}", f"-I{SOURCE.parent}", str(SOURCE), "-o", str(out), "-lm"]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise NativeUnavailable(f"{compiler} failed to run: {exc}") from None
        if done.returncode != 0:
            first = (done.stderr.strip().splitlines() or ["(no output)"])[0]
            raise NativeUnavailable(f"compiling {SOURCE.name} failed: {first}")
        digest = Path(tmp) / (target.name + ".sha256")
        try:
            os.chmod(out, 0o700)
            digest.write_text(_digest(out) + "\n")
            os.chmod(digest, 0o600)
            os.replace(out, target)  # atomic: parallel workers may build at once
            os.replace(digest, target.with_name(target.name + ".sha256"))
        except OSError as exc:
            raise NativeUnavailable(f"cannot write {target}: {exc.strerror}") from None


def _trusted(target: Path) -> bool:
    """Whether ``target`` is the library this process's builds recorded: its SHA-256 matches
    the record beside it, and the file is the user's own and writable by no one else."""
    record = target.with_name(target.name + ".sha256")
    try:
        info = target.stat()
        if info.st_uid != os.getuid() or info.st_mode & 0o022:
            return False
        return record.read_text().strip() == _digest(target)
    except (OSError, UnicodeDecodeError):
        return False


_SIGNATURES = {  # fleet.c's exported functions: (restype, argtypes)
    "fm_register": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p]),
    "fm_unregister": (None, [ctypes.c_void_p]),
    "fm_set_fallback": (None, [ctypes.c_void_p]),
    "fm_run": (ctypes.c_int, [ctypes.c_void_p] * 4 + [ctypes.c_int] * 3 + [ctypes.c_void_p] * 3),
    "fm_state": (None, [ctypes.c_void_p, ctypes.c_int] + [ctypes.c_void_p] * 4),
    "fm_advance": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int] + [ctypes.c_void_p] * 3),
    "fm_step_copies": (None, [ctypes.c_int] + [ctypes.c_void_p] * 4 + [ctypes.c_int] + [ctypes.c_void_p] * 2
                       + [ctypes.c_int] + [ctypes.c_void_p] * 5 + [ctypes.c_int, ctypes.c_void_p]),
    "fm_observe_copy": (None, [ctypes.c_void_p] * 2 + [ctypes.c_int] + [ctypes.c_void_p] * 4),
    "fm_layout": (ctypes.c_long, [ctypes.c_int, ctypes.c_int]),
    "fm_layout_name": (ctypes.c_char_p, [ctypes.c_int, ctypes.c_int]),
}


@functools.cache
def load() -> ctypes.CDLL:
    """The compiled library, built on first use. Raises NativeUnavailable.

    The cache file's name hashes fleet.c, fleet.h, the flags, the MuJoCo version and
    include path, and the compiler and its version. The cache folder is private (0700,
    the user's); a library is loaded only if its SHA-256 matches the one recorded when it
    was built, otherwise (corrupt, foreign, replaced) it is rebuilt.
    """
    if os.environ.get("FORMATION_MJ_NATIVE", "1") == "0":
        raise NativeUnavailable("disabled by FORMATION_MJ_NATIVE=0")
    key = hashlib.sha256()
    for path in (SOURCE, HEADER):
        try:
            key.update(path.read_bytes())
        except OSError as exc:
            raise NativeUnavailable(f"cannot read {path}: {exc.strerror}") from None
    import mujoco

    compiler, version = _compiler()
    for part in (" ".join(FLAGS), mujoco.__version__, str(_include_dir()), compiler, version):
        key.update(part.encode() + b"\0")
    folder = _cache_dir()
    _private_folder(folder)
    target = folder / f"fleet-{key.hexdigest()[:16]}.so"
    if not _trusted(target):
        _build(target, compiler)
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as exc:
        raise NativeUnavailable(f"loading {target} failed: {exc}") from None
    try:
        for name, (restype, argtypes) in _SIGNATURES.items():
            function = getattr(lib, name)
            function.restype, function.argtypes = restype, argtypes
        _declare_probes(lib)
    except AttributeError as exc:
        raise NativeUnavailable(f"{target} lacks a function of fleet.c ({exc})") from None
    from formation_mj.native.structs import check_layout

    check_layout(lib)
    _BUILD_INFO.update(compiler=compiler, compiler_version=version, flags=" ".join(FLAGS), library=str(target))
    return lib


_BUILD_INFO: dict[str, str] = {}


def build_info() -> dict[str, str]:
    """How the loaded library was built (compiler, its version, flags, file); empty if
    ``load`` has not succeeded in this process."""
    return dict(_BUILD_INFO)


def _declare_probes(lib: ctypes.CDLL) -> None:
    """Signatures of fleet.c's fm_probe_* functions and draws (tests/test_native_properties.py)."""
    p, i, d = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    signatures = {
        "fm_probe_body_acceleration": (None, [p, i, p, p]), "fm_probe_jacobian": (None, [p, i, p, p]),
        "fm_probe_disturbance": (None, [p, d, p]), "fm_probe_sincos": (None, [p, p, p, i]),
        "fm_probe_targets": (None, [p, d, p]),
        "fm_probe_broadcast": (None, [p, i, d, p, p, p]), "fm_probe_feasible_motion": (i, [p, i, d, p, p, p, p]),
        "fm_probe_network_step": (i, [p, d] + [p] * 9),
        "fm_uniform": (d, [ctypes.c_uint64] * 4), "fm_normal": (d, [ctypes.c_uint64] * 4),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes


_timer_lock = threading.Lock()
_timer_users: list = []  # the saved mjcb_time while any loop runs with the timers off


@contextlib.contextmanager
def timers_off():
    """Run MuJoCo without its profiling timers (``mjcb_time`` = NULL, restored after).

    The Python bindings install a clock for ``mjData.timer``; MuJoCo reads it at every
    stage of every step (about a quarter of a small model's step). Nothing physical
    depends on it. Re-entrant and thread-safe: the clock comes back with the last user.
    """
    pointer = ctypes.c_void_p.in_dll(mujoco_library(), "mjcb_time")
    with _timer_lock:
        if not _timer_users:
            _timer_users.append(pointer.value)
            pointer.value = None
        else:
            _timer_users.append(None)
    try:
        yield
    finally:
        with _timer_lock:
            saved = _timer_users.pop()
            if not _timer_users:
                pointer.value = saved
