"""ctypes mirrors of ``fleet.c``'s structs, filled from a scene's Python objects.

Each ``pack_*`` returns the struct together with the numpy arrays it points into; keep the
pair alive for as long as C may read the struct (``Packed`` does).
"""

from __future__ import annotations

import ctypes
import dataclasses
from ctypes import c_double, c_int, c_long, c_void_p

import numpy as np

from formation_mj.controller import YAW_LAWS
from formation_mj.current import Current
from formation_mj.disturbances import DisturbanceField
from formation_mj.reference import LOW_SPEED
from formation_mj.vessel import VesselModel, coefficients

__all__ = ["Forces", "Loop", "Record", "Packed", "pack_forces", "pack_loop", "pack_record", "check_layout",
           "HEADINGS"]

HEADINGS = {"neighbours": 0, "own": 1, "motion": 2}  # ReferenceOptions.initial_heading
GAIN_FIELDS = ("lambda1", "lambda2", "lambda3", "k1", "k2", "k3", "epsilon", "psi_ratio_bound", "yaw_gain_bound",
               "sway_gain", "slope_scale", "target_bound", "target_filter")  # fleet.c's order


class Coeffs(ctypes.Structure):
    _fields_ = [("m", c_void_p), ("d", c_void_p), ("alpha", c_void_p)]


class Forces(ctypes.Structure):
    _fields_ = [
        ("n", c_int), ("qadr", c_void_p), ("dadr", c_void_p), ("mass", c_void_p), ("plant", Coeffs),
        ("fluid", c_int), ("dconst", c_void_p), ("nterm", c_int), ("tindex", c_void_p), ("tamp", c_void_p),
        ("tomega", c_void_p), ("tphase", c_void_p), ("npulse", c_int), ("pulse", c_void_p),
        ("current", c_int), ("cv0", c_double * 2), ("cg", c_double * 4), ("camp", c_double * 2),
        ("cperiod", c_double),
    ]


class Loop(ctypes.Structure):
    _fields_ = [
        ("n", c_int), ("leader", c_int), ("nominal", Coeffs),
        ("nseg", c_int), ("seg", c_void_p), ("transition", c_double), ("start_speed", c_double),
        ("start_yaw_rate", c_double), ("autopilot_gain", c_double),
        *((name, c_double) for name in GAIN_FIELDS),
        ("yaw_law", c_int), ("low_speed", c_int), ("sigma", c_double), ("max_yaw_rate", c_double),
        ("initial_heading", c_int), ("period", c_double),
        ("nf", c_int), ("order", c_void_p), ("link_start", c_void_p), ("neighbour", c_void_p),
        ("weight", c_void_p), ("offset", c_void_p),
        ("qadr", c_void_p), ("dadr", c_void_p), ("aadr", c_void_p), ("gear", c_void_p),
        ("substeps", c_int), ("step", c_double),
        ("wind", c_int), ("wv0", c_double * 2), ("wamp", c_double * 2), ("wperiod", c_double),
        ("theta_bar", c_void_p), ("theta_set", c_void_p), ("last", c_void_p), ("target", c_void_p),
        ("target_set", c_void_p),
        ("leader_set", c_int), ("leader_heading0", c_double),
        ("previous", c_void_p), ("has_previous", c_void_p), ("physics_steps", c_long),
    ]


class Record(ctypes.Structure):
    _fields_ = [(name, c_void_p) for name in
                ("poses", "velocities", "inputs", "z", "errors", "references", "psi", "low_speed")]


def check_layout(lib) -> None:
    """Compare these mirrors with fleet.c's structs (size and last field); raises NativeUnavailable."""
    from formation_mj.native import NativeUnavailable

    mirrors = (("fm_forces", Forces, "cperiod"), ("fm_loop", Loop, "physics_steps"), ("fm_record", Record, "low_speed"))
    for k, (name, struct, last) in enumerate(mirrors):
        ours = (ctypes.sizeof(struct), getattr(struct, last).offset)
        theirs = (lib.fm_layout(2 * k), lib.fm_layout(2 * k + 1))
        if ours != theirs:
            raise NativeUnavailable(f"fleet.c's {name} (size, offset of {last}) is {theirs}, structs.py's mirror {ours}")


@dataclasses.dataclass
class Packed:
    """A struct and the arrays it points into."""

    struct: ctypes.Structure
    arrays: list

    @property
    def pointer(self) -> int:
        return ctypes.addressof(self.struct)


class _Keeper(list):
    def __call__(self, values, dtype=np.float64) -> int:
        """A C-contiguous copy of ``values`` kept alive here; returns its address."""
        array = np.ascontiguousarray(values, dtype=dtype)
        if array.size == 0:
            array = np.zeros(1, dtype=dtype)
        self.append(array)
        return array.ctypes.data


