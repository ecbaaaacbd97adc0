# Singularity robustness. With the heading held at 0 and the elbow at 30 deg
# the arm tip stays on a 5.18 cm circle around P, and the rover cannot move
# sideways: the desired path drives the tip onto the vehicle's lateral axis
# (x_hat_e = 0, det J = 0) and past what it can reach. The singularity-robust
# damping (Nakamura-Hanafusa, Chiaverini's schedule) grows as the smallest
# singular value of J falls below 0.02 and keeps the rates bounded; the run
# completes with the tip as close as the robot allows.
# singularity_crossing_undamped.yaml is the same without damping: it stops.
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.40, 0.21]
  extra_task_target: [0.0, 0.5235987756]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]
controller:
  singularity_robust: {threshold: 0.02, max_damping: 1.0e-3}
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 2.0
log_period: 0.01
success:                         # through the singularity with bounded rates, the tip as close as it can get
  tolerance: 0.02                # m or rad: every task within 2 cm / 20 mrad at 2 s
  max_joint_rate: 3.0            # rad/s: every |thetadot_k| stays below this (about 14.6 without the damping)
