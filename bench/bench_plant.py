"""How fast the pybullet model runs: raw steps/s, and the plant with its encoders.

Raw: stepSimulation with a torque write and a joint-state read per step (the minimum
any plant does). Plant: PybulletPlant.step, which adds the five encoders (Hermite
transitions on the 800 ns clock), with the pendulum hanging still and swinging.
Figures in simulated seconds per wall second at a 1 ms step.
"""

import time

import benchlib
from twokpi.core.model import load_robot_model
from twokpi.sim.plant import PybulletPlant, p

NAME = "plant"
STEPS = 20000


def raw_steps_per_second(model, steps: int = STEPS) -> float:
    """Steps/s of bare pybullet on the URDF, torque control on the arm."""
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(model.urdf_path), useFixedBase=True,
                          flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        joints = list(range(p.getNumJoints(body, physicsClientId=client)))[:5]
        p.setGravity(0, 0, -model.g, physicsClientId=client)
        p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL, forces=[0.0] * 5,
                                    physicsClientId=client)
        start = time.perf_counter()
        for _ in range(steps):
            p.setJointMotorControlArray(body, joints[:3], p.TORQUE_CONTROL,
                                        forces=[0.0, 1.0, 0.5], physicsClientId=client)
            p.stepSimulation(physicsClientId=client)
            p.getJointStates(body, joints, physicsClientId=client)
        return steps / (time.perf_counter() - start)
    finally:
        p.disconnect(client)


def plant_real_time_factor(model, initial_phi, steps: int = STEPS) -> float:
    """Simulated seconds per wall second of PybulletPlant (encoders included)."""
    with PybulletPlant(model, initial_phi=initial_phi) as plant:
        plant.set_torques([0.0, 1.0, 0.5])
        start = time.perf_counter()
        plant.advance(steps)
        return plant.time / (time.perf_counter() - start)


def main(argv=None) -> int:
    args = benchlib.parser(NAME, __doc__.split("\n")[0]).parse_args(argv)
    steps = 2000 if args.smoke else STEPS
    model = load_robot_model()
    raw = raw_steps_per_second(model, steps)
    results = {"steps": steps, "physics_dt_s": 0.001, "raw_pybullet_steps_per_s": raw,
               "raw_pybullet_sim_per_wall": raw / 1000.0, "plant_sim_per_wall": {}}
    for label, phi in (("pendulum hanging", (0.0, 0.0)), ("pendulum swinging", (1.5, 0.3))):
        results["plant_sim_per_wall"][label] = plant_real_time_factor(model, phi, steps)
    path = benchlib.write_results(NAME, args, results)
    print(benchlib.table(("model, 1 ms steps", "sim s / wall s", "µs per step"), [
        ("raw pybullet", raw / 1000.0, 1e6 / raw),
        *((f"plant with encoders, {k}", v, 1e3 / v)
          for k, v in results["plant_sim_per_wall"].items())]))
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