def _coeffs(models: list[VesselModel], keep: _Keeper) -> Coeffs:
    m, d, alpha = coefficients(models)
    return Coeffs(keep(m), keep(d), keep(alpha))


def pack_forces(qadr, dadr, mass, plant_models, field: DisturbanceField, current: Current, fluid: bool) -> Packed:
    """fm_forces of one MuJoCo plant: addresses (N, 3), body inertia (N, 3), the simulated
    models, the disturbance field and the current."""
    keep = _Keeper()
    f = Forces()
    f.n = len(plant_models)
    f.qadr, f.dadr, f.mass = keep(qadr, np.int32), keep(dadr, np.int32), keep(mass)
    f.plant = _coeffs(list(plant_models), keep)
    f.fluid = int(fluid)
    f.dconst = keep(field.constant)
    f.nterm = len(field._amp)
    f.tindex = keep(field._index, np.int32)
    f.tamp, f.tomega, f.tphase = keep(field._amp), keep(field._omega), keep(field._phase)
    f.npulse = len(field._pulses)
    f.pulse = keep(field._pulses)
    f.current = int(not fluid and not current.zero)
    f.cv0[:] = current.velocity
    f.cg[:] = np.asarray(current.gradient, dtype=float).ravel()
    f.camp[:] = current.amplitude
    f.cperiod = current.period
    return Packed(f, keep)


def pack_loop(scene, compiled, fluid: bool) -> Packed:
    """fm_loop of a scene's network controller on its compiled MuJoCo model, fresh state."""
    keep = _Keeper()
    c = Loop()
    names = scene.names
    index = {name: i for i, name in enumerate(names)}
    n, topo = len(names), scene.topology
    c.n, c.leader = n, index[topo.leader]
    c.nominal = _coeffs(list(scene.models), keep)
    schedule = scene.leader.schedule
    c.nseg = len(schedule.segments)
    c.seg = keep([[s.duration, s.surge_speed, s.yaw_rate] for s in schedule.segments])
    c.transition, c.autopilot_gain = schedule.transition, scene.leader.autopilot_gain
    c.start_speed, c.start_yaw_rate = schedule.start_speed, schedule.start_yaw_rate
    g = scene.gains
    for name in GAIN_FIELDS:
        setattr(c, name, float(getattr(g, name)))
    c.yaw_law = YAW_LAWS.index(g.yaw_law)
    r = scene.reference
    c.low_speed = LOW_SPEED.index(r.low_speed)
    c.sigma, c.max_yaw_rate, c.initial_heading = r.speed_scale, r.max_yaw_rate, HEADINGS[r.initial_heading]
    c.period = scene.simulation.control_period
    links = [topo.neighbours(name) for name in topo.order]
    c.nf = len(topo.order)
    c.order = keep([index[name] for name in topo.order], np.int32)
    c.link_start = keep(np.cumsum([0] + [len(ls) for ls in links]), np.int32)
    flat = [link for ls in links for link in ls]
    c.neighbour = keep([index[link.neighbour] for link in flat], np.int32)
    c.weight = keep([link.weight for link in flat])
    c.offset = keep([link.offset for link in flat])
    c.qadr, c.dadr = keep(compiled.qpos_index, np.int32), keep(compiled.dof_index, np.int32)
    c.aadr = keep(compiled.actuator_index, np.int32)
    c.gear = keep([[m.inertia.m11, m.inertia.m33] for m in scene.models])
    c.substeps, c.step = scene.simulation.substeps, scene.simulation.physics_step
    current = scene.current
    c.wind = int(fluid and not current.zero)
    c.wv0[:], c.wamp[:], c.wperiod = current.velocity, current.amplitude, current.period
    c.theta_bar, c.theta_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.last = keep(np.zeros((c.nf, 2)))
    c.target, c.target_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.previous, c.has_previous = keep(np.zeros((n, 7))), keep(np.zeros(n), np.int32)
    return Packed(c, keep)


def pack_record(rec: dict[str, np.ndarray]) -> Packed:
    """fm_record pointing into simulation.run's preallocated arrays (written in place)."""
    for name, array in rec.items():
        expected = np.bool_ if name == "low_speed" else np.float64  # bool: one byte, C unsigned char
        if array.dtype != expected or not array.flags.c_contiguous:
            raise TypeError(f"record {name} must be C-contiguous {np.dtype(expected).name}")
    r = Record(*(rec[name].ctypes.data for name, _ in Record._fields_))
    return Packed(r, list(rec.values()))
