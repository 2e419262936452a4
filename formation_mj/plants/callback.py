"""The process-global MuJoCo passive callback, shared safely between plants.

``mujoco.set_mjcb_passive`` is one global for the whole process. ``passive_forces``
installs a dispatcher that routes each call to the force function registered for
that MjData (by its address), so several plants can live in one process without
cross-talk; calls for any other MjData go to whatever callback was installed before.
The previous callback is restored when the last plant leaves, even on error.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import mujoco

__all__ = ["passive_forces"]

ForceFunction = Callable[[mujoco.MjModel, mujoco.MjData], None]

_registered: dict[int, ForceFunction] = {}
_previous: list = []  # the callback found when the first plant entered


def _dispatch(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    force = _registered.get(data._address)
    if force is not None:
        force(model, data)
    elif _previous and _previous[0] is not None:
        _previous[0](model, data)


@contextlib.contextmanager
def passive_forces(data: mujoco.MjData, force: ForceFunction) -> Iterator[None]:
    """Call ``force(model, data)`` at every passive-force evaluation of ``data``.

    The force function must only add to ``data.qfrc_passive`` and be a pure function of
    ``data.time`` and the state: it runs once per RK4 stage and on every mj_forward.
    """
    if data._address in _registered:
        raise RuntimeError("a passive force is already registered for this MjData")
    if not _registered:
        _previous[:] = [mujoco.get_mjcb_passive()]
        mujoco.set_mjcb_passive(_dispatch)
    _registered[data._address] = force
    try:
        yield
    finally:
        del _registered[data._address]
        if not _registered:
            mujoco.set_mjcb_passive(_previous[0])
            _previous.clear()
