"""PyElastica 1.0 side of the cross-check (crates/rod/tests/pyelastica.rs).

Reads a JSON list of cases on stdin (the same parameters the Rust side uses), runs each
with PyElastica's CosseratRod, PositionVerlet, OneEndFixedBC, AnalyticalLinearDamper,
GravityForces, an end moment / end force ramped linearly (NoForces subclass) and an
optional rigid cylinder along y (RodCylinderContact), and prints one JSON object per
case: final node positions (x, z), the tip element's angle from +z toward +x, the per
element penalty force k*gamma recomputed from the final positions and PyElastica's own
element radii (updated from volume conservation), and the wall time of
the timed integration (after a warm-up run of the same case, so numba's compilation is
not counted).
"""

import json
import sys
import time

import numpy as np
import elastica as ea


class Sim(
    ea.BaseSystemCollection,
    ea.Constraints,
    ea.Forcing,
    ea.Damping,
    ea.Contact,
    ea.CallBacks,
):
    pass


class EndLoad(ea.NoForces):
    """End moment about d1 (material frame) and end force (lab), ramped over ramp_s."""

    def __init__(self, moment, force_x, force_z, ramp_s):
        super().__init__()
        self.moment = moment
        self.force = np.array([force_x, 0.0, force_z])
        self.ramp_s = ramp_s

    def apply_forces(self, system, time=0.0):
        f = min(time / self.ramp_s, 1.0) if self.ramp_s > 0 else 1.0
        system.external_forces[:, -1] += f * self.force

    def apply_torques(self, system, time=0.0):
        f = min(time / self.ramp_s, 1.0) if self.ramp_s > 0 else 1.0
        system.external_torques[0, -1] += f * self.moment


def build(c):
    sim = Sim()
    rod = ea.CosseratRod.straight_rod(
        c["n"],
        np.zeros(3),
        np.array([0.0, 0.0, 1.0]),
        np.array([0.0, 1.0, 0.0]),
        c["length_m"],
        c["radius_m"],
        c["density"],
        youngs_modulus=c["youngs_modulus_pa"],
        shear_modulus=c["shear_modulus_pa"],
    )
    sim.append(rod)
    sim.constrain(rod).using(
        ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,)
    )
    g = c["gravity"]
    if any(v != 0.0 for v in g):
        sim.add_forcing_to(rod).using(ea.GravityForces, acc_gravity=np.array(g))
    if c["tip_moment_nm"] != 0.0 or c["tip_force_x_n"] != 0.0 or c["tip_force_z_n"] != 0.0:
        sim.add_forcing_to(rod).using(
            EndLoad,
            c["tip_moment_nm"],
            c["tip_force_x_n"],
            c["tip_force_z_n"],
            c["ramp_s"],
        )
    sim.dampen(rod).using(
        ea.AnalyticalLinearDamper,
        uniform_damping_constant=c["damping_per_s"],
        time_step=c["dt_s"],
    )
    cyl = c.get("cylinder")
    if cyl is not None:
        body = ea.Cylinder(
            start=np.array([cyl["x_m"], -0.5, cyl["z_m"]]),
            direction=np.array([0.0, 1.0, 0.0]),
            normal=np.array([1.0, 0.0, 0.0]),
            base_length=1.0,
            base_radius=cyl["radius_m"],
            density=1e15,
        )
        sim.append(body)
        sim.detect_contact_between(rod, body).using(
            ea.RodCylinderContact, k=cyl["k"], nu=cyl["nu"]
        )
    sim.finalize()
    return sim, rod


def penalty_forces(rod, c):
    """k*gamma per element with PyElastica's own (volume-conserving) element radii."""
    cyl = c.get("cylinder")
    if cyl is None:
        return []
    x = rod.position_collection
    centre = np.array([cyl["x_m"], cyl["z_m"]])
    out = []
    for j in range(c["n"]):
        p0 = np.array([x[0, j], x[2, j]])
        p1 = np.array([x[0, j + 1], x[2, j + 1]])
        e = p1 - p0
        t = np.clip(np.dot(centre - p0, e) / np.dot(e, e), 0.0, 1.0)
        d = np.linalg.norm(centre - (p0 + t * e))
        reach = rod.radius[j] + cyl["radius_m"]
        out.append(max(0.0, cyl["k"] * (reach - d)))
    return out


def run(c):
    steps = int(round(c["time_s"] / c["dt_s"]))
    # Warm-up: numba compiles (or loads its cache) on the first steps.
    sim, rod = build(c)
    ea.integrate(ea.PositionVerlet(), sim, 200 * c["dt_s"], 200, progress_bar=False)
    sim, rod = build(c)
    t0 = time.perf_counter()
    ea.integrate(ea.PositionVerlet(), sim, steps * c["dt_s"], steps, progress_bar=False)
    wall = time.perf_counter() - t0
    x = rod.position_collection
    d3 = rod.director_collection[2, :, -1]
    return {
        "name": c["name"],
        "x": x[0].tolist(),
        "z": x[2].tolist(),
        "tip_angle_rad": float(np.arctan2(d3[0], d3[2])),
        "contact_n": penalty_forces(rod, c),
        "base_force_n": float(np.linalg.norm(rod.internal_stress[:, 0])),
        "wall_s": wall,
        "steps": steps,
    }


def main():
    cases = json.load(sys.stdin)
    for c in cases:
        # integrate() prints to stdout too: results are the lines marked RESULT.
        print("RESULT " + json.dumps(run(c)), flush=True)


if __name__ == "__main__":
    main()
