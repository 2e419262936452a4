"""The compiled closed loop (``fleet.c``'s ``fm_run``): packed from the specs, run on a MuJoCo plant.

``pack_loop`` is the one place that turns a ``ControlSpec`` (the network of controllers)
and a ``PlantSpec`` with its compiled model into ``fm_loop``; ``CompiledLoop`` runs
control instants in C on a ``MujocoPlant`` with native forces, keeping the plant's step
and contact counters in step with the loop's; ``CompiledCopies`` steps many copies of a
scene one control period at a time, some followers' inputs given (the learning agents').
"""

from __future__ import annotations

import ctypes

import numpy as np

from formation_mj.config.specs import ControlSpec, PlantSpec
from formation_mj.control.controller import Gains
from formation_mj.native import load, mujoco_library, timers_off
from formation_mj.native.structs import (GAIN_FIELDS, HEADINGS, LOW_SPEED_CODES, MSG, YAW_LAW_CODES, Keeper, Loop,
                                         Packed, pack_coeffs, pack_record)

__all__ = ["CompiledCopies", "CompiledLoop", "pack_loop"]


def pack_loop(control: ControlSpec, plant: PlantSpec, compiled, fluid: bool, thrust: np.ndarray | None = None,
              agents: tuple[str, ...] = ()) -> Packed:
    """fm_loop of a network of the paper's law on a compiled MuJoCo model, fresh state.

    ``compiled``: the plant's ``CompiledScene`` (addresses of each vessel's joints and yaw
    motor); ``thrust``: the plant's held surge force (N,), which the loop writes (zeros if None);
    ``agents``: followers whose input is given (``fm_step_copies``), not computed by the law.
    """
    keep = Keeper()
    c = Loop()
    names = control.names
    index = {name: i for i, name in enumerate(names)}
    n, topo = len(names), control.topology
    c.n, c.leader = n, index[topo.leader]
    c.nominal = pack_coeffs(list(control.models), keep)
    schedule = control.leader.schedule
    c.nseg = len(schedule.segments)
    c.seg = keep([[s.duration, s.surge_speed, s.yaw_rate] for s in schedule.segments])
    c.transition, c.autopilot_gain = schedule.transition, control.leader.autopilot_gain
    c.start_speed, c.start_yaw_rate = schedule.start_speed, schedule.start_yaw_rate
    g = control.law.parameters.get("gains", Gains())
    for name in GAIN_FIELDS:
        setattr(c, name, float(getattr(g, name)))
    c.yaw_law = YAW_LAW_CODES[g.yaw_law]
    r = control.reference
    c.low_speed = LOW_SPEED_CODES[r.low_speed]
    c.sigma, c.max_yaw_rate, c.initial_heading = r.speed_scale, r.max_yaw_rate, HEADINGS[r.initial_heading]
    c.period = control.period
    links = [topo.neighbours(name) for name in topo.order]
    c.nf = len(topo.order)
    c.order = keep([index[name] for name in topo.order], np.int32)
    c.link_start = keep(np.cumsum([0] + [len(ls) for ls in links]), np.int32)
    flat = [link for ls in links for link in ls]
    c.neighbour = keep([index[link.neighbour] for link in flat], np.int32)
    c.weight = keep([link.weight for link in flat])
    c.offset = keep([link.offset for link in flat])
    formation = control.formation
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
    c.gear = keep(plant.force_per_input)
    c.thrust = keep.share(np.zeros(n) if thrust is None else thrust)
    c.surge_limit = keep(plant.force_limits[:, 0])
    c.substeps, c.step = round(control.period / plant.physics_step), plant.physics_step
    current = plant.current
    c.wind = int(fluid and not current.zero)
    c.wv0[:], c.wamp[:], c.wperiod = current.velocity, current.amplitude, current.period
    faults = control.network
    c.faulty = int(not faults.perfect)
    c.position_noise, c.velocity_noise = faults.position_noise, faults.velocity_noise
    c.loss_probability, c.delay_steps, c.fault_seed = faults.loss_probability, faults.delay_steps, faults.seed
    c.held, c.has_held = keep(np.zeros((len(flat), MSG))), keep(np.zeros(len(flat)), np.int32)
    c.sent = keep(np.zeros((max(1, faults.delay_steps), n, MSG)))
    c.theta_bar, c.theta_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.last = keep(np.zeros((c.nf, 2)))
    c.target, c.target_set = keep(np.zeros(c.nf)), keep(np.zeros(c.nf), np.int32)
    c.previous, c.has_previous = keep(np.zeros((n, MSG))), keep(np.zeros(n), np.int32)
    c.agent = keep(np.isin(topo.order, tuple(agents)), np.int32)  # given inputs: the agents' (formation_mj.rl)
    c.agent_tau, c.received = keep(np.zeros((c.nf, 2))), keep(np.zeros((len(flat), MSG)))
    return Packed(c, keep)


