"""ctypes mirrors of ``fleet.h``'s structs, built from its field lists; the plant's forces and the record.

The compiled loop's own struct is packed by ``formation_mj.native.loop``.

Each ``pack_*`` returns the struct together with the numpy arrays it points into; keep the
pair alive for as long as C may read the struct (``Packed`` does).
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
from ctypes import c_double, c_int, c_long, c_void_p

import numpy as np

from formation_mj.control.controller import YAW_LAWS
from formation_mj.control.reference import LOW_SPEED
from formation_mj.dynamics.current import Current
from formation_mj.dynamics.disturbances import DisturbanceField
from formation_mj.dynamics.maneuvering import CrossFlowDrag, LinearDerivatives, ModulusDerivatives
from formation_mj.dynamics.vessel import VesselModel, coefficients
from formation_mj.errors import NativeUnavailable
import formation_mj.native.header as header

__all__ = ["Coeffs", "Forces", "Loop", "Record", "Packed", "Keeper", "MSG", "pack_coeffs", "pack_forces", "pack_record",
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


class Keeper(list):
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


def pack_coeffs(models: list[VesselModel], keep: Keeper) -> ctypes.Structure:  # a Coeffs
    m, d, alpha = coefficients(models)
    return Coeffs(keep(m), keep(d), keep(alpha))


def pack_forces(qadr, dadr, mass, plant_models, field: DisturbanceField, current: Current, fluid: bool,
                thrust_dir: np.ndarray, thrust: np.ndarray, crafts=None, act_index=None, environment=None) -> Packed:
    """fm_forces of one MuJoCo plant: addresses (N, 3), body inertia (N, 3), the simulated
    models, the disturbance field, the current, and the surge motors' geometry (N, 3) and
    held force (N,), the latter shared: C reads the plant's own array. With ``crafts`` (a
    ``Craft`` per vessel) and ``act_index`` (each thruster's ``data.act`` address, in order)
    the crafts' model and thrusters replace the paper's model; ``environment`` (an
    ``environment.EnvironmentField`` on those crafts) adds the sea's and wind's loads."""
    keep = Keeper()
    f = Forces()
    f.n = len(plant_models)
    f.qadr, f.dadr, f.mass = keep(qadr, np.int32), keep(dadr, np.int32), keep(mass)
    f.plant = pack_coeffs(list(plant_models), keep)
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
    _pack_crafts(f, keep, crafts, act_index)
    _pack_environment(f, keep, environment)
    return Packed(f, keep)


def environment_threads() -> int:
    """Threads fleet.c may use for the sea's and wind's loads of a large fleet: ``OMP_NUM_THREADS``
    where set (a campaign's workers set it to 1), else the CPUs this process may run on."""
    value = os.environ.get("OMP_NUM_THREADS", "")
    if value.isdigit() and int(value) > 0:
        return int(value)
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _pack_environment(f, keep: Keeper, environment) -> None:
    """The sea's components and each hull's wave and wind parameters, or none."""
    waves = None if environment is None else environment.waves
    if waves is None:
        f.nwave = 0
        f.wave = f.wbeta = f.whull = f.wcomp = keep(np.zeros(1))
    else:
        c = waves.components
        f.nwave = len(c.amplitude)
        f.wave = keep(np.stack([c.amplitude, c.frequency, c.wavenumber * np.cos(c.direction),
                                c.wavenumber * np.sin(c.direction), c.wavenumber, c.phase]))
        f.wbeta = keep(np.stack([np.cos(c.direction), np.sin(c.direction)]))
        length = waves.length[:, 0]
        f.whull = keep(np.stack([length, waves.beam[:, 0], waves.surge_mass[:, 0] / length,
                                 waves.sway_mass[:, 0] / length, waves.surge_damping[:, 0] / length,
                                 waves.sway_damping[:, 0] / length, 0.5 * length**2], axis=1))
        f.wcomp = keep(np.stack([waves.depth_mean, waves.root_amplitude], axis=1))  # (n, 2, nwave)
    f.threads = environment_threads()
    gusts = None if environment is None else environment.gusts
    f.air = int(gusts is not None)
    if gusts is None:
        f.ngust, f.gust, f.airhull = 0, keep(np.zeros(1)), keep(np.zeros(1))
        return
    f.ngust = len(gusts.amplitude)
    f.gust = keep(np.stack([gusts.amplitude, gusts.frequency, gusts.phase]))
    f.air_speed = gusts.mean_speed
    f.air_dir[:] = (np.cos(gusts.direction), np.sin(gusts.direction))
    f.airhull = keep([(h.frontal_area, h.lateral_area, h.length, h.lateral_centroid, h.cd_transverse,
                       h.cd_longitudinal_head, h.cd_longitudinal_stern, h.cross_force)
                      for h in environment.wind_hulls])


def check_crafts(crafts) -> None:
    """Raises NativeUnavailable unless fleet.c has every damping term of the crafts."""
    for craft in crafts:
        flows = [t for t in craft.model.damping if isinstance(t, CrossFlowDrag)]
        others = [t for t in craft.model.damping if not isinstance(t, (CrossFlowDrag, LinearDerivatives,
                                                                         ModulusDerivatives))]
        if len(flows) > 1 or others:
            raise NativeUnavailable(f"{craft.name}: fleet.c takes linear, modulus and one cross-flow damping term")


def _pack_crafts(f, keep: Keeper, crafts, act_index) -> None:
    """The crafts' models and thrusters (``dynamics.craft.Craft`` per vessel), or none."""
    n = f.n
    check_crafts(crafts or ())
    f.craft = int(crafts is not None)
    mass, linear, modulus, cross = np.zeros((n, 4)), np.zeros((n, 5)), np.zeros((n, 10)), np.zeros((n, 3))
    first: list[int] = [0]
    config: list[np.ndarray] = []
    coef: list[tuple[float, float]] = []
    for i, craft in enumerate(crafts or ()):
        m = craft.model.inertia
        mass[i] = (m.m11, m.m22, m.m23, m.m33)
        flows = [t for t in craft.model.damping if isinstance(t, CrossFlowDrag)]
        for term in craft.model.damping:
            if isinstance(term, LinearDerivatives):
                linear[i] += (term.X_u, term.Y_v, term.Y_r, term.N_v, term.N_r)
            elif isinstance(term, ModulusDerivatives):
                modulus[i] += (term.X_uu, term.X_uuu, term.Y_vv, term.Y_rv, term.Y_vr, term.Y_rr, term.N_vv, term.N_rv,
                               term.N_vr, term.N_rr)
        if flows:
            c = flows[0]
            cross[i] = (-0.5 * c.density * c.draft * c.cd, c.length, c.strips)
        config.extend(craft.thrusters.configuration.T)
        coef.extend((p.k_forward, p.k_reverse) for p in craft.thrusters.propellers)
        first.append(first[-1] + len(craft.thrusters.propellers))
    if crafts is None:
        first = [0] * (n + 1)
    f.cmass, f.clinear, f.cmodulus, f.ccross = keep(mass), keep(linear), keep(modulus), keep(cross)
    f.tfirst = keep(first, np.int32)
    f.tconfig, f.tcoef = keep(np.reshape(config, (-1, 3))), keep(np.reshape(coef, (-1, 2)))
    f.tact = keep(np.zeros(0) if act_index is None else act_index, np.int32)


def pack_record(rec: dict[str, np.ndarray]) -> Packed:
    """fm_record pointing into simulation.run's preallocated arrays (written in place)."""
    for name, array in rec.items():
        expected = np.bool_ if name == "low_speed" else np.float64  # bool: one byte, C unsigned char
        if array.dtype != expected or not array.flags.c_contiguous:
            raise TypeError(f"record {name} must be C-contiguous {np.dtype(expected).name}")
    r = Record(*(rec[field[0]].ctypes.data for field in Record._fields_))
    return Packed(r, list(rec.values()))
