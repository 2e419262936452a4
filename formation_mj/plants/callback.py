"""The process-global MuJoCo passive callback, shared safely between plants.

``mujoco.set_mjcb_passive`` is one global for the whole process. Plants register their
force for their own MjData, and one dispatcher routes each call by the MjData's address,
so several plants can live in one process without cross-talk:

* ``passive_forces(data, force)``: a Python function, dispatched from Python;
* ``native_forces(data, packed)``: a ``fleet.c`` force table, dispatched in C
  (``fm_passive``: no GIL, no Python call per RK4 stage).

Calls for any other MjData go to whatever callback was installed before, which is
restored when the last plant leaves, even on error. Python and native forces cannot be
active at the same time (one global), and the C dispatcher can only forward unknown
MjData to a previous callback that is itself native (or none).
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Callable, Iterator

import mujoco

__all__ = ["passive_forces", "native_forces", "native_can_chain"]

ForceFunction = Callable[[mujoco.MjModel, mujoco.MjData], None]

_registered: dict[int, ForceFunction] = {}  # Python forces by MjData address
_native: set[int] = set()  # MjData addresses registered in fleet.c
_previous: list = []  # the callback found when the first plant entered


def _dispatch(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    force = _registered.get(data._address)
    if force is not None:
        force(model, data)
    elif _previous and _previous[0] is not None:
        _previous[0](model, data)


def native_can_chain() -> bool:
    """Whether native forces can be installed now (no Python force or callback in the way)."""
    if _registered:
        return False
    previous = _previous[0] if _native else mujoco.get_mjcb_passive()
    return previous is None or isinstance(previous, ctypes._CFuncPtr)  # type: ignore[attr-defined]


@contextlib.contextmanager
def _registration(address: int, add: Callable[[], None], remove: Callable[[], None], dispatcher) -> Iterator[None]:
    """Register one MjData's force, install ``dispatcher``, and undo both on exit."""
    if address in _registered or address in _native:
        raise RuntimeError("a passive force is already registered for this MjData")
    if not (_registered or _native):
        _previous[:] = [mujoco.get_mjcb_passive()]
    try:
        add()
        mujoco.set_mjcb_passive(dispatcher)
        yield
    finally:
        remove()
        if not (_registered or _native) and _previous:
            mujoco.set_mjcb_passive(_previous[0])
            _previous.clear()


@contextlib.contextmanager
def passive_forces(data: mujoco.MjData, force: ForceFunction) -> Iterator[None]:
    """Call ``force(model, data)`` at every passive-force evaluation of ``data``.

    The force function must only add to ``data.qfrc_passive`` and be a pure function of
    ``data.time`` and the state: it runs once per RK4 stage and on every mj_forward.
    """
    if _native:
        raise RuntimeError("native passive forces are active in this process: Python forces cannot join them")
    address = data._address

    def add() -> None:
        _registered[address] = force

    def remove() -> None:
        _registered.pop(address, None)

    with _registration(address, add, remove, _dispatch):
        yield


@contextlib.contextmanager
def native_forces(data: mujoco.MjData, packed) -> Iterator[None]:
    """Add the forces of ``packed`` (a ``native.structs.pack_forces`` table) for ``data``, in C."""
    from formation_mj import native

    if not native_can_chain():
        raise RuntimeError("a Python passive callback is installed: native forces cannot chain to it")
    lib = native.load()
    address = data._address

    def add() -> None:
        previous = _previous[0]
        lib.fm_set_fallback(ctypes.cast(previous, ctypes.c_void_p).value if previous is not None else None)
        if lib.fm_register(address, packed.pointer) != 0:
            raise RuntimeError("too many native plants in one process (fleet.c: FM_MAX_PLANTS)")
        _native.add(address)

    def remove() -> None:
        if address in _native:
            lib.fm_unregister(address)
            _native.discard(address)
        if not _native:
            lib.fm_set_fallback(None)

    with _registration(address, add, remove, lib.fm_passive):
        yield
