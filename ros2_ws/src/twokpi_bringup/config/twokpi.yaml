# Parameters of the 2kπ node graph (paper §6.1 defaults). Every start-up path reads this
# one file: the node scripts (as their default --params-file), the graph script, the
# in-process graph of the tests and docker/compose.yaml. Robot geometry, inertia and
# limits are not here: they come from twokpi_description (URDF + robot.yaml).
# A value several nodes read is given once, here under /** (nodes/param_schema.SHARED);
# `ros2 param describe` shows each parameter's unit and range (nodes/param_schema.py).
/**:
  ros__parameters:
    use_sim_time: true
    control_period: 0.012        # s, the control instants; a multiple of the measurement
                                 # period (robot.yaml), which sim, derivator and controllers
                                 # all take from the robot model

sim:
  ros__parameters:
    mode: lockstep               # lockstep | realtime
    physics_dt: 0.001            # s, pybullet step
    # Wall s to wait for a command before holding the last one: longer than the joint
    # controller's answer_timeout, which answers every instant before that.
    lockstep_timeout: 5.0
    wait_for_controller: true    # physics starts once the control chain is connected
    start_paused: false          # true: and once /sim/start (std_srvs/Trigger) is called
    tf_period: 0.04              # s, /tf of the links (for RViz / Foxglove)
    # s between /clock messages: the nodes act on measurement stamps, so a /clock per
    # control period is enough (a multiple of the robot's measurement period, < 24 ms;
    # published one measurement after each control instant, off the chain's path)
    clock_period: 0.012
    initial_phi: [0.0, 0.0]      # rad, Cardan angles at start (hanging)
    mass_scale: 1.0              # manipulator masses in the simulator only (robustness)
    joint_friction: 0.0          # N·m·s/rad, viscous friction on the actuated joints
    # The drive's watchdog (sim s): a newest effort command older than this at a
    # measurement trips the drive (torque off, brakes on, latched until /reset). Three
    # control periods: a dead joint controller is caught within 36 ms of its last
    # command. A live realtime graph meets it with its chain under SCHED_FIFO (the
    # realtime default of twokpi-graph); at normal priority a busy machine can delay a
    # command that long and the drive brakes (docs/faults.md). A simulator held up
    # itself is not counted (core/drive.py).
    command_timeout: 0.036
    # Holding brakes (core/drive.HoldingBrake): max torque per arm joint, below the
    # motors' limits (30/40/25 N·m) and far above the torques that hold the arm and
    # the swinging pendulum (under 10 N·m); pad stiffness and damping, stable with the
    # 1 ms physics step on the arm's smallest inertia (0.07 kg·m²).
    brake_torque: [20.0, 30.0, 15.0]
    brake_stiffness: 1000.0      # N·m/rad
    brake_damping: 10.0          # N·m·s/rad

derivator:
  ros__parameters:
    tau: 0.004                   # s, derivator time constant

pendulum_controller:
  ros__parameters:
    # The pendulum law, §5.2's place: paper (the paper's, core/pendulum_control.py), a
    # user's entry point of twokpi.pendulum_laws, or module:Class (docs/extending.md).
    law: paper
    tau1: 0.150                  # s, |sigma1| / g
    tau2: 0.225                  # s, |sigma2| / g
    tau3: 0.675                  # s, |sigma3| / g (position correction, eq. 7)
    stale_after: 0.05            # s without /joint_states before the input is stale
    abort_angle: 0.35            # rad (20°) between u and u^r: beyond recovery, abort

joint_controller:
  ros__parameters:
    # The simulator's mode (twokpi-graph --mode sets both): realtime answers every
    # control instant by the next measurement, lockstep waits for its inputs.
    mode: lockstep
    loop_time_constant: 0.066    # s, high-gain velocity loop (paper §6.1)
    # Joint velocity loop: paper (the paper's proportional loop), robust (the same with
    # on-line re-estimation of the links' masses; docs/robustness.md), a user's entry
    # point of twokpi.velocity_loops, or module:Class (docs/extending.md).
    velocity_loop: robust
    # s without a set-point or joint states: fault, stop the arm. Three control periods,
    # as the drive's command_timeout: the fault is known (/diagnostics) 48 ms after the
    # last input at most.
    stale_after: 0.036
    # Lockstep only: wall s before an instant is answered without its inputs. Long, so
    # that a node held up for a moment (CPU load) does not drop out of the loop, after
    # which the simulator would run on without it.
    answer_timeout: 2.0
    stop_deceleration: 40.0      # rad/s², each joint's deceleration in a safe stop

planner:
  ros__parameters:
    sample_period: 0.002         # s, sampling of the published reference
    # s between the answer and the start of the manoeuvre: long enough for the reference
    # to reach the controllers while a lockstep graph runs at several times real time
    # (at 0.5 s a fresh-clone run saw a plan arrive 28 ms after its start, refused)
    default_start_delay: 1.0
    min_start_delay: 0.1         # s, time for the reference to reach the controllers
    max_start_delay: 60.0        # s
    max_radius: 1.0              # m, beyond the arm's reach anyway
    max_hold_time: 30.0          # s (a 30 s plan is a 7 MB message)

recorder:
  ros__parameters:
    use_sim_time: true

# twokpi-graph's own settings (no node has this name). process_groups: nodes that share a
# process (twokpi-container), groups separated by spaces, nodes by commas; "" runs every
# node in a process of its own. `twokpi-graph --group` / `--no-groups` override it.
twokpi_graph:
  ros__parameters:
    process_groups: ""
