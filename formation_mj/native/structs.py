"""ctypes mirrors of ``fleet.h``'s structs, built from its field lists, filled from a scene.

Each ``pack_*`` returns the struct together with the numpy arrays it points into; keep the
pair alive for as long as C may read the struct (``Packed`` does).
"""

from __future__ import annotations

import ctypes
import dataclasses
from ctypes import c_double, c_int, c_long, c_void_p

import numpy as np

from formation_mj.control.controller import YAW_LAWS
from formation_mj.control.reference import LOW_SPEED
from formation_mj.dynamics.current import Current
from formation_mj.dynamics.disturbances import DisturbanceField
from formation_mj.dynamics.vessel import VesselModel, coefficients
from formation_mj.native import header

__all__ = ["Coeffs", "Forces", "Loop", "Record", "Packed", "pack_forces", "pack_loop", "pack_record",
           "check_layout", "HEADINGS", "YAW_LAW_CODES", "LOW_SPEED_CODES", "GAIN_FIELDS"]

_KINDS = {"INT": c_int, "LONG": c_long, "DOUBLE": c_double, "DOUBLE2": c_double * 2, "DOUBLE4": c_double * 4,
          "IN_INT": c_void_p, "IN_DOUBLE": c_void_p, "OUT_INT": c_void_p, "OUT_DOUBLE": c_void_p,
          "OUT_BYTE": c_void_p}


def _mirror(name: str, fields: str) -> type[ctypes.Structure]:
    """The ctypes Structure of one fleet.h field list."""
    members = [(field, Coeffs if kind == "COEFFS" else _KINDS[kind]) for kind, field in header.fields(fields)]
    return type(name, (ctypes.Structure,), {"_fields_": members})


Coeffs = _mirror("Coeffs", "FM_COEFFS_FIELDS")
Forces = _mirror("Forces", "FM_FORCES_FIELDS")
Loop = _mirror("Loop", "FM_LOOP_FIELDS")
Record = _mirror("Record", "FM_RECORD_FIELDS")
MSG = header.codes("FM_SIZES")["MSG"]  # doubles per message in the compiled loop
GAIN_FIELDS = tuple(name for _, name in header.fields("FM_GAIN_FIELDS"))  # controller.Gains fields C reads


def _coded(names: tuple[str, ...], codes: str) -> dict[str, int]:
    """fleet.h's codes for Python's names; raises if the two lists name different things."""
    table = header.codes(codes)
    if set(table) != set(names):
        raise RuntimeError(f"fleet.h's {codes} {sorted(table)} and Python's {sorted(names)} differ")
    return table


YAW_LAW_CODES = _coded(YAW_LAWS, "FM_YAW_LAWS")
LOW_SPEED_CODES = _coded(LOW_SPEED, "FM_LOW_SPEED")
HEADINGS = _coded(("neighbours", "own", "motion"), "FM_HEADINGS")  # ReferenceOptions.initial_heading


def check_layout(lib) -> None:
    """Compare every field name, offset and size of these mirrors with the compiled library's
    structs (a stale library or a mirror out of step would corrupt memory silently); raises
    NativeUnavailable."""
    from formation_mj.native import NativeUnavailable

    for which, (c_name, struct) in enumerate(zip(("fm_coeffs", "fm_forces", "fm_loop", "fm_record"),
                                                 (Coeffs, Forces, Loop, Record))):
        count = lib.fm_layout(which, -2)
        theirs = [(lib.fm_layout_name(which, k).decode(), lib.fm_layout(which, k)) for k in range(count)]
        ours = [(field[0], getattr(struct, field[0]).offset) for field in struct._fields_]
        if ours != theirs or ctypes.sizeof(struct) != lib.fm_layout(which, -1):
            first = next((f"{a} against {b}" for a, b in zip(theirs, ours) if a != b),
                         f"{len(theirs)} fields against {len(ours)}, size {lib.fm_layout(which, -1)} against "
                         f"{ctypes.sizeof(struct)}")
            raise NativeUnavailable(f"fleet.c's {c_name} (field, offset) differs from its mirror's: {first}")


@dataclasses.dataclass
class Packed:
    """A struct and the arrays it points into."""

    struct: ctypes.Structure
    arrays: list

    @property
    def pointer(self) -> int:
        return ctypes.addressof(self.struct)


