# Joint position limits. The paper's motion, but theta_2 must stay in
# [2.0, 3.0] rad, so the elbow target psi = 90 deg (theta_2 = 1.57 rad) cannot
# be reached. With the QP solver the limit is an inequality: theta_2 stops at
# 2.0 rad, the elbow task is traded off, and the end effector and the heading
# still reach their targets. (With the scaling of the dls solver the whole
# command scales toward zero at the limit and the rover stalls: see the README.)
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 1.0, 1.0, 1.0, 1.0]
controller:
  solver: qp
limits:
  joint_lower: [-2.5, 2.0]
  joint_upper: [2.5, 3.0]
  position_horizon: 0.05
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0
log_period: 0.01
success:                         # the elbow's target lies beyond the joint limit
  held_short: [ElbowAngle_2]     # the joint limit holds the elbow short of psi = 90 deg ...
  within_limits: true            # ... and holds (theta_2 >= 2.0 rad); the tip and the heading reach theirs