class CompiledLoop:
    """The paper's network run in C on a ``MujocoPlant`` whose forces are native (inside its context).

    Args:
        control: the network (its law must be the paper's: ``fm_run`` implements no other).
        plant: the entered plant.
        record: the loop's preallocated arrays (``formation_mj.closed_loop``), written in place.
    """

    def __init__(self, control: ControlSpec, plant, record: dict[str, np.ndarray]):
        if plant.engine != "native" or not plant.entered:
            raise RuntimeError("the compiled loop needs a MuJoCo plant with native forces, inside its context")
        self.plant = plant
        self._lib = load()
        self._loop = pack_loop(control, plant.spec, plant.compiled, plant.fluid, plant.held_thrust)
        self._record = pack_record(record)
        self._mj_step = ctypes.cast(mujoco_library().mj_step, ctypes.c_void_p)

    def run(self, k0: int, k1: int, last: int) -> tuple[int, int, float, str]:
        """Control instants ``k0 .. k1 - 1``; instant ``last`` is recorded but not advanced.

        Returns ``(status, k, detail, problem)``: fleet.c's status (``NativeStatus``), the
        instant it stopped at, the status's number (Psi z2 of a singular yaw law) and, for
        a plant problem, the message the plant's ``advance`` would raise.
        """
        plant, s = self.plant, self._loop.struct
        s.physics_steps, (s.contact_steps, s.contact_onsets, s.touching) = plant.counters()
        k, detail = ctypes.c_int(k0), ctypes.c_double(0.0)
        with timers_off():
            status = self._lib.fm_run(plant.model._address, plant.data._address, self._loop.pointer,
                                      self._record.pointer, k0, k1, last, ctypes.byref(k), ctypes.byref(detail),
                                      self._mj_step)
        plant.set_counters(s.physics_steps, (s.contact_steps, s.contact_onsets, s.touching))
        return status, k.value, detail.value, plant.problem() if status else ""


class CompiledCopies:
    """Copies of one scene's network of the paper's law, each on its own ``MujocoPlant``
    with native forces, stepped together by ``fm_step_copies`` (``formation_mj.rl.vector``).

    Args:
        count: copies.
        vessels: vessels per copy.
        agent_order: followers (indices in ``Topology.order``) whose inputs are given, in
            the order of ``tau``'s rows and of the observations.
        width: doubles of one copy's observations (``5 + 8 * links`` per agent).
        threads: threads that step the copies.

    Arrays, one row per copy: ``tau`` (count, agents, 2) the inputs to hold, m/s^2 and
    rad/s^2 (written by the caller before ``step``); after it, ``q``, ``v`` (count,
    vessels, 3) the state, ``obs`` (count, width) the agents' observations, ``errors``
    (count, agents) their slot errors, m, and ``status`` (count,) fleet.c's status.
    """

    def __init__(self, count: int, vessels: int, agent_order: np.ndarray, width: int, threads: int):
        self._lib = load()
        self._mj_step = ctypes.cast(mujoco_library().mj_step, ctypes.c_void_p)
        self.count, self.threads = count, threads
        self.agent_order = np.ascontiguousarray(agent_order, np.int32)
        agents = len(self.agent_order)
        self.q, self.v = np.zeros((count, vessels, 3)), np.zeros((count, vessels, 3))
        self.obs, self.errors = np.zeros((count, width)), np.zeros((count, agents))
        self.tau = np.zeros((count, agents, 2))
        self.status, self._skip = np.zeros(count, np.int32), np.zeros(count, np.int32)
        pointers = ctypes.c_void_p * count
        self._models, self._datas, self._loops = pointers(), pointers(), pointers()
        self._kept: list = [None] * count  # each copy's packed loop (C reads it)
        self._arguments = (self._skip.ctypes.data, agents, self.agent_order.ctypes.data, self.tau.ctypes.data, width,
                           self.q.ctypes.data, self.v.ctypes.data, self.obs.ctypes.data, self.errors.ctypes.data,
                           self.status.ctypes.data)

    def attach(self, e: int, plant, packed: Packed) -> None:
        """Copy e is now ``plant`` (an entered native ``MujocoPlant``) with loop ``packed``
        (``pack_loop(..., agents=...)``, fresh); its first observation is written to row e."""
        self._models[e], self._datas[e], self._loops[e] = plant.model._address, plant.data._address, packed.pointer
        self._kept[e] = packed
        self._lib.fm_observe_copy(self._datas[e], self._loops[e], len(self.agent_order), self.agent_order.ctypes.data,
                                  self.q[e].ctypes.data, self.v[e].ctypes.data, self.obs[e].ctypes.data)

    def step(self, skip: np.ndarray) -> None:
        """One control period of every copy but those where ``skip`` is true, holding ``tau``."""
        self._skip[:] = skip
        self.status[:] = 0
        self._lib.fm_step_copies(self.count, self._models, self._datas, self._loops, *self._arguments, self.threads,
                                 self._mj_step)
