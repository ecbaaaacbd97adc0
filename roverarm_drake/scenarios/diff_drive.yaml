# The paper's arm and targets (docs/paper.md) on a differential-drive base instead of the
# car-like rover: two driven wheels on one axle, the arm mounted over the axle midpoint
# (axle_offset d = 0), so the no-slip row is [sin phi, -cos phi, 0, 0, 0] and the command is
# [v, omega, thetadot_1, thetadot_2]. trajectory.csv has the columns v, omega, omega_left and
# omega_right (the wheel speeds) instead of v and gamma.
# The start is the paper's except the elbow: theta_2 = 30 deg (psi = 150 deg) instead of
# 150 deg. From the paper's start this base's path drives the tip onto the vehicle's lateral
# axis at t = 0.35 s, where det J = x_hat_e = 0 and the run with W_v = 0 stops: P can only
# move along the heading, so a joint-1 rotation there moves the tip as driving does.
robot:
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.3, wheel_radius: 0.05}
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 0.5235987756]   # theta_2 30 deg (see above)
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]   # phi 30 deg, psi 90 deg
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0
log_period: 0.01
