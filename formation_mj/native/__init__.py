"""The compiled closed loop (``fleet.c``), built at first use and loaded with ctypes.

MuJoCo calls its passive-force callback once per RK4 stage; a Python callback costs the
GIL and a Python call every time, and a Python controller costs far more than MuJoCo's
own step. ``fleet.c`` ports the paper forces, the disturbances, the current and the whole
network's controller to C, and runs the control loop calling ``mj_step`` directly.

It is compiled against the installed MuJoCo's own headers (they ship in the wheel), so
its view of ``mjData`` is exactly the library's, with the C compiler named by ``$CC``
(else ``cc``), into ``$FORMATION_MJ_CACHE`` (default ``~/.cache/formation-mj``) under a
name that hashes the source, the flags and the MuJoCo version. Where no compiler works,
``load()`` raises ``NativeUnavailable`` and the plants run the Python implementation.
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
FLAGS = ("-O2", "-std=gnu11", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")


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


def _build(target: Path) -> None:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not compiler:
        raise NativeUnavailable("no C compiler found (set CC, or install gcc)")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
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
        try:
            os.replace(out, target)  # atomic: parallel workers may build at once
        except OSError as exc:
            raise NativeUnavailable(f"cannot write {target}: {exc.strerror}") from None


@functools.cache
def load() -> ctypes.CDLL:
    """The compiled library, built on first use. Raises NativeUnavailable."""
    if os.environ.get("FORMATION_MJ_NATIVE", "1") == "0":
        raise NativeUnavailable("disabled by FORMATION_MJ_NATIVE=0")
    key = hashlib.sha256()
    for path in (SOURCE, HEADER):
        try:
            key.update(path.read_bytes())
        except OSError as exc:
            raise NativeUnavailable(f"cannot read {path}: {exc.strerror}") from None
    import mujoco

    key.update(" ".join(FLAGS).encode())
    key.update(mujoco.__version__.encode())
    key.update(str(_include_dir()).encode())
    target = _cache_dir() / f"fleet-{key.hexdigest()[:16]}.so"
    if not target.exists():
        _build(target)
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as exc:
        raise NativeUnavailable(f"loading {target} failed: {exc}") from None
    lib.fm_register.restype = ctypes.c_int
    lib.fm_register.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.fm_unregister.argtypes = [ctypes.c_void_p]
    lib.fm_set_fallback.argtypes = [ctypes.c_void_p]
    lib.fm_run.restype = ctypes.c_int
    lib.fm_run.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int] * 3 + [ctypes.c_void_p] * 3
    lib.fm_layout.restype = ctypes.c_long
    lib.fm_layout.argtypes = [ctypes.c_int, ctypes.c_int]
    _declare_probes(lib)
    lib.fm_layout_name.restype = ctypes.c_char_p
    lib.fm_layout_name.argtypes = [ctypes.c_int, ctypes.c_int]
    from formation_mj.native.structs import check_layout

    check_layout(lib)
    return lib


def _declare_probes(lib: ctypes.CDLL) -> None:
    """Signatures of fleet.c's fm_probe_* functions and draws (tests/test_native_properties.py)."""
    p, i, d = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    signatures = {
        "fm_probe_body_acceleration": (None, [p, i, p, p]), "fm_probe_jacobian": (None, [p, i, p, p]),
        "fm_probe_disturbance": (None, [p, d, p]), "fm_probe_targets": (None, [p, d, p]),
        "fm_probe_broadcast": (None, [p, i, d, p, p, p]), "fm_probe_feasible_motion": (i, [p, i, d, p, p, p, p]),
        "fm_probe_network_step": (i, [p, d] + [p] * 8),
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
