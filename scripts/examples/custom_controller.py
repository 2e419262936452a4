"""Your own follower law in the testbed: a PD law on the slot error, on the paper's scene.

Run from anywhere after ``pip install``:
``python custom_controller.py [--scene NAME] [--batched] [--out DIR] [--video]``.
It uses only public names of ``formation_mj`` and writes summary.json, trajectory.npz and
the figures (and a video with --video) like ``formation-mj run``.

``SlotPD`` is the law for one follower (``FollowerLaw``); ``SlotPDBatch`` is the same law
for every follower at once (``BatchLaw``: one call per instant with a row per follower),
which is what a fleet of a hundred needs to run at the compiled loop's pace.
"""

import argparse
import math

import numpy as np

import formation_mj as fm


class SlotPD(fm.FollowerLaw):
    """Steer towards the slot: desired velocity = slot velocity + kp * (slot - position)."""

    def __init__(self, setup: fm.FollowerSetup, kp: float = 0.5, speed_gain: float = 2.0, heading_gain: float = 2.0):
        super().__init__(setup)
        if min(kp, speed_gain, heading_gain) <= 0:
            raise fm.ParameterError("gains must be positive", field="kp")
        self.kp, self.speed_gain, self.heading_gain = kp, speed_gain, heading_gain
        self.weights = np.array([link.weight for link in setup.links])
        self.offsets = np.array([link.offset for link in setup.links])

    def step(self, obs: fm.Observation) -> tuple[float, float]:
        to_slot = self.weights @ (obs.relative_positions + self.offsets)  # p_bar - p (world), m
        slot_velocity = self.weights @ np.array([m.velocity for m in obs.messages])  # m/s
        wanted = slot_velocity + self.kp * to_slot
        heading = math.atan2(wanted[1], wanted[0])
        error = math.remainder(obs.heading - heading, 2 * math.pi)
        speed = math.hypot(*wanted) * max(math.cos(error), 0.0)
        f = fm.body_acceleration(self.setup.model, obs.velocity)  # the nominal model's f_x, f_y, f_w
        k = self.heading_gain
        tau1 = self.speed_gain * (speed - obs.velocity[0]) - f[0]
        tau2 = -k * k * error - 2 * k * obs.velocity[2] - f[2]
        return tau1, tau2

    def parameters(self) -> dict:
        return {"kp": self.kp, "speed_gain": self.speed_gain, "heading_gain": self.heading_gain}


class SlotPDBatch(fm.BatchLaw):
    """``SlotPD`` on arrays: row b of every array is one follower, and reads only its own row."""

    def __init__(self, setups, kp: float = 0.5, speed_gain: float = 2.0, heading_gain: float = 2.0):
        super().__init__(setups)
        if min(kp, speed_gain, heading_gain) <= 0:
            raise fm.ParameterError("gains must be positive", field="kp")
        self.kp, self.speed_gain, self.heading_gain = kp, speed_gain, heading_gain

    def step(self, obs: fm.BatchObservation) -> np.ndarray:
        w = self.weights[obs.rows]  # (B, L): zero on links a row does not have
        to_slot = np.einsum("bl,bld->bd", w, obs.relative_positions + self.link_offsets[obs.rows])
        wanted = np.einsum("bl,bld->bd", w, obs.messages.velocity) + self.kp * to_slot
        error = np.remainder(obs.heading - np.arctan2(wanted[:, 1], wanted[:, 0]) + np.pi, 2 * np.pi) - np.pi
        speed = np.hypot(wanted[:, 0], wanted[:, 1]) * np.maximum(np.cos(error), 0.0)
        m, d, a = (x[obs.rows] for x in self.models)
        f = fm.body_acceleration((m, d, a), obs.velocity)  # each row's nominal f_x, f_y, f_w
        k = self.heading_gain
        tau1 = self.speed_gain * (speed - obs.velocity[:, 0]) - f[:, 0]
        tau2 = -k * k * error - 2 * k * obs.velocity[:, 2] - f[:, 2]
        return np.stack([tau1, tau2], axis=1)

    def parameters(self) -> dict:
        return {"kp": self.kp, "speed_gain": self.speed_gain, "heading_gain": self.heading_gain}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="paper_triangle", help="a scene file or a shipped scene's name")
    parser.add_argument("--batched", action="store_true", help="run SlotPDBatch (one call per instant)")
    parser.add_argument("--out", default="runs/custom_controller")
    parser.add_argument("--video", action="store_true")
    args = parser.parse_args()
    law = SlotPDBatch if args.batched else SlotPD
    result = fm.run(args.scene, "mujoco", controller=law, parameters={"kp": 0.5})
    summary = fm.write_run(result, args.out, video=args.video)
    print(f"{summary['controller']['law']}: formation settles at {summary['formation_settle_time_s']} s, "
          f"{summary['real_time_factor']:.0f}x real time; outputs in {args.out}")
