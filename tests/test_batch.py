"""The batched law interface: each row sees only its own follower, the results equal the
scalar interface's, and no law can edit what another follower receives."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import formation_mj as fm
from formation_mj import simulation
from formation_mj.config.generate import FleetSpec, fleet_scene
from formation_mj.config.scene import parse_scene
from formation_mj.control.batch import BatchLaw, call_groups
from formation_mj.control.network import NetworkController
from helpers import ROOT, paper_scene

spec = importlib.util.spec_from_file_location("custom_controller", ROOT / "scripts" / "examples" / "custom_controller.py")
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)


def fleet(tmp_path, topology: str, vessels: int = 8, network: dict | None = None, duration: float = 2.0):
    data = fleet_scene(FleetSpec(vessels=vessels, formation="wedge", topology=topology), tmp_path)
    data["simulation"]["duration_s"] = duration
    if network:
        data["network"] = network
    return parse_scene(data, str(tmp_path / "fleet.toml"))


class Recorder(BatchLaw):
    """Returns a fixed input per row and keeps every observation it was given."""

    def __init__(self, setups):
        super().__init__(setups)
        self.seen: list[fm.BatchObservation] = []

    def step(self, obs):
        self.seen.append(obs)
        return np.column_stack([0.1 * (obs.rows + 1), -0.05 * obs.rows])


def test_the_vectorised_broadcast_is_make_broadcast_row_by_row():
    from formation_mj.control.batch import broadcast_rows, pack_broadcast
    from formation_mj.dynamics.vessel import coefficients

    scene = paper_scene()
    models = list(scene.models) * 4  # linear and power-law damping
    rng = np.random.default_rng(11)
    heading, v = rng.uniform(-4, 4, len(models)), rng.uniform(-1.5, 1.5, (len(models), 3))
    v[0] = 0.0  # at rest: the power law's slope at zero
    tau = rng.uniform(-2, 2, (len(models), 2))
    rows = broadcast_rows(coefficients(models), heading, v, tau)
    expected = np.array([pack_broadcast(fm.make_broadcast(m, h, x, t)) for m, h, x, t in zip(models, heading, v, tau)])
    np.testing.assert_allclose(rows, expected, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("topology, groups", [("star", 1), ("chain", 7), ("tree", None), ("mesh", None)])
def test_followers_are_called_in_groups_none_of_which_listens_to_itself(tmp_path, topology, groups):
    scene = fleet(tmp_path, topology)
    law = object()
    found = call_groups(scene.topology, dict.fromkeys(scene.topology.order, law))
    assert [name for g in found for name in g] == list(scene.topology.order)  # the order is kept
    for g in found:
        senders = {link.neighbour for name in g for link in scene.topology.neighbours(name)}
        assert not senders & set(g)
    if groups is not None:
        assert len(found) == groups


@pytest.mark.parametrize("topology", ["star", "chain", "tree", "mesh"])
def test_each_row_holds_exactly_its_own_followers_observation(tmp_path, topology):
    scene = fleet(tmp_path, topology)
    setups = simulation.run_spec(scene).control.follower_setups()
    recorder = Recorder(tuple(setups.values()))
    network = simulation.network_controller(scene)
    network = NetworkController(scene.names, scene.models, scene.topology, network.autopilot,
                                dict.fromkeys(setups, recorder), scene.simulation.control_period)
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-5, 5, (len(scene.names), 2)), rng.uniform(-3, 3, len(scene.names))])
    v = rng.uniform(-0.5, 0.5, (len(scene.names), 3))
    tau = network.step(0.0, q, v)
    sent = network.sent()
    for obs in recorder.seen:
        for b, row in enumerate(obs.rows):
            name = recorder.setups[row].name
            i = scene.names.index(name)
            links = scene.topology.neighbours(name)
            assert obs.heading[b] == q[i, 2] and np.array_equal(obs.velocity[b], v[i])
            assert obs.links[b].sum() == len(links) and not obs.links[b, len(links):].any()
            for k, link in enumerate(links):
                j = scene.names.index(link.neighbour)
                assert np.array_equal(obs.relative_positions[b, k], q[j, :2] - q[i, :2])
                order = scene.topology.order
                if link.neighbour == scene.topology.leader or order.index(link.neighbour) < order.index(name):
                    assert np.array_equal(obs.messages.velocity[b, k], sent[link.neighbour].velocity)
            assert not obs.relative_positions[b, len(links):].any()  # padding carries nothing
    for f, name in enumerate(recorder.setups):  # each follower got its own row's input
        assert np.allclose(tau[scene.names.index(name.name)], [0.1 * (f + 1), -0.05 * f])


def test_a_row_does_not_change_when_a_vessel_it_does_not_hear_moves(tmp_path):
    scene = fleet(tmp_path, "tree")
    setups = simulation.run_spec(scene).control.follower_setups()
    first = {}
    for shift in (0.0, 7.0):
        recorder = Recorder(tuple(setups.values()))
        network = NetworkController(scene.names, scene.models, scene.topology,
                                    simulation.network_controller(scene).autopilot, dict.fromkeys(setups, recorder),
                                    scene.simulation.control_period)
        q, v = scene.initial_state()
        q = q.copy()
        q[-1, :2] += shift  # the last vessel moves; only its listeners (none: it is a leaf) may see it
        network.step(0.0, q, v)
        for obs in recorder.seen:
            for b, row in enumerate(obs.rows):
                name = setups[list(setups)[row]].name
                if name == scene.names[-1]:
                    continue
                key = name
                values = (obs.relative_positions[b].copy(), obs.messages.packed[b].copy())
                if shift == 0.0:
                    first[key] = values
                else:
                    assert all(np.array_equal(a, c) for a, c in zip(first[key], values)), name


@pytest.mark.parametrize("topology", ["star", "chain", "mesh"])
def test_the_batched_pd_law_equals_the_scalar_one(tmp_path, topology):
    faults = {"position_noise_m": 0.01, "velocity_noise_m_s": 0.01, "delay_steps": 2, "loss_probability": 0.2}
    scene = fleet(tmp_path, topology, network=faults)
    scalar = fm.run(scene, controller=example.SlotPD).trajectory
    batched = fm.run(scene, controller=example.SlotPDBatch).trajectory
    assert not np.isnan(scalar.poses).any()
    np.testing.assert_allclose(batched.poses, scalar.poses, rtol=0, atol=1e-12)
    np.testing.assert_allclose(batched.inputs, scalar.inputs, rtol=0, atol=1e-10)


class EditsInPlace(BatchLaw):
    def step(self, obs):
        obs.messages.packed[:] += 1.0
        return np.zeros((len(obs.rows), 2))


def test_a_batched_law_cannot_edit_what_it_received(tmp_path):
    scene = fleet(tmp_path, "star")
    result = fm.run(scene, controller=EditsInPlace)
    assert result.diverged and "EditsInPlace failed for v1, v2" in result.reason and "read-only" in result.reason
    assert result.reason.startswith("t = 0.000 s: ") and "\n" not in result.reason


class EditsItsCopies(fm.FollowerLaw):
    """Edits its own velocity and relative positions in place (its copies)."""

    def step(self, obs):
        obs.velocity[:] += 1.0
        obs.relative_positions[:] += 1.0
        return 0.0, 0.0


class EditsAMessage(fm.FollowerLaw):
    """Adds to the leader's broadcast velocity it received, in place."""

    def step(self, obs):
        velocity = obs.messages[0].velocity
        velocity += 1.0
        return 0.0, 0.0


