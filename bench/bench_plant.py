"""How fast the pybullet model runs: raw steps/s, and the plant with its encoders.

Prints two figures and writes nothing. Raw: stepSimulation with a torque write and a
joint-state read per step (the minimum any plant does). Plant: PybulletPlant.step,
which adds the five encoders (Hermite transitions on the 800 ns clock).
"""

import time

from twokpi.core.model import load_robot_model
from twokpi.sim.plant import PybulletPlant, p

STEPS = 20000


def raw_steps_per_second(model) -> float:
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
        for _ in range(STEPS):
            p.setJointMotorControlArray(body, joints[:3], p.TORQUE_CONTROL,
                                        forces=[0.0, 1.0, 0.5], physicsClientId=client)
            p.stepSimulation(physicsClientId=client)
            p.getJointStates(body, joints, physicsClientId=client)
        return STEPS / (time.perf_counter() - start)
    finally:
        p.disconnect(client)


def plant_real_time_factor(model, initial_phi) -> float:
    """Simulated seconds per wall second of PybulletPlant (encoders included)."""
    with PybulletPlant(model, initial_phi=initial_phi) as plant:
        plant.set_torques([0.0, 1.0, 0.5])
        start = time.perf_counter()
        plant.advance(STEPS)
        return plant.time / (time.perf_counter() - start)


def main() -> None:
    """Print the figures."""
    model = load_robot_model()
    print(f"raw pybullet: {raw_steps_per_second(model):,.0f} steps/s at any dt")
    for label, phi in (("pendulum hanging", (0.0, 0.0)), ("pendulum swinging", (1.5, 0.3))):
        factor = plant_real_time_factor(model, phi)
        print(f"plant with encoders, {label}, dt 1 ms: {factor:.1f} simulated s per wall s")


if __name__ == "__main__":
    main()