class _Keeper(list):
    def share(self, array: np.ndarray) -> int:
        """The address of ``array`` itself (C writes or reads it in place), kept alive here."""
        if array.dtype != np.float64 or not array.flags.c_contiguous:
            raise TypeError("a shared array must be C-contiguous float64")
        self.append(array)
        return array.ctypes.data

    def __call__(self, values, dtype=np.float64) -> int:
        """A C-contiguous copy of ``values`` kept alive here; returns its address."""
        array = np.ascontiguousarray(values, dtype=dtype)
        if array.size == 0:
            array = np.zeros(1, dtype=dtype)
        self.append(array)
        return array.ctypes.data


def _coeffs(models: list[VesselModel], keep: _Keeper) -> ctypes.Structure:  # a Coeffs
    m, d, alpha = coefficients(models)
    return Coeffs(keep(m), keep(d), keep(alpha))


def pack_forces(qadr, dadr, mass, plant_models, field: DisturbanceField, current: Current, fluid: bool,
                thrust_dir: np.ndarray, thrust: np.ndarray) -> Packed:
    """fm_forces of one MuJoCo plant: addresses (N, 3), body inertia (N, 3), the simulated
    models, the disturbance field, the current, and the surge motors' geometry (N, 3) and
    held force (N,), the latter shared: C reads the plant's own array."""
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
    f.thrust_dir, f.thrust = keep(thrust_dir), keep.share(thrust)
    return Packed(f, keep)


def pack_loop(scene, compiled, fluid: bool, thrust: np.ndarray | None = None) -> Packed:
    """fm_loop of a scene's network controller on its compiled MuJoCo model, fresh state;
    ``thrust`` is the plant's held surge force (N,), which the loop writes (zeros if None)."""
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
    c.yaw_law = YAW_LAW_CODES[g.yaw_law]
    r = scene.reference
    c.low_speed = LOW_SPEED_CODES[r.low_speed]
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
    formation = scene.formation
    c.timevarying, c.leader_frame = int(not formation.constant), int(formation.frame == "leader")
    # each shape's link offsets s_i - s_j; without shapes (frame = "leader" alone) the links' own
    shapes = [(shape.start, [np.subtract(shape.slots[link.follower], shape.slots[link.neighbour]) for link in flat])
              for shape in formation.shapes] or [(0.0, [link.offset for link in flat])]
    c.nshapes = len(shapes)
    c.shape_start = keep([start for start, _ in shapes])
    c.shape_offset = keep([offsets for _, offsets in shapes])
    c.shape_transition = formation.transition
    c.qadr, c.dadr = keep(compiled.qpos_index, np.int32), keep(compiled.dof_index, np.int32)
    c.aadr = keep(compiled.yaw_actuator, np.int32)
    c.gear = keep([[m.inertia.m11, m.inertia.m33] for m in scene.models])
    c.thrust = keep.share(np.zeros(n) if thrust is None else thrust)
    c.surge_limit = keep([v.type.surge_force_limit for v in scene.vessels])
    c.substeps, c.step = scene.simulation.substeps, scene.simulation.physics_step
    current = scene.current
    c.wind = int(fluid and not current.zero)
    c.wv0[:], c.wamp[:], c.wperiod = current.velocity, current.amplitude, current.period
    faults = scene.network
    c.faulty = int(not faults.perfect)
    c.position_noise, c.velocity_noise = faults.position_noise, faults.velocity_noise
    c.loss_probability, c.delay_steps, c.fault_seed = faults.loss_probability, faults.delay_steps, faults.seed
    c.held, c.has_held = keep(np.zeros((len(flat), MSG))), keep(np.zeros(len(flat)), np.int32)
    c.sent = keep(np.zeros((max(1, faults.delay_steps), n, MSG)))
    c.theta_bar, c.theta_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.last = keep(np.zeros((c.nf, 2)))
    c.target, c.target_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.previous, c.has_previous = keep(np.zeros((n, MSG))), keep(np.zeros(n), np.int32)
    return Packed(c, keep)


def pack_record(rec: dict[str, np.ndarray]) -> Packed:
    """fm_record pointing into simulation.run's preallocated arrays (written in place)."""
    for name, array in rec.items():
        expected = np.bool_ if name == "low_speed" else np.float64  # bool: one byte, C unsigned char
        if array.dtype != expected or not array.flags.c_contiguous:
            raise TypeError(f"record {name} must be C-contiguous {np.dtype(expected).name}")
    r = Record(*(rec[field[0]].ctypes.data for field in Record._fields_))
    return Packed(r, list(rec.values()))