class Quiet(fm.FollowerLaw):
    def step(self, obs):
        return 0.0, 0.0


def _inputs(scene, editor) -> np.ndarray:
    """50 instants of every vessel's inputs with v1 running ``editor`` and the others SlotPD."""
    spec = simulation.run_spec(scene)
    setups = spec.control.follower_setups()
    laws = {name: (editor if name == "v1" else example.SlotPD)(setup) for name, setup in setups.items()}
    rows = []
    with fm.closed_loop.ClosedLoop(spec, "model", laws=laws) as loop:
        for _ in range(50):
            q, v = loop.observe()
            rows.append(loop.control(q, v))
            loop.advance(rows[-1])
    return np.array(rows)


def test_a_scalar_law_that_edits_its_observation_changes_no_other_vessel(tmp_path):
    scene = fleet(tmp_path, "star", vessels=4, network={"delay_steps": 3})
    others = [scene.names.index(n) for n in ("v2", "v3")]
    assert np.array_equal(_inputs(scene, Quiet)[:, others], _inputs(scene, EditsItsCopies)[:, others])
    result = fm.run(scene, "model", controller=EditsAMessage)  # the messages are shared: read-only
    assert result.diverged and "EditsAMessage failed for v1: ValueError" in result.reason
    assert "read-only" in result.reason


class Exits(fm.FollowerLaw):
    def step(self, obs):
        raise SystemExit(0)


def test_a_law_that_calls_sys_exit_ends_the_run_as_diverged():
    result = fm.run(paper_scene(lambda d: d["simulation"].update(duration_s=0.5)), "model", controller=Exits)
    assert result.diverged and result.reason == "t = 0.000 s: Exits failed for vessel1: SystemExit: 0"
    assert len(result.trajectory.time) == 1
