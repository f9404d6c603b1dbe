# Parameters of the 2kπ node graph (paper §6.1 defaults). Every start-up path reads this
# one file: the node scripts (as their default --params-file), the graph script, the
# in-process graph of the tests and docker/compose.yaml. Robot geometry, inertia and
# limits are not here: they come from twokpi_description (URDF + robot.yaml).
/**:
  ros__parameters:
    use_sim_time: true

sim:
  ros__parameters:
    mode: lockstep               # lockstep | realtime
    physics_dt: 0.001            # s, pybullet step
    measurement_period: 0.004    # s, encoders and /clock published every this
    control_period: 0.012        # s, lockstep waits for a command at these instants
    lockstep_timeout: 2.0        # wall s to wait for a command before holding the last one
    wait_for_controller: true    # physics starts once the control chain is connected
    start_paused: false          # true: and once /sim/start (std_srvs/Trigger) is called
    tf_period: 0.04              # s, /tf of the links (for RViz / Foxglove)
    initial_phi: [0.0, 0.0]      # rad, Cardan angles at start (hanging)
    mass_scale: 1.0              # manipulator masses in the simulator only (robustness)
    joint_friction: 0.0          # N·m·s/rad, viscous friction on the actuated joints

derivator:
  ros__parameters:
    tau: 0.004                   # s, derivator time constant

pendulum_controller:
  ros__parameters:
    control_period: 0.012        # s, multiple of the measurement period
    tau1: 0.150                  # s, |sigma1| / g
    tau2: 0.225                  # s, |sigma2| / g
    tau3: 0.675                  # s, |sigma3| / g (position correction, eq. 7)
    stale_after: 0.05            # s without /joint_states before the input is stale

joint_controller:
  ros__parameters:
    control_period: 0.012        # s
    loop_time_constant: 0.066    # s, high-gain velocity loop (paper §6.1)
    stale_after: 0.05            # s without a set-point or joint states: fault, stop the arm

planner:
  ros__parameters:
    sample_period: 0.002         # s, sampling of the published reference
    default_start_delay: 0.5     # s between the answer and the start of the manoeuvre

recorder:
  ros__parameters:
    use_sim_time: true
